"""The hierarchy's decisions and updates for one run on Python numbers (the learner's Python path;
the thesis's scheme has a compiled one with the same methods and bits,
:mod:`hgdl.runtime.kernel.learner_step`).

:class:`SingleRun` drives run 0 of an :class:`~hgdl.runtime.hlsa.HLSA` of one run with the
same methods, called with plain integers, as the HLSA itself (``choose_algorithm``,
``derive_production``, ``update_event``, ``update_subset``), and gives the same bits: the
schemes compute on one run's view of their arrays (:class:`hgdl.schemes.one_run.OneRunState`,
for schemes that set ``one_run``; a row holds an automaton's real actions) with the functions
of :mod:`hgdl.theory.estimators`, and the hierarchy's own arithmetic here follows
:meth:`HLSA.update_event` ((5.19)) and :meth:`HLSA.update_subset` ((5.1)-(5.5), (5.23))
operation for operation: sums over fewer than eight terms added in order
(:func:`~hgdl.schemes.one_run.ordered_sum`: numpy's pairwise summation does the same below
eight; longer sums go to numpy itself, over the padded rows numpy sums), products in order.
The arrays stay the state of record: the views write into them.

An automaton with one action takes it without asking its scheme (every scheme's choice among
one action; the hierarchy does not reinforce such an automaton either).

:func:`single_run` returns a :class:`SingleRun` when every scheme of both stages has the one-run
path, else the HLSA itself (its plain-integer path on arrays of one run: same results, slower).
"""

from __future__ import annotations

from typing import Any

from hgdl.runtime.hlsa import HLSA, StageLearning
from hgdl.schemes.base import Scheme
from hgdl.schemes.one_run import PAIRWISE, OneRunState, leading, ordered_sum
from hgdl.theory import estimators as est

__all__ = ["SingleRun", "ordered_sum", "single_run"]


def _learn_one(scheme: Scheme) -> Any:
    """The scheme's ``learn_one`` (its :meth:`~Scheme.observe` and :meth:`~Scheme.reinforce` in
    one call on one run's view) where the class that defines each of those two defines it too
    (a subclass that changes either without it goes through the two methods), else None."""
    mro = type(scheme).__mro__
    for method in ("observe", "reinforce"):
        owner = next(c for c in mro if method in c.__dict__)
        if "learn_one" not in owner.__dict__:
            return None
    return scheme.learn_one  # type: ignore[attr-defined]


class _Stage:
    """One stage of the run: its view, its counts and each automaton's scheme."""

    def __init__(self, learning: StageLearning) -> None:
        self.learning = learning
        self.view = view = OneRunState(learning.state, learning.stage)
        self.width = view.width
        self.observations = view["observations"]
        self.updates = view["updates"]
        self.offset = view.offset
        self.single: tuple[bool, ...] = learning.stage.single
        self.scheme: list[Scheme] = [learning.schemes[g] for g in learning.scheme_of.tolist()]
        self.shared = len(learning.schemes) > 1  # uniforms split between the schemes
        #: whether automaton a's scheme reads its actions' J (else it is handed None)
        self.needs_j: list[bool] = [s.reinforced_by_cost_function for s in self.scheme]
        #: automaton a's scheme's observation and reinforcement in one call, J of (5.19) from
        #: its reliabilities (:meth:`hgdl.schemes.thesis.Thesis.learn_one`), or None
        self.learn_one: list[Any] = [_learn_one(s) for s in self.scheme]
        #: automaton a's probabilities and reliabilities: the view's own array its scheme
        #: reports them in (read in place), or None where the scheme computes them when asked
        self.p_of = [self._own(s, "probabilities") for s in self.scheme]
        self.r_of = [self._own(s, "reliabilities") for s in self.scheme]

    def _own(self, scheme: Scheme, part: str) -> Any:
        got = getattr(scheme, part)(self.view)
        again = getattr(scheme, part)(self.view)
        if got is again and any(got is v for v in self.view.values()):
            return got  # type: ignore[no-any-return]
        return None

    def uniforms(self, u: Any, scheme: Scheme) -> Any:
        return self.learning._uniforms_of(u, scheme) if self.shared else u

    def observe(self, a: int, k: int, y: float) -> None:
        """:meth:`StageLearning.observe` for one run."""
        observations = self.observations
        o = self.offset[a] + k
        n = observations[o]
        self.scheme[a].observe(self.view, 0, a, k, y, n)  # type: ignore[arg-type]
        observations[o] = n + 1

    def reinforce(self, a: int, k: int, j: list[float] | None) -> None:
        """:meth:`StageLearning.reinforce` for one run (``a`` has several actions)."""
        updates = self.updates
        count = updates[a]
        self.scheme[a].reinforce(self.view, 0, a, k, j, count)  # type: ignore[arg-type]
        updates[a] = count + 1

    def row(self, part: str, a: int, full: bool = False) -> list[float]:
        """Automaton ``a``'s probabilities or reliabilities from its scheme: its real actions,
        or with ``full`` its whole padded row."""
        values: Any = (self.p_of if part == "probabilities" else self.r_of)[a]
        if values is None:
            values = getattr(self.scheme[a], part)(self.view)
        rows = self.view.full_rows if full else self.view.rows
        return values[rows[a]].tolist()  # type: ignore[no-any-return]


class SingleRun:
    """Run 0 of a one-run HLSA, on Python numbers; same methods as :class:`HLSA`."""

    def __init__(self, hlsa: HLSA) -> None:
        prog = hlsa.program
        self.hlsa = hlsa
        self.bottom = _Stage(hlsa.bottom)
        self.top = _Stage(hlsa.top)
        self.bottom_cost: list[list[float]] = self.bottom.view.lists.cost
        self.subset_automaton: list[list[int]] = prog.subset_automaton.tolist()
        self.subset_productions: list[list[int]] = prog.subset_productions.tolist()
        self.production_next: list[int] = prog.production_next.tolist()
        #: the bottom automata of the events of each top automaton's actions, in order
        self.top_events: list[list[list[int]]] = [
            [[e for e in slot if e >= 0] for slot in slots[:n]]
            for slots, n in zip(prog.top_event_automata.tolist(), self.top.view.lists.actions,
                                strict=True)
        ]
        #: event positions of a production (the padded length numpy sums (5.5) over)
        self.positions = int(prog.top_event_automata.shape[-1])
        self.empty_reliability: list[float] = prog.empty_reliability.tolist()
        self.direct: list[bool] = prog.direct.tolist()
        #: (5.1)/(5.2) of each bottom automaton as last computed; None once it learned since
        self.estimates: list[tuple[float, float] | None] = [None] * prog.bottom.size

    def forget(self) -> None:
        """Drop the kept event estimates (after the arrays were written from outside: a
        change detector's restart)."""
        self.estimates = [None] * len(self.estimates)

    # ------------------------------------------------------------------ decisions
    def choose_algorithm(self, runs: int, automata: int, u: Any) -> int:
        """Step 5(a) (:meth:`HLSA.choose_algorithm`)."""
        b = self.bottom
        if b.single[automata]:
            return 0
        scheme = b.scheme[automata]
        if b.shared:
            u = b.uniforms(u, scheme)
        return scheme.choose(b.view, 0, automata, u, self.hlsa)  # type: ignore[no-any-return, arg-type]

    def derive_production(self, runs: int, nonterminals: int, states: int,
                          u: Any) -> tuple[int, int, int, int]:
        """One production of step 4 (:meth:`HLSA.derive_production`)."""
        t = self.top
        a = self.subset_automaton[nonterminals][states]
        if t.single[a]:
            k = 0
        else:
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
        observations, o = b.observations, b.offset[a] + k
        n = observations[o]
        learn = b.learn_one[a]
        if learn is not None:  # the scheme's step 5(c) in one call (the same equations)
            updates = b.updates
            count = updates[a]
            learn(view, a, k, y, n, count, None, self.bottom_cost[a])
            observations[o] = n + 1
            self.estimates[a] = None
            updates[a] = count + 1
            return
        scheme.observe(view, 0, a, k, y, n)  # type: ignore[arg-type]
        observations[o] = n + 1
        self.estimates[a] = None
        updates = b.updates
        count = updates[a]
        if not b.single[a]:
            if b.needs_j[a]:
                rel: Any = b.r_of[a]
                if rel is None:
                    rel = scheme.reliabilities(view)  # type: ignore[arg-type]
                j = est.cost_function(rel[view.rows[a]].tolist(), self.bottom_cost[a])
            else:
                j = None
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
        if not t.needs_j[a]:
            t.reinforce(a, slots, None)
            return
        r, c = self.production_estimates(a)
        updates = t.updates
        count = updates[a]
        learn = t.learn_one[a]
        if learn is not None:
            learn(t.view, a, slots, None, None, count, est.cost_function(r, c))
        else:
            t.scheme[a].reinforce(t.view, 0, a, slots, est.cost_function(r, c), count)  # type: ignore[arg-type]
        updates[a] = count + 1

    def event_estimates(self, e: int) -> tuple[float, float]:
        """(5.1)/(5.2) of bottom automaton ``e``: R and C weighted by its probabilities (kept
        until the automaton learns again)."""
        got = self.estimates[e]
        if got is not None:
            return got
        b = self.bottom
        if b.width >= PAIRWISE:  # numpy's pairwise order over the padded row
            p, rel = b.row("probabilities", e, True), b.row("reliabilities", e, True)
            cost = b.view.lists.full_cost[e]
            got = (ordered_sum([x * y for x, y in zip(p, rel, strict=True)]),
                   ordered_sum([x * y for x, y in zip(p, cost, strict=True)]))
        else:  # the real actions' rows, read in place where the scheme reports arrays
            p_of, r_of, rows = b.p_of[e], b.r_of[e], b.view.rows[e]
            p = (p_of[rows].tolist() if p_of is not None else b.row("probabilities", e))
            rel = (r_of[rows].tolist() if r_of is not None else b.row("reliabilities", e))
            r_sum = c_sum = 0.0
            for x, y, z in zip(p, rel, self.bottom_cost[e], strict=True):
                r_sum += x * y
                c_sum += x * z
            got = (r_sum, c_sum)
        self.estimates[e] = got
        return got

    def production_estimates(self, a: int) -> tuple[list[float], list[float]]:
        """(5.3)/(5.5) of top automaton ``a``'s productions (its real actions) from the event
        estimates (5.1)/(5.2) (:meth:`HLSA.production_estimates` with one run and one
        automaton)."""
        estimates = self.event_estimates
        r_out: list[float] = []
        c_out: list[float] = []
        if self.positions >= PAIRWISE:  # numpy's pairwise order over the padded positions
            for events in self.top_events[a]:
                got_all = [estimates(e) for e in events]
                r = 1.0
                for i, got in enumerate(got_all):
                    r = got[0] if not i else r * got[0]
                r_out.append(r if events else self.empty_reliability[a])
                costs = [got[1] for got in got_all]
                c_out.append(ordered_sum(costs + [0.0] * (self.positions - len(costs))))
        else:  # the product and the sum in order (the sum from +0.0)
            for events in self.top_events[a]:
                if not events:
                    r_out.append(self.empty_reliability[a])
                    c_out.append(0.0)
                    continue
                r = c = 0.0
                first = True
                for e in events:
                    got = estimates(e)
                    r = got[0] if first else r * got[0]
                    c += got[1]
                    first = False
                r_out.append(r)
                c_out.append(c)
        if self.direct[a]:
            r_out = self.top.row("reliabilities", a)
        return r_out, c_out


def single_run(hlsa: HLSA) -> SingleRun | HLSA:
    """The fast path for ``hlsa`` (one run) when all its schemes have one, else ``hlsa``."""
    schemes = hlsa.bottom.schemes + hlsa.top.schemes
    if (hlsa.runs == 1 and all(s.one_run for s in schemes)
            and leading(hlsa.program.bottom) and leading(hlsa.program.top)):
        return SingleRun(hlsa)
    return hlsa
