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
    lead = values.shape[:-1]
    rows = int(np.prod(lead, dtype=np.int64))
    flat = index.reshape(rows, -1) + values.shape[-1] * np.arange(rows, dtype=np.int64)[:, None]
    return values.reshape(-1).take(flat).reshape(index.shape)  # type: ignore[no-any-return]
