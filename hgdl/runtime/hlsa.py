"""The two-stage Hierarchical Learning Stochastic Automaton: learning state and its updates.

:class:`HLSA` owns the learning state of ``runs`` sample functions as arrays (runs first) and
implements the decisions and updates of the execution algorithm (thesis 5.7) for any subset of
runs at once.  The same object serves ``simulate`` (many runs in lockstep) and on-line use (one
run driven from outside), so there is one implementation of the scheme.

The hierarchy lives here, once; how each automaton learns is its stage's scheme
(:mod:`hgdl.schemes`; the thesis's by default):

* Bottom stage (Def. 5.4.1): after an event runs, the applied algorithm's outcome is observed
  (the thesis's scheme: (5.18) with prior (6.10), forgetting (7.1)/(7.2), Fu's acceleration
  6.2.1), then the automaton is reinforced with its algorithms' J of (5.19) (the thesis's
  scheme: (5.20), (5.22)).
* Top stage (Def. 5.4.2): after the task, each subset expanded in the derivation is reinforced
  with every production's J of (5.23) propagated from the current event estimates ((5.1)-(5.5)
  as in the binding choices), or, under direct reinforcement, from the production's own
  estimate of task success (binding choice 8), observed first.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from hgdl.model import cost
from hgdl.runtime.arrays import groups
from hgdl.runtime.program import Program, Stage
from hgdl.schemes.base import COUNTS, Index, Scheme, State, Uniforms, Values
from hgdl.schemes.registry import scheme_class
from hgdl.theory import estimators as est
from hgdl.theory.estimators import event_estimates_of
from hgdl.theory.sums import prod_last, sum_last


class StageLearning:
    """The learning state of one stage for ``runs`` sample functions, and its schemes.

    ``state`` holds the hierarchy's counts (``observations`` (runs, A, K), ``updates``
    (runs, A)) and every array the stage's schemes declare; each automaton is served by the
    scheme its learning settings name (:attr:`Stage.scheme_of`).
    """

    def __init__(self, stage: Stage, runs: int, program: Program | None = None) -> None:
        self.stage = stage
        self.schemes: list[Scheme] = [
            scheme_class(c.name)(stage, dict(c.parameters)) for c in stage.schemes
        ]
        self.scheme_of = (
            np.zeros(stage.size, dtype=np.int64) if stage.scheme_of is None else stage.scheme_of
        )
        for g, scheme in enumerate(self.schemes):
            scheme.automata = np.flatnonzero(self.scheme_of == g)
            scheme.attach(program)
        #: the only scheme of the stage (the common case: no dispatch), or None
        self.only: Scheme | None = self.schemes[0] if len(self.schemes) == 1 else None
        self.uniforms = max(s.uniforms_per_choice for s in self.schemes)
        #: whether some scheme's update reads the actions' J (else it is not computed)
        self.needs_cost_function = any(s.reinforced_by_cost_function for s in self.schemes)
        shape = (runs, stage.size, stage.width)
        self.state: State = {"observations": np.zeros(shape), "updates": np.zeros(shape[:2])}
        for g, scheme in enumerate(self.schemes):
            mine = self.scheme_of == g
            for key, values in scheme.initial(runs).items():
                if key in COUNTS:
                    raise ValueError(f"scheme {scheme.name} may not declare {key!r}")
                if key in self.state and self.only is None:
                    rows = mine.reshape((1, -1) + (1,) * (values.ndim - 2))
                    self.state[key] = np.where(rows, values, self.state[key])
                else:
                    self.state[key] = values

    # ------------------------------------------------------------------ whole stage
    def _combined(self, part: str) -> np.ndarray:
        if self.only is not None:
            return getattr(self.only, part)(self.state)  # type: ignore[no-any-return]
        out = getattr(self.schemes[0], part)(self.state).copy()
        for g, scheme in enumerate(self.schemes[1:], start=1):
            rows = (self.scheme_of == g)[None, :, None]
            out = np.where(rows, getattr(scheme, part)(self.state), out)
        return out  # type: ignore[no-any-return]

    def probabilities(self) -> np.ndarray:
        """Each action's probability, (runs, A, K), from each automaton's scheme."""
        return self._combined("probabilities")

    def reliabilities(self) -> np.ndarray:
        """Each action's reliability estimate R^, (runs, A, K)."""
        return self._combined("reliabilities")

    # ------------------------------------------------------------------ per scheme
    def _uniforms_of(self, u: Any, scheme: Scheme) -> Any:
        """The uniforms ``scheme`` consumes out of the stage's block for one choice."""
        c = scheme.uniforms_per_choice
        if c == 0 or u is None:
            return None
        if self.uniforms == 1:
            return u
        return u[..., 0] if c == 1 else u[..., :c]

    def _parts(self, automata: Index) -> Iterator[tuple[Scheme, Any]]:
        """(scheme, selector of the rows it serves) for the given automata."""
        if isinstance(automata, int | np.integer):
            yield self.schemes[int(self.scheme_of[automata])], slice(None)
            return
        for g, where in groups(self.scheme_of[automata]):
            yield self.schemes[int(g)], where

    def choose(self, runs: Index, automata: Index, u: Uniforms, context: Any) -> Any:
        """Each run's action; ``u`` holds :attr:`uniforms` uniforms per row (see Scheme.choose)."""
        if self.only is not None:
            return self.only.choose(self.state, runs, automata, u, context)
        if isinstance(automata, int | np.integer):
            scheme = self.schemes[int(self.scheme_of[automata])]
            return scheme.choose(
                self.state, runs, automata, self._uniforms_of(u, scheme), context
            )
        out = np.zeros(len(automata), dtype=np.int64)
        for scheme, w in self._parts(automata):
            uu = None if u is None else self._uniforms_of(np.asarray(u)[w], scheme)
            rows, which = runs[w], automata[w]  # type: ignore[index]
            out[w] = scheme.choose(self.state, rows, which, uu, context)
        return out

    def _apply(self, method: str, runs: Index, automata: Index, *rows: Any) -> None:
        """Call ``method`` of each automaton's scheme with its rows (``rows`` are per action)."""
        if self.only is not None:
            getattr(self.only, method)(self.state, runs, automata, *rows)
        elif isinstance(automata, int | np.integer):
            scheme = self.schemes[int(self.scheme_of[automata])]
            getattr(scheme, method)(self.state, runs, automata, *rows)
        else:
            for scheme, w in self._parts(automata):
                getattr(scheme, method)(
                    self.state, runs[w], automata[w], *(r[w] for r in rows)  # type: ignore[index]
                )

    def observe(self, runs: Index, automata: Index, actions: Index, y: Values) -> None:
        """The applied actions' outcomes to their schemes, then the observation counts."""
        observations = self.state["observations"]
        n = observations[runs, automata, actions]
        if self.only is None and not isinstance(automata, int | np.integer):
            y = np.asarray(y, dtype=float)
        self._apply("observe", runs, automata, actions, y, n)
        observations[runs, automata, actions] = n + 1

    def reinforce(self, runs: Index, automata: Index, actions: Index, j: Any) -> None:
        """Whole automata updated from their actions' J by their schemes; then the counts."""
        updates = self.state["updates"]
        k = updates[runs, automata]
        self._apply("reinforce", runs, automata, actions, j, k)
        updates[runs, automata] = k + 1


def production_estimates_of(
    program: Program, r_e: np.ndarray, c_e: np.ndarray, own: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(5.3)/(5.5) for every top automaton, any leading shape.

    The event estimates of every position of every production are gathered for a chunk of
    top automata at a time (at most :data:`hgdl.model.cost.GATHER_BYTES`; each automaton's product
    and sum run over its own positions, so a chunk changes no bit): a machine with many
    macro-states does not hold (..., A_top, K, L) arrays.

    Args:
        r_e, c_e: event estimates, (..., A_bottom).
        own: the top stage's own reliability estimates (direct reinforcement), (..., A_top, K).

    Returns:
        (R, C), each (..., A_top, K).
    """
    at, kt = program.top.size, program.top.width
    lead = r_e.shape[:-1]
    step = production_chunk(program, lead)
    if step >= at:
        return production_estimates_for(program, slice(None), r_e, c_e, own)
    r = np.empty(lead + (at, kt))
    c = np.empty(lead + (at, kt))
    for first in range(0, at, step):
        rows = slice(first, first + step)
        r[..., rows, :], c[..., rows, :] = production_estimates_for(
            program, rows, r_e, c_e, own[..., rows, :])
    return r, c


def production_chunk(program: Program, lead: tuple[int, ...]) -> int:
    """The top automata whose productions' event estimates (of leading shape ``lead``) are
    gathered at once: at most :data:`hgdl.model.cost.GATHER_BYTES` (at least one)."""
    kt, lp = program.top_event_shape
    return max(1, cost.GATHER_BYTES // max(1, int(np.prod(lead)) * kt * lp * 8))


def production_estimates_for(
    program: Program, rows: slice | np.ndarray, r_e: np.ndarray, c_e: np.ndarray,
    own: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(5.3)/(5.5) for the top automata ``rows`` (a slice or an integer array; ``own``:
    theirs), as :func:`production_estimates_of` computes them for every automaton: each
    automaton's product and sum run over its own positions, so the rows taken change no bit.

    The padding of a production's positions (-1) reads a last event column of 1.0 for the
    product and +0.0 for the sum (the neutral terms), so one gather gives every term."""
    idx = program.top_event_automata_of(rows)  # (A, K, L)
    direct = program.direct[rows]
    valid = idx >= 0
    lead = r_e.shape[:-1]
    padded = np.where(valid, idx, r_e.shape[-1])  # the padding at the neutral column
    if direct.all():
        r = np.array(own, dtype=float)  # a new array, as in the other cases
    else:
        r_n = np.concatenate([np.asarray(r_e, dtype=float), np.ones(lead + (1,))], axis=-1)
        r = prod_last(np.take(r_n, padded, axis=-1))
        nonempty = valid.any(axis=-1)
        if not nonempty.all():
            r = np.where(nonempty, r, program.empty_reliability[rows, None])
        if direct.any():
            r = np.where(direct[:, None], own, r)
    c_n = np.concatenate([np.asarray(c_e, dtype=float), np.zeros(lead + (1,))], axis=-1)
    c = sum_last(np.take(c_n, padded, axis=-1))
    return r, c


class HLSA:
    """Learning state and updates of a compiled machine for ``runs`` sample functions.

    Methods take ``runs`` and automaton / action indices either as equal-length integer arrays
    (many runs at once, each run at most once per call) or as plain integers (one run: the fast
    path of on-line use); results then have the corresponding shapes.
    """

    def __init__(self, program: Program, runs: int) -> None:
        self.program = program
        self.runs = runs
        self.bottom = StageLearning(program.bottom, runs, program)
        self.top = StageLearning(program.top, runs, program)

    # ------------------------------------------------------------------ decisions
    def automaton_of_event(self, events: np.ndarray, states: np.ndarray) -> np.ndarray:
        """Bottom automaton index of each (event, full-state index) pair."""
        return self.program.event_automaton[events, states]

    def choose_algorithm(self, runs: Index, automata: Index, u: Uniforms) -> Any:
        """Step 5(a): each run picks an algorithm of its event's automaton by random choice."""
        return self.bottom.choose(runs, automata, u, self)

    def choose_production(self, runs: Index, automata: Index, u: Uniforms) -> Any:
        """Step 4: each run picks a production of its subset's automaton by random choice."""
        return self.top.choose(runs, automata, u, self)

    def derive_production(
        self, runs: Index, nonterminals: Index, states: Index, u: Uniforms
    ) -> tuple[Any, Any, Any, Any]:
        """One production of step 4's random leftmost derivation, the rule both the lockstep
        simulation and the learner derive tasks by: in its (believed) macro-state, the top
        automaton of each run's nonterminal (production subset) chooses a production.

        Arrays for many runs, plain integers for one (like :meth:`choose_production`).

        Returns:
            (automata, action slots, production ids, next nonterminals (-1: the task ends)).
        """
        prog = self.program
        automata = prog.subset_automaton[nonterminals, states]
        slots = self.choose_production(runs, automata, u)
        productions = prog.subset_productions[nonterminals, slots]
        return automata, slots, productions, prog.production_next[productions]

    # ------------------------------------------------------------------ estimates
    def event_estimates(self, runs: Index | slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """(5.1)/(5.2): event R and C as probability-weighted means over its algorithms.

        Returns:
            (R, C), each of shape (n, A_bottom).
        """
        return event_estimates_of(
            self.bottom.probabilities()[runs],
            self.bottom.reliabilities()[runs],
            self.program.bottom.cost,
        )

    def production_estimates(
        self, runs: Index | slice = slice(None), automata: Index | None = None
    ) -> tuple[Any, Any]:
        """(5.3)/(5.5): production C as the sum and R as the product over its own events.

        A production with no events keeps R = ``empty_reliability`` (0.5) and C = 0; under direct
        reinforcement R is the production's own estimate of task success (binding choice 8).

        Args:
            runs: which runs (n of them).
            automata: top automaton per run, shape (n,); None for all automata.

        Returns:
            (R, C) of shape (n, K) with ``automata`` given, else (n, A_top, K).
        """
        prog = self.program
        r_e, c_e = self.event_estimates(runs)
        if np.ndim(r_e) == 1:  # one run, one automaton
            assert automata is not None
            idx = prog.top_event_automata_of(automata)  # (K, L)
            valid = idx >= 0
            r_ev = np.where(valid, r_e[idx], 1.0)
            c = np.where(valid, c_e[idx], 0.0).sum(axis=-1)
            if prog.direct[automata]:
                return self.top.reliabilities()[runs, automata], c
            r = np.where(valid.any(axis=-1), r_ev.prod(axis=-1), prog.empty_reliability[automata])
            return r, c
        if automata is None:
            return production_estimates_of(prog, r_e, c_e, self.top.reliabilities()[runs])
        n = r_e.shape[0]
        idx = prog.top_event_automata_of(np.asarray(automata))  # (n, K, L)
        direct = prog.direct[automata][:, None]
        empty_r = prog.empty_reliability[automata][:, None]
        own = self.top.reliabilities()[runs, automata]
        valid = idx >= 0
        rows = np.arange(n).reshape((n,) + (1,) * (idx.ndim - 1))
        safe = np.where(valid, idx, 0)
        r_ev = np.where(valid, r_e[rows, safe], 1.0)
        c_ev = np.where(valid, c_e[rows, safe], 0.0)
        has_events = valid.any(axis=-1)
        r = np.where(has_events, np.prod(r_ev, axis=-1), empty_r)
        c = np.sum(c_ev, axis=-1)
        r = np.where(direct, own, r)
        return r, c

    # ------------------------------------------------------------------ updates
    @staticmethod
    def _single(stage: Stage, runs: Index, automata: Index, learning: StageLearning) -> bool:
        """Count the update and return True when every automaton has one action (p stays 1)."""
        if isinstance(automata, int | np.integer):
            single = stage.single[automata]
        else:
            single = bool(np.all(stage.actions[automata] == 1))
        if single:
            updates = learning.state["updates"]
            updates[runs, automata] = updates[runs, automata] + 1
            return True
        return False

    def update_event(self, runs: Index, automata: Index, algorithms: Index, y: Values) -> None:
        """Step 5(c): the applied algorithm's outcome observed, then the automaton reinforced
        with its algorithms' J of (5.19).  ``runs`` must not repeat within one call."""
        st = self.program.bottom
        self.bottom.observe(runs, automata, algorithms, y)
        if self._single(st, runs, automata, self.bottom):
            return
        if not self.bottom.needs_cost_function:
            self.bottom.reinforce(runs, automata, algorithms, None)
            return
        j = est.cost_function(self.bottom.reliabilities()[runs, automata], st.cost[automata])
        self.bottom.reinforce(runs, automata, algorithms, j)

    def update_subset(self, runs: Index, automata: Index, slots: Index, y_task: Values) -> None:
        """Steps 6-7 for one expanded subset per run: (5.5), (5.3)-(5.4), (5.23) to the scheme.

        Under direct reinforcement the applied production first observes ``y_task``.
        """
        st = self.program.top
        direct = self.program.direct[automata]
        if np.ndim(direct) == 0:
            if direct:
                self.top.observe(runs, automata, slots, y_task)
        elif direct.any():
            d = np.flatnonzero(direct)
            assert isinstance(runs, np.ndarray) and isinstance(automata, np.ndarray)
            assert isinstance(slots, np.ndarray) and isinstance(y_task, np.ndarray)
            self.top.observe(runs[d], automata[d], slots[d], y_task[d])
        if self._single(st, runs, automata, self.top):
            return
        if not self.top.needs_cost_function:  # (5.3)-(5.5) not needed by the update
            self.top.reinforce(runs, automata, slots, None)
            return
        r, c = self.production_estimates(runs, automata)
        self.top.reinforce(runs, automata, slots, est.cost_function(r, c))
