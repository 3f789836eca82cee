"""The spread over runs in C (``spread_kernel.c``): the standard deviation, and the quantiles
that need no sort, with numpy's bits.

:func:`hgdl.runtime.spread.spread_of` calls :func:`scan` for each block of iterations, then
sorts the slices it copied out with numpy (contiguous rows) and interpolates; where
:func:`load` gives no library (``HGDL_KERNEL=0``, a small job on a cold cache, no compiler) the
numpy path computes the same bits.  The library follows the simulation kernel's
rule (:mod:`hgdl.runtime.kernel`): ``HGDL_KERNEL=0`` never, ``1`` always (compiled on first
use), otherwise where it is cached or the job has at least :data:`~hgdl.runtime.kernel.BUILD_AT`
runs x iterations; without a compiler, one ``RuntimeWarning``.  It is cached on disk as every
compiled part of hgdl is (:mod:`hgdl.native`).
"""

from __future__ import annotations

import ctypes
import os
from typing import Any

import numpy as np

from hgdl import native
from hgdl.runtime.kernel import _enum

__all__ = ["KINDS", "load", "scan"]

_NAME = "spread_kernel"
_SOURCE = native.source(os.path.join(os.path.dirname(__file__), "kernel", "spread_kernel.c"))
_FLAGS = (*native.FLAGS, "-O3", "-funroll-loops", "-ffp-contract=off", "-fno-strict-aliasing")
_LOADED: dict[str, Any] = {}
_POINTER = ctypes.c_void_p


def _open(name: str, path: str) -> Any:
    function = ctypes.CDLL(str(path)).spread_scan
    function.argtypes = [_POINTER, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64, _POINTER,
                         _POINTER, ctypes.c_int64, ctypes.c_int, _POINTER, _POINTER, _POINTER,
                         _POINTER]
    function.restype = ctypes.c_int64
    return function


def _warn(reason: str) -> bool:
    return native.warn_once(
        _NAME,
        f"hgdl: cannot compile the spread reduction ({reason}); reducing with numpy "
        "(same results, slower)",
    )


def load(build: bool) -> Any | None:
    """The C function, or None (``HGDL_KERNEL=0``; not cached and ``build`` False; no
    compiler)."""
    from hgdl.runtime.kernel import mode

    if mode() == "numpy":
        return None
    return native.library_once(_LOADED, _NAME, _SOURCE, _open, (OSError, AttributeError), _warn,
                               build, flags=_FLAGS)


def _address(array: np.ndarray) -> int:
    return int(array.ctypes.data)


#: the kinds of slice spread_scan returns, by name (spread_kernel.c's enum kind)
KINDS = _enum(_SOURCE, "kind")


def scan(
    function: Any, values: np.ndarray, std: np.ndarray, quantiles: np.ndarray, rows: np.ndarray
) -> tuple[np.ndarray, int] | None:
    """One call of ``spread_scan`` (``function``, from :func:`load`): ``std`` (its, W) and the
    quantiles of the constant slices written, the slices to sort copied to ``rows``.

    ``values`` (its, runs, W) C-contiguous float64; ``std`` C-contiguous; ``quantiles``
    (len(QUANTILES), its, W) with each quantile's (its, W) C-contiguous; ``rows`` at least
    (its * W, runs), C-contiguous.  Returns (kind, rows written): kind (its, W) is
    ``KINDS["QUANTILES_WRITTEN"]``, ``KINDS["SORT"]`` (the slices in ``rows``, in order) or
    ``KINDS["NUMPY_QUANTILE"]`` (a slice holding both -0.0 and +0.0); or None when some value is
    not finite (what was written is not to be used).
    """
    its, n, w = values.shape
    kind = np.empty((its, w), dtype=np.uint8)
    scratch = np.empty(3 * w)
    work = np.empty(2 * w, dtype=np.uint64)
    qstride = quantiles.strides[0] // 8
    written = function(_address(values), its, n, w, _address(std), _address(quantiles),
                       qstride, len(quantiles), _address(kind), _address(rows),
                       _address(scratch), _address(work))
    return None if written < 0 else (kind, int(written))
