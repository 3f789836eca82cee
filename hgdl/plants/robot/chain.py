"""The PUMA's forward-kinematics chain ``T_0^6 = T_0^1 T_1^2 ... T_5^6`` compiled to C.

:func:`hgdl.plants.robot.kinematics.forward_kinematics` builds the six modified-DH link
transforms (``link_transforms``) and multiplies them with numpy's ``@``, which for 4 x 4
matrices calls the BLAS ``dgemm`` once per matrix: most of the time of e4's path lengths
(200 poses per move) goes into those calls.  The C here builds each link transform from the
same ``cos q_i``, ``sin q_i`` (computed by numpy, whose SIMD ``cos``/``sin`` are not libm's)
with the same products, and multiplies 4 x 4 matrices as this machine's BLAS kernel does: each
entry ``c_ij = fma(a_i3, b_3j, fma(a_i2, b_2j, fma(a_i1, b_1j, a_i0 b_0j)))``.

Whether the BLAS numpy uses computes exactly that depends on the library and the processor, so
:func:`hgdl.plants.robot.kinematics.compiled_chain` checks it once per process: the C chain of
a set of random joint vectors must equal numpy's bit for bit, else it is not used (numpy's
chain runs; same results, slower).  Built
without contraction (``-ffp-contract=off``; the fused multiply-adds are explicit ``fma`` calls).
Cached on disk by :mod:`hgdl.native`.
"""

from __future__ import annotations

from functools import cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["SOURCE", "Kernel", "kernel", "chain", "segments"]

FloatArray = NDArray[np.float64]

SOURCE = """
#include <math.h>

/* c = a b for 4 x 4 row-major matrices, entry by entry as the BLAS kernel: fused multiply-adds
   over k = 1, 2, 3 onto a_i0 b_0j. */
#define PRODUCT(a, b, c) do { \\
    int i_, j_; \\
    for (i_ = 0; i_ < 4; ++i_) { \\
      for (j_ = 0; j_ < 4; ++j_) { \\
        double acc_ = (a)[4 * i_] * (b)[j_]; \\
        acc_ = fma((a)[4 * i_ + 1], (b)[4 + j_], acc_); \\
        acc_ = fma((a)[4 * i_ + 2], (b)[8 + j_], acc_); \\
        acc_ = fma((a)[4 * i_ + 3], (b)[12 + j_], acc_); \\
        (c)[4 * i_ + j_] = acc_; \\
      } \\
    } \\
  } while (0)

/* One chain of `links` links into result[16]: c_row, s_row the cos and sin of its joint angles;
   geometry (4, links): cos alpha_{i-1}, sin alpha_{i-1}, a_{i-1}, d_i. */
#define ONE_CHAIN(c_row, s_row, result) do { \
    double next_[16], link_[16]; \
    int i_, k_; \
    for (i_ = 0; i_ < links; ++i_) { \
      const double c = (c_row)[i_], s = (s_row)[i_]; \
      const double ca = geometry[i_], sa = geometry[links + i_]; \
      const double a = geometry[2 * links + i_], d = geometry[3 * links + i_]; \
      double* target = i_ == 0 ? (result) : link_; \
      target[0] = c;  target[1] = -s;  target[2] = 0.0;  target[3] = a; \
      target[4] = s * ca;  target[5] = c * ca;  target[6] = -sa;  target[7] = -sa * d; \
      target[8] = s * sa;  target[9] = c * sa;  target[10] = ca;  target[11] = ca * d; \
      target[12] = 0.0;  target[13] = 0.0;  target[14] = 0.0;  target[15] = 1.0; \
      if (i_ > 0) { \
        PRODUCT((result), link_, next_); \
        for (k_ = 0; k_ < 16; ++k_) (result)[k_] = next_[k_]; \
      } \
    } \
  } while (0)

/* n chains: cq, sq (n, links); pose (n, 4, 4) out. */
#define CHAIN_BODY \
  long long r; \
  int k; \
  for (r = 0; r < n; ++r) { \
    double result[16]; \
    ONE_CHAIN(cq + r * links, sq + r * links, result); \
    for (k = 0; k < 16; ++k) pose[16 * r + k] = result[k]; \
  }

/* n tool-tip paths of `samples` poses each (cq, sq: (n, samples, links)): each pose's tip
   p + offset z (columns 3 and 2 of the chain, as forward_kinematics adds the tool), and the
   lengths of the path's segments, sqrt((dx dx + dy dy) + dz dz) as numpy's norm sums the
   squares; segments (n, samples - 1) out. */
#define SEGMENTS_BODY \
  long long r, j; \
  int k; \
  for (r = 0; r < n; ++r) { \
    double result[16], tip[3], last[3]; \
    for (j = 0; j < samples; ++j) { \
      ONE_CHAIN(cq + (r * samples + j) * links, sq + (r * samples + j) * links, result); \
      for (k = 0; k < 3; ++k) tip[k] = result[4 * k + 3] + offset * result[4 * k + 2]; \
      if (j > 0) { \
        const double dx = tip[0] - last[0], dy = tip[1] - last[1], dz = tip[2] - last[2]; \
        segments[r * (samples - 1) + j - 1] = sqrt((dx * dx + dy * dy) + dz * dz); \
      } \
      for (k = 0; k < 3; ++k) last[k] = tip[k]; \
    } \
  }

/* With the processor's FMA instruction (inlined, x86-64), and without it (libm's exact fma). */
#if defined(__x86_64__)
__attribute__((target("fma"))) static void chain_fma(
    long long n, long long links, const double* cq, const double* sq, const double* geometry,
    double* pose) { CHAIN_BODY }
__attribute__((target("fma"))) static void segments_fma(
    long long n, long long samples, long long links, const double* cq, const double* sq,
    const double* geometry, double offset, double* segments) { SEGMENTS_BODY }
#endif

static void chain_libm(long long n, long long links, const double* cq, const double* sq,
                       const double* geometry, double* pose) { CHAIN_BODY }
static void segments_libm(long long n, long long samples, long long links, const double* cq,
                          const double* sq, const double* geometry, double offset,
                          double* segments) { SEGMENTS_BODY }

void fk_chain(long long n, long long links, const double* cq, const double* sq,
              const double* geometry, double* pose) {
#if defined(__x86_64__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("fma")) {
    chain_fma(n, links, cq, sq, geometry, pose);
    return;
  }
#endif
  chain_libm(n, links, cq, sq, geometry, pose);
}

void fk_segments(long long n, long long samples, long long links, const double* cq,
                 const double* sq, const double* geometry, double offset, double* segments) {
#if defined(__x86_64__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("fma")) {
    segments_fma(n, samples, links, cq, sq, geometry, offset, segments);
    return;
  }
#endif
  segments_libm(n, samples, links, cq, sq, geometry, offset, segments);
}
"""

_FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off")


class Kernel(NamedTuple):
    """The compiled chain's two functions (``ctypes``)."""

    chain: Any  #: fk_chain(n, links, cq, sq, geometry, pose)
    segments: Any  #: fk_segments(n, samples, links, cq, sq, geometry, offset, segments)


def chain(function: Kernel, c: FloatArray, s: FloatArray, geometry: FloatArray) -> FloatArray:
    """Run the compiled chain: poses (..., 4, 4) from ``cos q``, ``sin q`` of shape (..., n_links)
    and the geometry (4, n_links) (``cos alpha``, ``sin alpha``, ``a``, ``d``)."""
    shape = c.shape[:-1]
    links = c.shape[-1]
    cq = np.ascontiguousarray(c, dtype=float).reshape(-1, links)
    sq = np.ascontiguousarray(s, dtype=float).reshape(-1, links)
    table = np.ascontiguousarray(geometry, dtype=float)
    pose = np.empty((len(cq), 4, 4))
    function.chain(len(cq), links, cq.ctypes.data, sq.ctypes.data, table.ctypes.data,
                   pose.ctypes.data)
    return pose.reshape(shape + (4, 4))


def segments(function: Kernel, c: FloatArray, s: FloatArray, geometry: FloatArray,
             offset: float) -> FloatArray:
    """The segment lengths of tool-tip paths: ``c``, ``s`` the cos and sin of the joints of
    each path's poses, shape (n, samples, n_links); ``offset`` the tool's along z_6.  Returns
    (n, samples - 1): ``|tip_{j+1} - tip_j|`` as numpy's ``linalg.norm`` of the differences of
    the poses' tips (chain, then ``p + offset z``) computes it."""
    n, samples, links = c.shape
    cq = np.ascontiguousarray(c, dtype=float)
    sq = np.ascontiguousarray(s, dtype=float)
    table = np.ascontiguousarray(geometry, dtype=float)
    out = np.empty((n, samples - 1))
    function.segments(n, samples, links, cq.ctypes.data, sq.ctypes.data, table.ctypes.data,
                      float(offset), out.ctypes.data)
    return out


@cache
def kernel() -> Kernel | None:
    """The compiled chain (:class:`Kernel`: ``fk_chain``, see :func:`chain`, and
    ``fk_segments``, see :func:`segments`), or None without a C compiler (numpy's chain is then
    the path, no slower than before: no warning).  Whether its products are numpy's is for the
    caller to check (:func:`hgdl.plants.robot.kinematics.compiled_chain`)."""
    import ctypes

    from hgdl import native

    def load(_name: str, path: str) -> Kernel:
        library = ctypes.CDLL(str(path))
        function = library.fk_chain
        function.restype = None
        function.argtypes = [ctypes.c_longlong, ctypes.c_longlong] + [ctypes.c_void_p] * 4
        lengths = library.fk_segments
        lengths.restype = None
        lengths.argtypes = ([ctypes.c_longlong] * 3 + [ctypes.c_void_p] * 3
                            + [ctypes.c_double, ctypes.c_void_p])
        return Kernel(function, lengths)

    found = native.library("fk_chain", SOURCE, load, (OSError, AttributeError),
                           lambda _why: False, flags=_FLAGS)
    return None if found is None else found[0]
