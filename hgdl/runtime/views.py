"""What a program's runs read besides their learning and the reliability tables, found from the
program alone: the views of the believed state (steps 8-9 of the execution algorithm, 5.7) and
the change detector of each automaton.

A *view* is one way of composing a full state from sources (true value, initial value or an
estimator, per variable); each event (5.5: the state it sees) and each production subset (its
macro-state, composed as the file declares) reads one view (:mod:`hgdl.runtime.estimation`).
:class:`Views` is what the lockstep and the recorded series read of a program none of whose views
reads an estimator (every view the true state, ``observed yes``, or the initial one), and the
base of :class:`hgdl.runtime.estimation.Estimation` for one that estimates.  So a machine that
estimates nothing and detects no change (the thesis's table-driven machines) is simulated without
importing the estimators, the HMM filter or the detectors (:mod:`hgdl.runtime.estimation`,
:mod:`hgdl.theory.filtering`, :mod:`hgdl.runtime.detection`): the lockstep imports them where it
runs a program that uses them.
"""

from __future__ import annotations

import numpy as np

from hgdl.model import observation as ob
from hgdl.model.states import subset_sees
from hgdl.runtime.program import Program
from hgdl.theory import change_detection as cd

__all__ = ["Views", "detectors_of", "detects", "views_of"]


def views_of(program: Program) -> tuple[list[tuple[ob.Source, ...]], np.ndarray, np.ndarray]:
    """The distinct views, the view of each event and the view of each nonterminal (subset)."""
    env = program.settings.environment
    declared = {e.name for e in env.estimators}
    default = {v: k for v, k in env.estimates if k in declared}
    observed = env.observed
    machine = program.machine

    def fallback(source: ob.Source) -> ob.Source:  # an estimator the environment lacks (held)
        if source in (ob.TRUE, ob.INITIAL) or source in declared:
            return source
        return ob.TRUE if observed else ob.INITIAL

    def event_source(event_index: int, variable: str) -> ob.Source:
        event = machine.events[event_index]
        return fallback(ob.source_of(variable, observed, default, event.estimates))

    views: dict[tuple[ob.Source, ...], int] = {}

    def view(sources: tuple[ob.Source, ...]) -> int:
        return views.setdefault(sources, len(views))

    base = tuple(ob.source_of(v, observed, default) for v in program.variables)
    view(base)
    event_view = np.zeros(len(machine.events), dtype=np.int64)
    for e, event in enumerate(machine.events):
        sources = list(base)
        for v, name in enumerate(program.variables):
            if name in event.sees:
                sources[v] = event_source(e, name)
        event_view[e] = view(tuple(sources))
    index = {e.name: i for i, e in enumerate(machine.events)}
    subset_view = np.zeros(len(program.nonterminals), dtype=np.int64)
    for nt, key in enumerate(program.nonterminals):
        own = machine.subset_estimates.get(key, {})
        sees = subset_sees(machine, *key)
        sources = list(base)
        for v, name in enumerate(program.variables):
            if name in own and name in sees:
                sources[v] = event_source(index[own[name]], name)
        subset_view[nt] = view(tuple(sources))
    return list(views), event_view, subset_view


class Views:
    """The views of a program's believed state and the estimators they read."""

    def __init__(self, program: Program) -> None:
        self.program = program
        self.views, self.event_view, self.subset_view = views_of(program)
        used = {s for view in self.views for s in view if s not in (ob.TRUE, ob.INITIAL)}
        #: the environment's estimators some view reads, in their declared order
        self.estimators: list[ob.Estimator] = [
            e for e in program.settings.environment.estimators if e.name in used]
        var = {name: i for i, name in enumerate(program.variables)}
        #: the variable each of :attr:`estimators` estimates (its index)
        self.variable = [var[e.variable] for e in self.estimators]
        #: whether any view reads an estimator (otherwise the views are the true / initial state)
        self.active = bool(self.estimators)
        #: a single view: every event and subset believes the same state
        self.single = len(self.views) == 1

    def snapshot(self) -> dict[str, np.ndarray]:
        """The raw arrays the results record of the estimates: none without estimators."""
        return {}


def detectors_of(program: Program, stage: str) -> list[cd.Detector | None]:
    """The detector of every automaton of ``stage`` ("bottom": its event's learning settings;
    "top": its subset's own), None where it has none."""
    if stage == "bottom":
        events = {e.name: i for i, e in enumerate(program.machine.events)}
        return [program.settings.event_learning[events[name]].detector
                for name in program.bottom.names]
    subsets = {f"{c}/{p}": (c, p) for c, p in program.nonterminals}
    return [program.settings.subset_learning[subsets[name]].detector
            for name in program.top.names]


def detects(program: Program, stage: str) -> bool:
    """Whether a change detector watches some automaton of ``stage`` ("bottom" or "top"):
    read from the learning settings of its owners (each event, each subset), which
    :func:`detectors_of` repeats for each of their automata."""
    if stage == "bottom":
        return any(lrn.detector is not None for lrn in program.settings.event_learning)
    return any(program.settings.subset_learning[nt].detector is not None
               for nt in program.nonterminals)
