"""The recorded series of a simulation, computed from the raw learning arrays of its runs.

The raw arrays (a :meth:`hgdl.runtime.lockstep.Lockstep.snapshot`) are the stages' probabilities,
reliabilities and counts, the task each run derived, its believed and true state and what it
applied; every series (estimates (5.1)-(5.5), J (5.6), entropies (5.13), regret) follows from them,
for arrays of any leading shape (e.g. (block, runs)).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hgdl.runtime.arrays import flat_rows
from hgdl.runtime.entropies import EntropyLayout, entropy_measures
from hgdl.runtime.hlsa import event_estimates_of, production_estimates_of
from hgdl.runtime.program import Program
from hgdl.runtime.regret import true_cost_function
from hgdl.runtime.subset_series import LEARNING, sparse
from hgdl.runtime.views import Views
from hgdl.theory import estimators as est
from hgdl.theory.entropy import event_entropy
from hgdl.theory.sums import prod_last, sum_last


class Series:
    """Every recorded series of ``program``'s runs.

    ``regret_table``: the true reliabilities (:attr:`hgdl.runtime.executor.Executor.table`) when
    regret is recorded, else None.  ``estimation``: the views of the believed state
    (:mod:`hgdl.runtime.views`, an :class:`hgdl.runtime.estimation.Estimation` where they read
    estimators; None: one view), ``detecting`` / ``subset_detecting``:
    whether change detection watches the events' / the subsets' automata (then the raw arrays
    hold their alarms).  ``terms``: whether the entropies in the believed state and the command
    terms (:data:`hgdl.runtime.entropies.TERMS`) are computed and recorded.
    ``runs`` x ``iterations``: the simulation's (all its groups' runs, the task runs asked for),
    for the layout of the subset automata.
    """

    def __init__(self, program: Program, regret_table: np.ndarray | None = None,
                 estimation: Views | None = None, detecting: bool = False,
                 subset_detecting: bool = False, terms: bool = True, runs: int = 1,
                 iterations: int = 1) -> None:
        self.program = program
        self.regret_table = regret_table
        self.estimation = estimation
        self.detecting = detecting
        self.subset_detecting = subset_detecting
        self.terms = terms
        self.entropy_layout = EntropyLayout.of(program)
        #: the subset automata's series in the sparse layout (hgdl.runtime.subset_series)
        self.sparse = sparse(program, runs, iterations)
        #: the series of the believed state and the alarms (hgdl.runtime.estimation_report),
        #: where the machine estimates or detects
        self.belief: Any = None
        if (estimation is not None and estimation.active) or detecting or subset_detecting:
            from hgdl.runtime.estimation_report import belief_measures

            self.belief = belief_measures

    def statistics(self, raw: dict[str, np.ndarray], derived: bool = True
                   ) -> dict[str, np.ndarray]:
        """Every recorded series from raw snapshots of any leading shape (e.g. (block, runs));
        ``derived`` False: without the productions' R, C, J (5.3)/(5.5)/(5.23), which the sparse
        layout derives from the event estimates when read (:mod:`hgdl.runtime.subset_series`)."""
        prog = self.program
        p, r = raw["bp"], raw["br"]
        r_e, c_e = event_estimates_of(p, r, prog.bottom.cost)
        productions = {}
        if derived:
            r_p, c_p = production_estimates_of(prog, r_e, c_e, raw["tr"])
            productions = {"production_reliability": r_p, "production_cost": c_p,
                           "production_cost_function": est.cost_function(r_p, c_p)}
        with np.errstate(divide="ignore", invalid="ignore"):
            ent = event_entropy(p, r)
        learning = {
            "algorithm_probability": p,
            "algorithm_reliability": r,
            "algorithm_cost_function": est.cost_function(r, prog.bottom.cost),
            "event_reliability": r_e,
            "event_cost": c_e,
            "event_entropy": ent,
            "production_probability": raw["tp"],
            **productions,
            "algorithm_observations": raw["bn"],
            "event_updates": raw["bu"],
            "subset_updates": raw["tu"],
        }
        return {
            **{name: learning[name] for name in LEARNING if name in learning},
            **self.task_measures(raw, r_e, c_e, ent),
            # the entropies in the believed state of the environment's view (the first;
            # per-event and per-subset views: hgdl.runtime.estimation)
            **entropy_measures(prog, self.entropy_layout,
                               {**raw, "believed": raw["believed"][..., 0]}, ent, r_e,
                               self.terms),
            **self.regret_measures(raw),
            **(self.belief(prog, self.estimation, self.detecting, raw, self.subset_detecting)
               if self.belief is not None else {}),
        }

    def final_values(self, raw: dict[str, np.ndarray]) -> dict[str, Any]:
        """Each run's final values (runs, ...) from the live learning arrays ``raw`` (a
        :meth:`Lockstep.snapshot` with ``copy=False``): :meth:`statistics` of them, each value
        that is (a view of) a live array copied, in the sparse layout the subset automata's
        own ones (p, updates) as :class:`hgdl.runtime.subset_means.CompressedFinal` (the runs' rows
        of the automata visited) and without the productions' R, C, J (made when read,
        ``results._final_values``)."""
        from hgdl.runtime.subset_means import CompressedFinal
        from hgdl.runtime.subset_series import OWN

        live = [np.ascontiguousarray(v) for v in raw.values()]
        computed = self.statistics({k: v[None] for k, v in zip(raw, live, strict=True)},
                                   derived=not self.sparse)
        out: dict[str, Any] = {}
        for name, values in computed.items():
            value = values[0]
            if not any(np.may_share_memory(value, held) for held in live):
                out[name] = value
            elif self.sparse and name in OWN:
                out[name] = CompressedFinal.of(value)
            else:
                out[name] = value.copy()
        return out

    def regret_measures(self, raw: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """J in the true state of what each run chose, and the occupancy of the true states."""
        if self.regret_table is None:
            return {}
        prog = self.program
        j = true_cost_function(prog, self.regret_table, raw["tasks"], raw["applied"], raw["true"])
        occupancy = raw["true"][..., None] == np.arange(prog.n_states)  # counted as integers
        return {"task_true_cost_function": j, "true_state_occupancy": occupancy}

    def task_measures(
        self, raw: dict[str, np.ndarray], r_e: np.ndarray, c_e: np.ndarray, h_e: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Per run, for the task it just ran: the cost spent, and J and entropy of that task.

        J = 1 - prod R(e|x) + sum C(e|x) and H = sum H(e|x) over the task's events (as (5.5),
        (5.3) and (5.13) for a whole task), from the estimates after the task's updates.
        Arrays of any leading shape, like :meth:`statistics`.
        """
        tasks = raw["tasks"]
        valid = tasks >= 0
        safe = np.where(valid, tasks, 0)
        believed = raw["believed"]  # (..., runs, views): each event reads its view
        if self.estimation is not None and believed.shape[-1] > 1:
            seen = np.take_along_axis(believed, self.estimation.event_view[safe], axis=-1)
        else:
            seen = believed[..., :1]
        ea = self.program.event_automaton[safe, seen]
        # the flat position of each (leading index, automaton) in the (..., A) estimates
        flat = flat_rows(ea, r_e.shape[-1])

        def over_task(values: np.ndarray, neutral: float) -> np.ndarray:
            return np.where(valid, values.reshape(-1).take(flat), neutral)

        r = prod_last(over_task(r_e, 1.0))
        c = sum_last(over_task(c_e, 0.0))
        h = sum_last(over_task(h_e, 0.0))
        return {
            "task_cost": raw["spent"],
            "task_cost_function": est.cost_function(r, c),
            "task_entropy": h,
        }
