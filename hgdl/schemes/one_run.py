"""One run's view of a stage's learning state, on Python numbers (the on-line learner's path).

The learner (:mod:`hgdl.runtime.learner`) holds one sample function in the same arrays
(runs, A, K) the lockstep simulation holds many in.  Numpy costs a few microseconds a call
whatever the size, so on one run a scheme works faster on Python floats: a scheme that sets
:attr:`hgdl.schemes.base.Scheme.one_run` accepts, in place of the state dict, a
:class:`OneRunState` (``isinstance`` tells them apart) and computes with the same functions of
:mod:`hgdl.theory.estimators` on floats and lists, in the same order, so both paths give the
same bits.  The view reads and writes the arrays themselves (flat memoryviews of run 0), so
nothing is copied back: the arrays stay the learning state of record for snapshots, state files
and change detection.

A row of the view is one automaton's *real* actions: a compiled stage puts them first in its
slots (:func:`leading`), and the padded slots after them hold p = 0 and are never chosen, so
the elementwise updates of (5.18)-(5.26) leave them as they are on arrays and a choice by the
inverse CDF ends within the real actions.  Sums over the actions
(:func:`ordered_sum`) add them in order from +0.0 below eight slots, as numpy does; from eight
slots numpy sums pairwise over the whole padded row, and :meth:`OneRunState.full` gives that
row.

:class:`StageLists` holds a compiled stage's constants (prior, confidence, costs, ...) as
Python lists cut to those rows, built once per view.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from hgdl.theory.sums import SEQUENTIAL

#: numpy adds fewer terms than this one after the other (pairwise summation from here)
PAIRWISE = SEQUENTIAL


def ordered_sum(values: list[float]) -> float:
    """The sum ``np.sum`` gives for these values (in order from +0.0 below :data:`PAIRWISE`
    terms, else numpy's own)."""
    if len(values) < PAIRWISE:
        total = 0.0
        for x in values:
            total += x
        return total
    return float(np.sum(np.array(values)))


def leading(stage: Any) -> bool:
    """Whether every automaton's real actions are its first slots (as compiled)."""
    mask = np.asarray(stage.mask, dtype=bool)
    actions = mask.sum(axis=1)
    return bool((mask == (np.arange(mask.shape[1]) < actions[:, None])).all())


class StageLists:
    """A compiled stage's per-automaton constants as Python lists (row a: automaton a's real
    actions; per automaton: one number)."""

    def __init__(self, stage: Any) -> None:
        self.width: int = int(stage.width)
        self.actions: list[int] = [int(n) for n in np.asarray(stage.mask).sum(axis=1).tolist()]

        def rows(table: np.ndarray) -> list[list[Any]]:
            return [row[:n] for row, n in zip(table.tolist(), self.actions, strict=True)]

        self.cost: list[list[float]] = rows(stage.cost)
        self.initial: list[list[float]] = rows(stage.initial)
        self.prior: list[list[float]] = rows(stage.prior)
        self.confidence: list[list[float]] = rows(stage.confidence)
        self.forgetting_reliability: list[float] = stage.forgetting_reliability.tolist()
        self.forgetting_probability: list[float] = stage.forgetting_probability.tolist()
        self.acceleration: list[bool] = stage.acceleration.tolist()
        self.accelerates: bool = bool(stage.accelerates)
        #: the whole padded cost rows, for sums over eight slots or more (numpy's pairwise order)
        self.full_cost: list[list[float]] = stage.cost.tolist()


class OneRunState(dict[str, Any]):
    """Run 0 of a stage's state arrays: name -> flat memoryview of floats.

    An action array (runs, A, K) is indexed ``a * width + k`` (:attr:`offset` ``[a] + k``), an
    automaton array (runs, A) by ``a``.  Reading gives Python floats; writing goes into the
    arrays.  The stage's real actions must lead its slots (:func:`leading`).
    """

    def __init__(self, state: Mapping[str, np.ndarray], stage: Any) -> None:
        super().__init__()
        if not leading(stage):
            raise ValueError("the stage's real actions do not lead its slots")
        self.arrays = state
        self.lists = StageLists(stage)
        self.width = w = self.lists.width
        for key, values in state.items():
            if values.dtype != np.float64 or not values.flags.c_contiguous:
                raise ValueError(f"state array {key!r} is not a contiguous float array")
            self[key] = memoryview(values[0].reshape(-1))
        #: where automaton a's row starts in an action array
        self.offset: list[int] = [a * w for a in range(len(self.lists.actions))]
        #: automaton a's real actions in an action array
        self.rows: list[slice] = [slice(o, o + n)
                                  for o, n in zip(self.offset, self.lists.actions, strict=True)]
        #: automaton a's whole padded row
        self.full_rows: list[slice] = [slice(o, o + w) for o in self.offset]

    def row(self, key: str, a: int) -> list[float]:
        """Automaton ``a``'s values of the action array ``key``, one per real action."""
        values: list[float] = self[key][self.rows[a]].tolist()
        return values

    def full(self, key: str, a: int) -> list[float]:
        """Automaton ``a``'s whole padded row of the action array ``key``."""
        values: list[float] = self[key][self.full_rows[a]].tolist()
        return values

    def set_row(self, key: str, a: int, values: list[float]) -> None:
        """Write automaton ``a``'s real actions' values of the action array ``key``."""
        target = self[key]
        o = self.offset[a]
        for x in values:
            target[o] = x
            o += 1
