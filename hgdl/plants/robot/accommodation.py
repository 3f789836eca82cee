"""The position-accommodation loop of e2 (:func:`hgdl.plants.robot.compliance.accommodate`)
compiled to C, run by run.

The C performs the IEEE double operations of the run-by-run loop on Python floats
(``compliance._accommodate_runs``) in the same order, built without contraction
(``-ffp-contract=off``) and without ``-ffast-math``, so its numbers are those of both Python
loops bit for bit (tested).  Per sample ``k`` of a run with true contact distance ``d``::

    contact at the first k with x_k >= d (then K x_0 = K D)
    f_k = max(Ke (x_k - d) + Be v_k, 0)  if x_k - d > 0, else 0      (NaN stays NaN)
    u_k = (f_d - n_k) - f_k + K x_0
    x_{k+1} = a00 x_k + a01 v_k + b0 u_k,   v_{k+1} = a10 x_k + a11 v_k + b1 u_k

with ``(A, B)`` the discrete MSD of :func:`~hgdl.plants.robot.compliance.msd_model`.  Cached on
disk by :mod:`hgdl.native`; :func:`kernel` is None where no C compiler can build it (the
Python loops then run, same results, with one ``RuntimeWarning``).
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["SOURCE", "kernel", "accommodate_runs"]

FloatArray = NDArray[np.float64]

SOURCE = """
/* b runs of `samples` samples; model = (a00, a01, a10, a11, b0, b1); constants = (K D, Ke, Be,
   f_d); distance (b,), noise (b, samples); position, force (b, samples) zero on entry;
   contact (b,). */
void accommodate(long long b, long long samples, const double* model, const double* constants,
                 const double* distance, const double* noise, double* position, double* force,
                 long long* contact) {
  const double a00 = model[0], a01 = model[1], a10 = model[2], a11 = model[3];
  const double b0 = model[4], b1 = model[5];
  const double rest_in_contact = constants[0], ke = constants[1], be = constants[2];
  const double desired = constants[3];
  long long i, k;
  for (i = 0; i < b; ++i) {
    const double d = distance[i];
    const double* n = noise + i * samples;
    double* xs = position + i * samples;
    double* fs = force + i * samples;
    double x = 0.0, v = 0.0, spring_rest = 0.0, u, f, penetration, x_next;
    long long at = samples;
    for (k = 0; k < samples; ++k) {
      const double drive = desired - n[k];
      if (at == samples && x >= d) {
        at = k;
        spring_rest = rest_in_contact;
      }
      xs[k] = x;
      penetration = x - d;
      if (penetration <= 0.0) {
        u = drive + spring_rest;
      } else {
        f = ke * penetration + be * v;
        if (f < 0.0) f = 0.0;
        fs[k] = f;
        u = drive - f + spring_rest;
      }
      x_next = a00 * x + a01 * v + b0 * u;
      v = a10 * x + a11 * v + b1 * u;
      x = x_next;
    }
    contact[i] = at;
  }
}
"""

_FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off")


@cache
def kernel() -> Any:
    """The compiled loop (``ctypes`` function ``accommodate``), or None without a compiler."""
    import ctypes

    from hgdl import native

    def load(_name: str, path: str) -> Any:
        function = ctypes.CDLL(str(path)).accommodate
        function.restype = None
        function.argtypes = [ctypes.c_longlong, ctypes.c_longlong] + [ctypes.c_void_p] * 7
        return function

    def warn(why: str) -> bool:
        return native.warn_once(
            "c:accommodate", f"hgdl: cannot compile e2's accommodation loop to C ({why}); "
                             "running it in Python (same results, slower)")

    found = native.library("e2_accommodate", SOURCE, load, (OSError, AttributeError), warn,
                           flags=_FLAGS)
    return None if found is None else found[0]


def accommodate_runs(
    function: Any,
    model: tuple[float, float, float, float, float, float],
    constants: tuple[float, float, float, float],
    distance: FloatArray,
    noise: FloatArray,
) -> tuple[FloatArray, FloatArray, NDArray[np.int64]]:
    """Run the compiled loop: ``(position, force, contact_step)``, shapes (b, samples) and (b,).

    Args:
        function: :func:`kernel`'s function.
        model: ``(a00, a01, a10, a11, b0, b1)``.
        constants: ``(K D, Ke, Be, f_d)``.
        distance: D_true of each run [m], (b,).
        noise: force-sensor noise [N], (b, samples).
    """
    distance = np.ascontiguousarray(distance, dtype=float)
    noise = np.ascontiguousarray(noise, dtype=float)
    b, samples = noise.shape
    position = np.zeros((b, samples))
    force = np.zeros((b, samples))
    contact = np.zeros(b, dtype=np.int64)
    coefficients = np.array(model, dtype=float)
    values = np.array(constants, dtype=float)
    function(b, samples, coefficients.ctypes.data, values.ctypes.data, distance.ctypes.data,
             noise.ctypes.data, position.ctypes.data, force.ctypes.data, contact.ctypes.data)
    return position, force, contact
