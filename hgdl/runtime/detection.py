"""Change detection in the runtime: a detector per automaton on its success stream.

Beyond the thesis (docs/state.md): an event whose learning settings say ``detect page_hinkley``
or ``detect cusum`` (:mod:`hgdl.theory.change_detection`) feeds every outcome y of its automata
to a detector of that automaton; a production subset whose own ``learning`` block says so feeds
the task verdict y of every task its automata derived (steps 6-7) to a detector of that top
automaton.  On an alarm the automaton's estimates restart from their priors
(R^(0) of (6.10), no observations, Fu's running means 0); with ``restart all`` its probabilities
restart from p(0) too, with the update count 0 (so (5.20) moves them at gain 1/2 again).  A
scheme whose probabilities are not an array of its own (derived from its estimates) restarts
wholly either way.

Alarms are counted per automaton and run; :class:`Detection` keeps, per run, the iteration of
its first alarm at or after each scheduled switch (detection delay) and the alarms before the
first switch (false alarms).
"""

from __future__ import annotations

import numpy as np

from hgdl.runtime.hlsa import StageLearning
from hgdl.runtime.program import Program
from hgdl.runtime.views import detectors_of
from hgdl.theory import change_detection as cd


class Detection:
    """The detectors of one stage of a program ("bottom" or "top") for ``runs`` sample
    functions."""

    def __init__(self, program: Program, learning: StageLearning, runs: int,
                 stage: str = "bottom") -> None:
        self.learning = learning
        per_automaton = detectors_of(program, stage)
        self.detectors = list(dict.fromkeys(d for d in per_automaton if d is not None))
        #: index into ``detectors`` of each bottom automaton, -1 where none
        self.of = np.array(
            [-1 if d is None else self.detectors.index(d) for d in per_automaton], dtype=np.int64
        )
        self.active = bool(self.detectors)
        size = learning.stage.size
        self.stats = {
            g: cd.initial(d.method, (runs, size)) for g, d in enumerate(self.detectors)
        }
        self.alarms = np.zeros((runs, size), dtype=np.int64)
        self.initial = {k: v.copy() for k, v in learning.state.items()} if self.active else {}
        if self.active:
            self.initial["observations"][...] = 0.0
            self.initial["updates"][...] = 0.0
        self.kept = self._probability_keys()
        switches = sorted({s.iteration for s in program.schedule})
        self.switches = np.array(switches, dtype=np.int64)
        #: per run and switch: the first iteration with an alarm at or after it (-1: none yet)
        self.first_alarm = np.full((runs, len(switches)), -1, dtype=np.int64)
        #: per run: alarms before the first switch (all alarms when nothing is scheduled)
        self.false_alarms = np.zeros(runs, dtype=np.int64)

    def _probability_keys(self) -> set[str]:
        """The state arrays that hold probabilities (kept by ``restart estimates``)."""
        out = {"updates"}
        for scheme in self.learning.schemes:
            p = scheme.probabilities(self.learning.state)
            out |= {k for k, v in self.learning.state.items() if v is p}
        return out

    def observe(
        self, iteration: int, runs: np.ndarray, automata: np.ndarray, y: np.ndarray
    ) -> None:
        """Each run's outcome to its automaton's detector; alarms restart the automata."""
        g_of = self.of[automata]
        for g, detector in enumerate(self.detectors):
            sel = g_of == g
            if not sel.any():
                continue
            r, a = runs[sel], automata[sel]
            stats = self.stats[g]
            mine = {k: v[r, a] for k, v in stats.items()}
            new, alarm = cd.step(detector, mine, y[sel])
            for k, v in new.items():
                stats[k][r, a] = v
            if alarm.any():
                self._restart(detector, r[alarm], a[alarm], iteration)

    def _restart(self, detector: cd.Detector, runs: np.ndarray, automata: np.ndarray,
                 iteration: int) -> None:
        self.alarms[runs, automata] += 1
        state = self.learning.state
        for key, values in state.items():
            if detector.reset_probabilities or key not in self.kept:
                values[runs, automata] = self.initial[key][runs, automata]
        if len(self.switches) == 0 or iteration < self.switches[0]:
            np.add.at(self.false_alarms, runs, 1)
        else:
            s = int(np.searchsorted(self.switches, iteration, side="right")) - 1
            first = self.first_alarm[runs, s]
            self.first_alarm[runs, s] = np.where(first < 0, iteration, first)
