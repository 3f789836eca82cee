"""Base-2 logarithms with the same bits on every CPU: the C library's ``log2``.

Every entropy of hgdl (``p log2 p`` of :func:`hgdl.theory.entropy.plogp`, the simulation's
entropy series) takes its logarithms here. numpy's ``np.log2`` of float64 is the C library's
``log2`` applied element by element on most CPUs, but on CPUs with AVX-512 numpy takes a SIMD
routine (Intel's SVML) whose results differ from the C library's in the last place for some
arguments: the same description analysed on two machines would report entropies an ulp apart.
:func:`log2` therefore uses ``np.log2`` only where it gives the C library's bits on a probe of
arguments, and otherwise applies :func:`math.log2` (the C library's) element by element, slower
by about ten times.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["log2", "numpy_is_libm"]

Array = NDArray[np.float64]

_ROUTE: list[bool] = []  # [numpy's log2 gives the C library's bits], decided at first use


def _spread(count: int, step: float) -> Array:
    """``count`` points of [0, 1) spread evenly without a pattern the logarithm's routines
    could follow: the fractional parts of ``i * step`` for an irrational ``step`` (a Weyl
    sequence; no random generator, whose import a simulation would otherwise pay)."""
    values: Array = np.arange(1, count + 1, dtype=np.float64) * step % 1.0
    return values


def _probe() -> Array:
    """Arguments spread over the whole range of positive doubles, and many near 1 (where the
    SIMD and scalar routines differ most), fixed so every process decides the same way."""
    return np.concatenate([
        np.exp2(-1074.0 + 2098.0 * _spread(4096, 0.6180339887498949)),  # (sqrt(5) - 1) / 2
        _spread(4096, 0.41421356237309515),  # sqrt(2) - 1
        1.0 + 2.0 ** -8 * (2.0 * _spread(2048, 0.7320508075688772) - 1.0),  # sqrt(3) - 1
        np.arange(1.0, 2049.0),
    ])


def numpy_is_libm() -> bool:
    """True when ``np.log2`` gives :func:`math.log2`'s bits on every probe argument (decided once
    per process)."""
    if not _ROUTE:
        x = _probe()
        _ROUTE.append(bool(np.array_equal(np.log2(x), _libm(x))))
    return _ROUTE[0]


def _libm(x: Array) -> Array:
    flat = x.ravel()
    return np.fromiter(map(math.log2, flat.tolist()), dtype=np.float64,
                       count=flat.size).reshape(x.shape)


def log2(x: Array, out: Array | None = None) -> Array:
    """The C library's ``log2`` of every element of ``x`` (float64), into ``out`` if given.

    Only for positive arguments (as every caller passes): zeros, negatives and NaN are the
    caller's to keep away (they raise ``ValueError`` where numpy's route is not taken).
    """
    if numpy_is_libm():
        return np.log2(x, out=out)
    values = _libm(np.asarray(x, dtype=np.float64))
    if out is None:
        return values
    out[...] = values
    return out
