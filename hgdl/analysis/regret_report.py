"""Regret of a simulation against the design-time optimum (attached by ``Machine.simulate``).

Per iteration: the mean over runs of J in the true state of the task and algorithms actually
chosen (series ``task_true_cost_function`` of :mod:`hgdl.runtime.regret`), the mean of the optimum
J*(x) over the runs' true states (``true_state_occupancy`` times J*, J*(x) the least J of any task
of the command in state x at the optimal bottom stage, :func:`hgdl.analysis.optimum.optimum`'s
``least_cost_task``), their difference (the regret) and its cumulative sum.  Available where
every algorithm's true reliability is known (table-driven machines, or reliabilities written
back by ``hgdl analyze --samples``).
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl.errors import HgdlError

if TYPE_CHECKING:
    from hgdl.runtime.results import Results


def optimal_cost_function(program: Any, command: int = 0) -> np.ndarray:
    """J*(x) of ``command`` in every full state x, (n_states,): the least J of its tasks in the
    state of the command's variables in x (NaN where it has no task)."""
    from hgdl.analysis.optimum import state_optimum

    scenario = program.scenario.name if program.scenario is not None else None
    opt = state_optimum(program.machine, scenario)
    name = program.machine.commands[command].name
    out = np.full(program.n_states, np.nan)
    for combo in itertools.product(*[range(len(v)) for v in program.values]):
        s = int(program.state_index(np.array([combo]))[0])
        least = opt.command(name, program.state_dict(np.array(combo))).least_cost_task
        if least is not None:
            out[s] = least.cost_function
    return out


def regret(results: Results, command: int = 0) -> dict[str, Any]:
    """The regret report: ``{"available", "task_true_cost_function", "optimal_cost_function",
    "cumulative_regret", "final_cumulative_regret"}`` or ``{"available": False, "reason"}``."""
    means = results.means
    if "task_true_cost_function" not in means:
        return {"available": False,
                "reason": "the true reliability of some algorithm is not known (or the machine "
                          "has more full states than regret is recorded for)"}
    try:
        jstar = optimal_cost_function(results.program, command)
    except HgdlError as exc:
        return {"available": False, "reason": str(exc)}
    if np.any(np.isnan(jstar)):
        return {"available": False, "reason": "the optimum is not known in every state"}
    true_j = means["task_true_cost_function"]
    optimal = means["true_state_occupancy"] @ jstar
    cumulative = np.cumsum(true_j - optimal)
    return {
        "available": True,
        "task_true_cost_function": true_j.tolist(),
        "optimal_cost_function": optimal.tolist(),
        "cumulative_regret": cumulative.tolist(),
        "final_cumulative_regret": float(cumulative[-1]) if len(cumulative) else 0.0,
    }
