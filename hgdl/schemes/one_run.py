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

:class:`StageLists` holds a compiled stage's constants (prior, confidence, costs, ...) as
Python lists, built once per view.
"""

from __future__ import annotations

from array import array
from collections.abc import Mapping
from typing import Any

import numpy as np


class StageLists:
    """A compiled stage's per-automaton constants as Python lists (row a: automaton a)."""

    def __init__(self, stage: Any) -> None:
        self.width: int = int(stage.width)
        self.mask: list[list[bool]] = stage.mask.tolist()
        self.cost: list[list[float]] = stage.cost.tolist()
        self.initial: list[list[float]] = stage.initial.tolist()
        self.prior: list[list[float]] = stage.prior.tolist()
        self.confidence: list[list[float]] = stage.confidence.tolist()
        self.forgetting_reliability: list[float] = stage.forgetting_reliability.tolist()
        self.forgetting_probability: list[float] = stage.forgetting_probability.tolist()
        self.acceleration: list[bool] = stage.acceleration.tolist()
        self.actions: list[int] = [int(n) for n in stage.actions.tolist()]
        self.accelerates: bool = bool(stage.accelerates)


class OneRunState(dict[str, memoryview]):
    """Run 0 of a stage's state arrays: name -> flat memoryview of floats.

    An action array (runs, A, K) is indexed ``a * width + k``, an automaton array (runs, A) by
    ``a``.  Reading gives Python floats; writing goes into the arrays.
    """

    def __init__(self, state: Mapping[str, np.ndarray], stage: Any) -> None:
        super().__init__()
        self.arrays = state
        self.lists = StageLists(stage)
        self.width = self.lists.width
        for key, values in state.items():
            if values.dtype != np.float64 or not values.flags.c_contiguous:
                raise ValueError(f"state array {key!r} is not a contiguous float array")
            self[key] = memoryview(values[0].reshape(-1))

    def row(self, key: str, a: int) -> list[float]:
        """Automaton ``a``'s values of the action array ``key``."""
        o = a * self.width
        values: list[float] = self[key][o:o + self.width].tolist()  # type: ignore[assignment]
        return values

    def set_row(self, key: str, a: int, values: list[float]) -> None:
        """Write automaton ``a``'s values of the action array ``key``."""
        o = a * self.width
        self[key][o:o + self.width] = array("d", values)
