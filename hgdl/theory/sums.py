"""Sums and products over the last axis, bit for bit numpy's, fast for short axes.

numpy reduces a short last axis element by element in an inner loop per row, which costs far
more than the arithmetic when the axis holds a few actions or task positions and the leading
axes hold (task runs x runs).  For fewer than :data:`SEQUENTIAL` terms ``np.sum`` adds them in
order starting from +0.0 (pairwise summation only begins at 8 terms) and ``np.prod`` multiplies
them in order, so adding / multiplying whole slices in the same order gives the same bits
(signed zeros included); longer axes are left to numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SEQUENTIAL", "sum_last", "prod_last", "dot_rows"]

#: Axes shorter than this are reduced slice by slice (numpy's pairwise summation starts at 8).
SEQUENTIAL = 8


def sum_last(x: np.ndarray) -> np.ndarray:
    """``np.sum(x, axis=-1)``, the same bits."""
    x = np.asarray(x)
    n = x.shape[-1]
    if n >= SEQUENTIAL or x.dtype.kind != "f" or x.ndim == 1:
        return np.sum(x, axis=-1)  # type: ignore[no-any-return]
    out = np.add(0.0, x[..., 0]) if n else np.zeros(x.shape[:-1], dtype=x.dtype)
    for j in range(1, n):
        out += x[..., j]
    return out


def prod_last(x: np.ndarray) -> np.ndarray:
    """``np.prod(x, axis=-1)``, the same bits (numpy multiplies in order at any length)."""
    x = np.asarray(x)
    n = x.shape[-1]
    if n >= SEQUENTIAL or x.dtype.kind != "f" or x.ndim == 1 or n == 0:
        return np.prod(x, axis=-1)  # type: ignore[no-any-return]
    out = x[..., 0].copy()
    for j in range(1, n):
        out *= x[..., j]
    return out


def dot_rows(p: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``[p[i] @ r[i] for i in rows]`` of two (rows, n) arrays, the same bits as each row's
    product when the rows are contiguous: the rows stacked as (1, n) @ (n, 1) products, which
    numpy's matmul hands to the same vector dot (BLAS ``ddot``) as a contiguous 1-D product
    (a strided 1-D product is numpy's own loop instead)."""
    p = np.ascontiguousarray(p, dtype=float)
    r = np.ascontiguousarray(r, dtype=float)
    return np.matmul(p[:, None, :], r[:, :, None])[:, 0, 0]  # type: ignore[no-any-return]
