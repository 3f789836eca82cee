"""Small array helpers shared by the runtime."""

from __future__ import annotations

import numpy as np


def groups(values: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """(value, positions) for each distinct value, in increasing order; fast when all are equal."""
    if len(values) == 0:
        return []
    lo, hi = values.min(), values.max()
    if lo == hi:
        return [(int(lo), np.arange(len(values)))]
    return [(int(v), np.flatnonzero(values == v)) for v in np.unique(values)]


def take_rows(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``np.take_along_axis(values, index, axis=-1)`` for ``values`` (..., A) and integer
    ``index`` (..., M) of the same leading shape, through one flat ``take`` (no index grids)."""
    return values.reshape(-1).take(flat_rows(index, values.shape[-1]))  # type: ignore[no-any-return]


def flat_rows(index: np.ndarray, width: int) -> np.ndarray:
    """The flat positions, in an array (..., ``width``), of ``index`` (..., M): row by row of
    the leading axes, ``index`` plus ``width`` times the row's number (shaped as ``index``)."""
    rows = int(np.prod(index.shape[:-1], dtype=np.int64))
    return index + width * np.arange(rows, dtype=np.int64).reshape(index.shape[:-1] + (1,))
