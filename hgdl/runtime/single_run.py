"""The hierarchy's decisions and updates for one run on Python numbers (the learner's fast path).

:class:`SingleRun` drives run 0 of an :class:`~hgdl.runtime.hlsa.HLSA` of one run with the
same methods, called with plain integers, as the HLSA itself (``choose_algorithm``,
``derive_production``, ``update_event``, ``update_subset``), and gives the same bits: the
schemes compute on one run's view of their arrays (:class:`hgdl.schemes.one_run.OneRunState`,
for schemes that set ``one_run``) with the functions of :mod:`hgdl.theory.estimators`, and the
hierarchy's own arithmetic here follows :meth:`HLSA.update_event` ((5.19)) and
:meth:`HLSA.update_subset` ((5.1)-(5.5), (5.23)) operation for operation: sums over fewer than
eight terms added in order (numpy's pairwise summation does the same below eight; longer sums
go to numpy itself), products in order.  The arrays stay the state of record: the views write
into them.

:func:`single_run` returns a :class:`SingleRun` when every scheme of both stages has the one-run
path, else the HLSA itself (its plain-integer path on arrays of one run: same results, slower).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hgdl.runtime.hlsa import HLSA, StageLearning
from hgdl.schemes.base import Scheme
from hgdl.schemes.one_run import OneRunState
from hgdl.theory import estimators as est

_PAIRWISE = 8  # numpy adds fewer terms than this one after the other


def ordered_sum(values: list[float]) -> float:
    """The sum np.sum gives for these values (in order below eight terms, else numpy's)."""
    if len(values) < _PAIRWISE:
        total = 0.0
        for x in values:
            total += x
        return total
    return float(np.sum(np.array(values)))


class _Stage:
    """One stage of the run: its view, its counts and each automaton's scheme."""

    def __init__(self, learning: StageLearning) -> None:
        self.learning = learning
        self.view = OneRunState(learning.state, learning.stage)
        self.width = self.view.width
        self.observations = self.view["observations"]
        self.updates = self.view["updates"]
        self.single: tuple[bool, ...] = learning.stage.single
        self.scheme: list[Scheme] = [learning.schemes[g] for g in learning.scheme_of.tolist()]
        self.shared = len(learning.schemes) > 1  # uniforms split between the schemes

    def uniforms(self, u: Any, scheme: Scheme) -> Any:
        return self.learning._uniforms_of(u, scheme) if self.shared else u

    def observe(self, a: int, k: int, y: float) -> None:
        """:meth:`StageLearning.observe` for one run."""
        o = a * self.width + k
        n = self.observations[o]
        self.scheme[a].observe(self.view, 0, a, k, y, n)  # type: ignore[arg-type]
        self.observations[o] = n + 1

    def reinforce(self, a: int, k: int, j: list[float]) -> None:
        """:meth:`StageLearning.reinforce` for one run (``a`` has several actions)."""
        count = self.updates[a]
        self.scheme[a].reinforce(self.view, 0, a, k, j, count)  # type: ignore[arg-type]
        self.updates[a] = count + 1

    def row(self, part: str, a: int) -> list[float]:
        """Automaton ``a``'s probabilities or reliabilities, from its scheme."""
        values = getattr(self.scheme[a], part)(self.view)
        o = a * self.width
        return values[o:o + self.width].tolist()  # type: ignore[no-any-return]




class SingleRun:
    """Run 0 of a one-run HLSA, on Python numbers; same methods as :class:`HLSA`."""

    def __init__(self, hlsa: HLSA) -> None:
        prog = hlsa.program
        self.hlsa = hlsa
        self.bottom = _Stage(hlsa.bottom)
        self.top = _Stage(hlsa.top)
        self.bottom_cost: list[list[float]] = prog.bottom.cost.tolist()
        self.subset_automaton: list[list[int]] = prog.subset_automaton.tolist()
        self.subset_productions: list[list[int]] = prog.subset_productions.tolist()
        self.production_next: list[int] = prog.production_next.tolist()
        #: the bottom automata of the events of each top automaton's action slot, in order
        self.top_events: list[list[list[int]]] = [
            [[e for e in slot if e >= 0] for slot in slots]
            for slots in prog.top_event_automata.tolist()
        ]
        #: event positions of a production (the padded length numpy sums (5.5) over)
        self.positions = int(prog.top_event_automata.shape[-1])
        self.empty_reliability: list[float] = prog.empty_reliability.tolist()
        self.direct: list[bool] = prog.direct.tolist()

    # ------------------------------------------------------------------ decisions
    def choose_algorithm(self, runs: int, automata: int, u: Any) -> int:
        """Step 5(a) (:meth:`HLSA.choose_algorithm`)."""
        b = self.bottom
        scheme = b.scheme[automata]
        if b.shared:
            u = b.uniforms(u, scheme)
        return scheme.choose(b.view, 0, automata, u, self.hlsa)  # type: ignore[no-any-return, arg-type]

    def derive_production(self, runs: int, nonterminals: int, states: int,
                          u: Any) -> tuple[int, int, int, int]:
        """One production of step 4 (:meth:`HLSA.derive_production`)."""
        t = self.top
        a = self.subset_automaton[nonterminals][states]
        scheme = t.scheme[a]
        if t.shared:
            u = t.uniforms(u, scheme)
        k = scheme.choose(t.view, 0, a, u, self.hlsa)  # type: ignore[arg-type]
        pid = self.subset_productions[nonterminals][k]
        return a, k, pid, self.production_next[pid]

    # ------------------------------------------------------------------ updates
    def update_event(self, runs: int, automata: int, algorithms: int, y: float) -> None:
        """Step 5(c): observation, then J of (5.19) to the scheme (:meth:`HLSA.update_event`)
        (:meth:`StageLearning.observe` and :meth:`StageLearning.reinforce` for one run)."""
        b, a, k = self.bottom, automata, algorithms
        scheme, view = b.scheme[a], b.view
        observations, o = b.observations, a * b.width + k
        n = observations[o]
        scheme.observe(view, 0, a, k, y, n)  # type: ignore[arg-type]
        observations[o] = n + 1
        updates = b.updates
        count = updates[a]
        if not b.single[a]:
            o = a * b.width
            r = scheme.reliabilities(view)[o:o + b.width].tolist()  # type: ignore[arg-type]
            j = est.cost_function(r, self.bottom_cost[a])
            scheme.reinforce(view, 0, a, k, j, count)  # type: ignore[arg-type]
        updates[a] = count + 1

    def update_subset(self, runs: int, automata: int, slots: int, y_task: float) -> None:
        """Steps 6-7 for one expanded subset (:meth:`HLSA.update_subset`)."""
        t, a = self.top, automata
        if self.direct[a]:
            t.observe(a, slots, y_task)
        if t.single[a]:
            t.updates[a] = t.updates[a] + 1
            return
        r, c = self.production_estimates(a)
        t.reinforce(a, slots, est.cost_function(r, c))

    def event_estimates(self, e: int) -> tuple[float, float]:
        """(5.1)/(5.2) of bottom automaton ``e``: R and C weighted by its probabilities."""
        b = self.bottom
        p, rel, cost = b.row("probabilities", e), b.row("reliabilities", e), self.bottom_cost[e]
        if b.width >= _PAIRWISE:
            return (ordered_sum([x * y for x, y in zip(p, rel, strict=True)]),
                    ordered_sum([x * y for x, y in zip(p, cost, strict=True)]))
        r_sum = c_sum = 0.0
        for x, y, z in zip(p, rel, cost, strict=True):
            r_sum += x * y
            c_sum += x * z
        return r_sum, c_sum

    def production_estimates(self, a: int) -> tuple[list[float], list[float]]:
        """(5.3)/(5.5) of top automaton ``a``'s productions from the event estimates (5.1)/(5.2)
        (:meth:`HLSA.production_estimates` with one run and one automaton)."""
        estimates: dict[int, tuple[float, float]] = {}
        r_out: list[float] = []
        c_out: list[float] = []
        for events in self.top_events[a]:
            r = 1.0
            costs: list[float] = []
            for e in events:
                got = estimates.get(e)
                if got is None:
                    got = estimates[e] = self.event_estimates(e)
                r = got[0] if not costs else r * got[0]
                costs.append(got[1])
            r_out.append(r if events else self.empty_reliability[a])
            if self.positions >= _PAIRWISE:  # numpy's pairwise order over the padded positions
                costs += [0.0] * (self.positions - len(costs))
            c_out.append(ordered_sum(costs))
        if self.direct[a]:
            r_out = self.top.row("reliabilities", a)
        return r_out, c_out


def single_run(hlsa: HLSA) -> SingleRun | HLSA:
    """The fast path for ``hlsa`` (one run) when all its schemes have one, else ``hlsa``."""
    schemes = hlsa.bottom.schemes + hlsa.top.schemes
    if hlsa.runs == 1 and all(s.one_run for s in schemes):
        return SingleRun(hlsa)
    return hlsa
