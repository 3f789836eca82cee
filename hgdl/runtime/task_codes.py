"""The code of each task run's task: an integer naming its event string, so that the tasks of
every run and task run are counted with integer operations (:func:`task_counts`).

The accumulator encodes each task run's tasks (:meth:`TaskCodes.encode`); the compiled kernel
numbers them by the same rule as it derives them (:meth:`TaskCodes.arithmetic` says where).
"""

from __future__ import annotations

import numpy as np

__all__ = ["DENSE_CODES", "TaskCodes", "task_counts"]

#: task codes below this are counted through a table of every code (above: np.unique's sort)
DENSE_CODES = 1 << 22


def task_counts(codes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct codes of ``codes`` (task runs, runs), increasing (``np.unique``'s), and how
    many runs derived each at each task run, (codes, task runs): without a sort when the codes
    (non-negative, :class:`TaskCodes`) are below :data:`DENSE_CODES`."""
    done = len(codes)
    top = int(codes.max(initial=0)) + 1
    if codes.min(initial=0) >= 0 and top <= DENSE_CODES:
        seen = np.zeros(top, dtype=bool)
        seen[codes.ravel()] = True
        values = np.flatnonzero(seen)
        index = np.zeros(top, dtype=np.int64)
        index[values] = np.arange(len(values))
        inverse = index[codes]
    else:
        values, inverse = np.unique(codes, return_inverse=True)
        inverse = inverse.reshape(codes.shape)
    cells = (inverse * done + np.arange(done)[:, None]).ravel()
    counts = np.bincount(cells, minlength=len(values) * done)
    return values, counts.reshape(len(values), done)



class TaskCodes:
    """An integer naming each task (its event string), so tasks are counted with np.unique.

    Short tasks are numbered arithmetically (digits = event index + 1); long ones through a
    table of the tasks seen so far.
    """

    def __init__(self, events: int) -> None:
        self.base = events + 1
        self._table: dict[tuple[int, ...], int] = {}
        #: width -> the digits' weights base^0..base^(width-1), for the widths numbered
        #: arithmetically (base^width < 2^62)
        self._weights: dict[int, np.ndarray] = {}

    def arithmetic(self, width: int) -> bool:
        """Whether tasks of ``width`` positions are numbered arithmetically: the sum of
        (event index + 1) base^position, exact in int64 (base^width < 2^62)."""
        return bool(self.base ** width < 2**62)

    def encode(self, tasks: np.ndarray) -> np.ndarray:
        """The code of each row of ``tasks`` (n, L) (event indices, -1 padded), shape (n,)."""
        width = tasks.shape[1]
        weights = self._weights.get(width)
        if weights is None and self.arithmetic(width):
            weights = self._weights[width] = self.base ** np.arange(width, dtype=np.int64)
        if weights is not None:
            return (tasks + 1) @ weights
        table = self._table  # keyed by the events alone (task arrays may widen, -1 padded)
        return np.array(
            [table.setdefault(tuple(row[: row.index(-1)] if -1 in row else row), len(table))
             for row in tasks.tolist()], dtype=np.int64
        )

    def decode(self, code: int) -> tuple[int, ...]:
        """The event indices of the task numbered ``code`` by :meth:`encode`."""
        if self._table:
            row = next(k for k, v in self._table.items() if v == code)
            return tuple(e for e in row if e >= 0)
        events = []
        while code:
            code, digit = divmod(code, self.base)
            events.append(digit - 1)
        return tuple(e for e in events if e >= 0)
