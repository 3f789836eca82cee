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
