"""How close a simulation came to the optimum of the analysis (``hgdl.analysis.optimum``).

For every automaton that learned: the optimal action(s) per the exact analysis, the fraction of
runs whose most probable action is optimal at the end, and the first iteration at which the mean
probability of the optimal action(s) reached 0.95 (None if it did not).

A machine that does not observe the state keeps using the automata of the state it believes in
while the true state changes; those automata are judged against the optimum of the true state at
the end of the simulation (the last scheduled values), which is the environment they face then.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl.errors import HgdlError

if TYPE_CHECKING:
    from hgdl.runtime.results import Results

THRESHOLD = 0.95


def _final_true_state(results: Results) -> dict[str, str]:
    prog = results.program
    state = prog.state_dict(prog.initial_state)
    for sw in sorted(prog.schedule, key=lambda s: s.iteration):
        if sw.iteration < results.iterations:
            state[sw.variable] = sw.value
    return state


def _relabel(label: str | None, truth: dict[str, str]) -> str | None:
    if label is None:
        return None
    parts = [p.split("=", 1) for p in label.split(",")]
    return ",".join(f"{v}={truth.get(v, x)}" for v, x in parts)


def optimality(results: Results) -> dict[str, Any]:
    """The optimality report of ``results`` (see the module docstring), JSON-ready.

    Returns ``{"available": False, "reason": ...}`` when the analysis cannot be done exactly
    (e.g. implemented algorithms without known reliabilities).
    """
    from hgdl.analysis.optimum import state_optimum
    from hgdl.model.states import subset_sees

    prog = results.program
    scen = prog.scenario.name if prog.scenario is not None else None
    try:  # the optimum in the states of the automata that learned only
        opt = state_optimum(prog.machine, scen)
    except HgdlError as err:
        return {"available": False, "reason": err.message}
    unobserved = not prog.observed and bool(prog.schedule)
    truth = _final_true_state(results) if unobserved else {}
    entries: list[dict[str, Any]] = []
    visited_b, visited_t = results.visited("bottom"), results.visited("top")
    p_final_b = results.final["algorithm_probability"]
    p_mean_b = results.means["algorithm_probability"]
    for a, name in enumerate(prog.bottom.names):
        if not visited_b[a]:
            continue
        label = prog.bottom.state_labels[a]
        target = _relabel(label, truth) if unobserved else label
        try:
            ev = opt.event(name, target)
        except KeyError:
            continue
        event = prog.machine.event(name)
        slots = [j for j, alg in enumerate(event.algorithms) if alg.name in ev.optimal]
        entries.append(
            _entry(
                "algorithm",
                name,
                label,
                target,
                list(ev.optimal),
                slots,
                p_final_b[:, a, : len(event.algorithms)],
                p_mean_b[:, a],
            )
        )
    p_final_t = results.final["production_probability"]
    p_mean_t = results.means["production_probability"]
    subsets = prog.machine.subsets()
    for a in np.flatnonzero(visited_t).tolist():  # (a wide machine: few of 2^n automata)
        owner = prog.top.names[a]
        command, premise = owner.split("/", 1)
        label = prog.top.state_labels[a]
        target = _relabel(label, truth) if unobserved else label
        sees = subset_sees(prog.machine, command, premise)
        values = dict(zip(sees, prog.top.states[a], strict=True))
        if unobserved:
            values.update({v: truth[v] for v in sees if v in truth})
        try:
            sub = opt.subset(command, premise, sees, values)
        except KeyError:
            continue
        ids = subsets[(command, premise)]
        optimal = set(sub.optimal)
        slots = [k for k, pid in enumerate(ids) if pid in optimal]
        entries.append(
            _entry(
                "production",
                f"{command}/{premise}",
                label,
                target,
                list(sub.optimal),
                slots,
                p_final_t[:, a, : len(ids)],
                p_mean_t[:, a],
            )
        )
    return {"available": True, "threshold": THRESHOLD, "automata": entries}


def _entry(
    stage: str,
    owner: str,
    label: str | None,
    target: str | None,
    optimal: list[Any],
    slots: list[int],
    p_final: np.ndarray,
    p_mean: np.ndarray,
) -> dict[str, Any]:
    best = np.argmax(p_final, axis=1)
    fraction = float(np.isin(best, slots).mean())
    curve = p_mean[:, slots].sum(axis=1)
    reached = np.flatnonzero(curve >= THRESHOLD)
    return {
        "stage": stage,
        "automaton": owner,
        "state": label,
        "analysis_state": target,
        "optimal": optimal,
        "fraction_optimal_at_end": round(fraction, 6),
        "first_iteration_at_threshold": int(reached[0]) + 1 if len(reached) else None,
        "final_mean_probability_of_optimal": round(float(curve[-1]), 6),
    }
