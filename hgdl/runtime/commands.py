"""Issuing commands at every task run, for all runs at once (:mod:`hgdl.model.commands`).

Each run issues its own command: a trigger on its world's features, else the schedule, else a
draw from ``Pr{c|x}`` in its true state with one uniform of its choice stream (drawn only when
some row leaves a choice, so a machine that issues one command uses the streams as before).
The top-stage automata of each command learn only from the task runs of that command; the
event automata are shared by all commands (thesis 5.5: an automaton per event per state).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from hgdl.model.commands import CommandProcess, fixed
from hgdl.model.states import seen_states
from hgdl.runtime.program import Program


def process_of(program: Program, command: int | None) -> CommandProcess:
    """The file's process, or ``command`` issued at every task run when one is named."""
    n = len(program.machine.commands)
    if command is not None:
        return fixed(command, n)
    return program.machine.command_process or fixed(0, n)


class CommandIssuer:
    """The command each run issues at each task run."""

    def __init__(self, program: Program, command: int | None) -> None:
        self.program = program
        self.process = process_of(program, command)
        self.uniforms = 1 if self.process.draws else 0
        #: cumulative Pr{c|x} per full state, (n_states, nc)
        nc = len(program.machine.commands)
        # the rows read only the variables their conditions name: one row per state of those
        named = tuple(v for v in program.variables
                      if any(v == w for r in self.process.rows for w, _ in r.when))
        rows = [self.process.probabilities(dict(zip(named, key, strict=True)))
                if self.process.rows else (1.0,) + (0.0,) * (nc - 1)  # a schedule decides
                for key, _ in seen_states(program.variables, program.values, named)]
        self.cumulative = np.cumsum(np.array(rows, dtype=float), axis=1)[
            program.projected_index(named)]
        #: the command of each full state where no uniform is drawn (a row without choice)
        self.certain = np.argmax(self.cumulative >= 1.0 - 1e-12, axis=1)
        self.reads_features = bool(self.process.triggers)
        self.feature_names = tuple(f.name for f in self.process.features)
        self._last_features: tuple[bytes, ...] | None = None
        self._last_triggered = (np.zeros(0, dtype=bool), np.zeros(0, dtype=np.int64))

    def issue(
        self,
        iteration: int,
        true_state: np.ndarray,
        u: np.ndarray | None,
        features: Callable[[tuple[str, ...]], Mapping[str, np.ndarray]] | None = None,
    ) -> np.ndarray:
        """The command of every run at task run ``iteration``.

        Args:
            iteration: the task run (0-based).
            true_state: (n,) full-state index of each run.
            u: (n,) uniforms when :attr:`uniforms` is 1, else None.
            features: given the declared features' names, returns each as an array (n,) over
                the runs' world models (:mod:`hgdl.runtime.world_hooks`); called only with
                triggers.
        """
        n = len(true_state)
        scheduled = self.process.scheduled(iteration)
        if scheduled is not None:
            issued = np.full(n, scheduled, dtype=np.int64)
        elif u is None:
            issued = self.certain[true_state]
        else:
            cum = self.cumulative[true_state]
            issued = np.minimum((u[:, None] >= cum).sum(axis=1), cum.shape[1] - 1)
        if self.reads_features and features is not None:
            self._triggered(issued, features(self.feature_names))
        return issued.astype(np.int64, copy=False)  # (a new array in every branch)

    def _triggered(self, issued: np.ndarray, values: Mapping[str, np.ndarray]) -> None:
        """Overwrite ``issued`` where a trigger holds (the first that holds wins).

        The triggers are functions of the features alone: where the features equal the last
        task run's (a plant at rest, or outcomes drawn from a table), the last decisions hold.
        """
        key = tuple(values[name].tobytes() for name in self.feature_names)
        if key != self._last_features:
            decided = np.zeros(len(issued), dtype=bool)
            command = np.full(len(issued), -1, dtype=np.int64)
            for trigger in self.process.triggers:
                holds = trigger.condition.evaluate(values) & ~decided
                command[holds] = trigger.command
                decided |= holds
            self._last_features, self._last_triggered = key, (decided, command[decided])
        decided, command = self._last_triggered
        issued[decided] = command
