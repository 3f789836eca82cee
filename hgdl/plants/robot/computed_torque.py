"""Event e1, move manipulator: computed-torque control of the full PUMA 560 (a11, a12).

Appendix A and section 4.4.1 of the thesis: a computed-torque law with a *time-invariant,
diagonalized* mass matrix, only gravity compensated ("non-linear terms other than gravity are not
cancelled"), noise of variance 1e-5 added to the measured joint positions, gains
(Kp, Kv) = (100, 10) for a11 and (100, 8) for a12.  Here, at every control sample ``k`` (period
``Ts``, torque held over the sample)::

    y_k     = q(t_k) + n_k,                  n_k ~ N(0, sigma_p^2 I),  sigma_p^2 = 1e-5 rad^2
    v_k     = (y_k - y_{k-1}) / Ts           (velocity from the noisy positions)
    tau_k   = M0 (qdd_d + Kv (qd_d - v_k) + Kp (q_d - y_k)) + g(y_k)
    M0      = diag M(q_start)                (constant diagonal mass matrix)

and the plant is the full rigid-body model of :mod:`hgdl.plants.robot.puma` (armature included,
no friction), integrated by one fixed-step RK4 step per control sample.  The derivative gain acts
on a velocity differenced from noisy positions.  The stationary noise-driven error is nearly the
same for both controllers (its variance goes as ``(Kp + Kv^2) / (2 Kv)``: 10 and 10.25); a12
ends closer to the goal because, less damped, it removes faster the tracking error left when the
trajectory stops (by the constant diagonal M0 and the uncancelled Coriolis and centrifugal
terms).  See docs/robot_dynamics.md.

The output is ``final_error`` [m], the distance from the tool tip to the desired position
``TRANS((0, 0, 0.1)) . T_tip,final`` at ``t_f = T + settle_time`` (T the planned duration);
the ``.hgd`` file's specification compares its square with the tolerance.  ``world.q`` and
``world.tip`` become the actual final state.

Speed: the step is a CasADi SX function.  Its instructions are written out as C on two-double
vector lanes (:func:`hgdl.plants.codegen.lane_source`), so :func:`moves_kernel` simulates two
runs per call, the whole move in C, called through ``ctypes`` with pointers to numpy arrays;
the same IEEE operations as CasADi's own generated code, lane by lane, so the results are
those of the CasADi chunk bit for bit (tested).  Where it cannot be built, the CasADi function
(``mapaccum`` over a chunk of :data:`CHUNK_STEPS` samples, ``map`` over :data:`MAP_RUNS` runs,
compiled to C when a compiler exists, else interpreted) is the fallback.  Both are cached on
disk (:mod:`hgdl.plants.codegen`).
Noise is drawn in numpy from each run's own generator (``n_0 .. n_N`` in one call, N the run's
own number of samples), so a run's result does not depend on the batch it is simulated in.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot import puma
from hgdl.plants.robot.kinematics import forward_kinematics
from hgdl.plants.robot.trajectory import positive_parameter
from hgdl.protocol import Batch, batched

__all__ = [
    "CONTROL_PERIOD",
    "SETTLE_TIME",
    "NOISE_VARIANCE",
    "CHUNK_STEPS",
    "MAP_RUNS",
    "step_function",
    "simulator",
    "simulate_moves",
    "computed_torque",
]

FloatArray = NDArray[np.float64]

#: Control sample period Ts [s] (also the RK4 step); calibrated, see docs/robot_dynamics.md.
CONTROL_PERIOD = 0.003
#: Time the controller keeps regulating after the planned duration, before the error is read [s];
#: calibrated, see docs/robot_dynamics.md.
SETTLE_TIME = 0.045
#: Variance of the joint-position measurement noise [rad^2] (Appendix A).
NOISE_VARIANCE = 1e-5
#: Control samples per compiled chunk.
CHUNK_STEPS = 160
#: Runs per compiled (serially mapped) call; the runs of a batch beyond a multiple of it are
#: simulated one by one.
MAP_RUNS = 4

_N = puma.N_JOINTS
_STATE = 3 * _N  # q, qd, previous measurement y_{k-1}
_PARAMETERS = _N + 3  # diag M0 (per chunk: q_start), Kp, Kv, Ts
_INPUT = 4 * _N + 1  # q_d, qd_d, qdd_d, n_k, active


def step_function() -> Any:
    """One control sample as a CasADi SX function ``e1_step(x, p, u) -> x_next``.

    ``x = (q, qd, y_prev)`` (18,), ``p = (diag M0, Kp, Kv, Ts)`` (9,),
    ``u = (q_d, qd_d, qdd_d, n, active)`` (25,); SI units.  With ``active = 0`` the state is
    held (the run's move is over), so runs of different lengths share one call.
    """
    import casadi

    x = casadi.SX.sym("x", _STATE)
    p = casadi.SX.sym("p", _PARAMETERS)
    u = casadi.SX.sym("u", _INPUT)
    q, qd, y_prev = x[:_N], x[_N : 2 * _N], x[2 * _N :]
    m0, kp, kv, ts = p[:_N], p[_N], p[_N + 1], p[_N + 2]
    q_d, qd_d, qdd_d = u[:_N], u[_N : 2 * _N], u[2 * _N : 3 * _N]
    noise, active = u[3 * _N : 4 * _N], u[4 * _N]
    y = q + noise
    velocity = (y - y_prev) / ts
    tau = m0 * (qdd_d + kv * (qd_d - velocity) + kp * (q_d - y)) + puma.gravity_torque(y)

    def rate(position: Any, speed: Any) -> tuple[Any, Any]:
        return speed, puma.forward_dynamics(position, speed, tau)

    k1 = rate(q, qd)
    k2 = rate(q + ts / 2 * k1[0], qd + ts / 2 * k1[1])
    k3 = rate(q + ts / 2 * k2[0], qd + ts / 2 * k2[1])
    k4 = rate(q + ts * k3[0], qd + ts * k3[1])
    q_next = q + ts / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
    qd_next = qd + ts / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    x_next = casadi.if_else(active, casadi.vertcat(q_next, qd_next, y), x)
    return casadi.Function("e1_step", [x, p, u], [x_next], ["x", "p", "u"], ["x_next"])


def _recipe(width: int) -> bytes:
    """What determines the compiled chunk of ``width`` runs: this module, the dynamics, sizes."""
    return b"\0".join(
        [Path(__file__).read_bytes(), Path(puma.__file__).read_bytes(),
         f"{width} {CHUNK_STEPS}".encode()]
    )


@cache
def simulator(width: int = MAP_RUNS) -> Any:
    """The compiled simulator of ``width`` runs (default :data:`MAP_RUNS`) over one chunk.

    Signature ``(x0 (18, R), c (9, R), u (25, R * CHUNK_STEPS)) -> x (18, R)`` with
    ``R = width`` and ``c = (q_start, Kp, Kv, Ts)``: run ``r`` owns column ``r`` of ``x0``,
    ``c`` and ``x`` and columns ``r * CHUNK_STEPS ... (r + 1) * CHUNK_STEPS - 1`` of ``u``; ``x``
    is the state after the chunk.  The chunk computes ``M0 = diag M(q_start)`` itself (once per
    call, negligible next to the samples).  Every width runs the same compiled step, so a run's
    result does not depend on the width it is simulated with.  Compiled once (the library is
    cached on disk, found on a warm cache from the bytes of this module and of
    :mod:`~hgdl.plants.robot.puma` without building the CasADi graph again), loaded once per
    process.  :func:`simulate_moves` calls the compiled chunk of one run directly
    (:func:`native_chunk`); this CasADi function is its fallback.
    """
    from hgdl.plants.codegen import compiled_recipe

    name = f"map{width}_e1_chunk" if width > 1 else "e1_chunk"  # CasADi's name of the map
    return compiled_recipe(name, _recipe(width), lambda: _chunk_function(width))


_MOVES_DRIVER = """
/* Whole moves of two runs (one per lane): M0 = diag M(q_start), then `steps` control samples.
   c: (9, 2) q_start, Kp, Kv, Ts; u: (steps, 25, 2) the inputs of each sample; x: (18, 2) the
   state, read and overwritten; all row-major doubles, lanes last. */
int e1_moves(long long steps, const double* c, const double* u, double* x) {
  lanes p[9], state[2][18];
  const lanes* m0_arg[1];
  lanes* m0_res[1];
  const lanes* step_arg[3];
  lanes* step_res[1];
  long long k;
  int i, now = 0;
  for (i = 0; i < 9; ++i) p[i] = ((const lanes*)c)[i];
  for (i = 0; i < 18; ++i) state[0][i] = ((const lanes*)x)[i];
  m0_arg[0] = (const lanes*)c;
  m0_res[0] = p;
  e1_m0(m0_arg, m0_res);
  step_arg[1] = p;
  for (k = 0; k < steps; ++k) {
    step_arg[0] = state[now];
    step_arg[2] = (const lanes*)u + 25 * k;
    step_res[0] = state[1 - now];
    e1_step(step_arg, step_res);
    now = 1 - now;
  }
  for (i = 0; i < 18; ++i) ((lanes*)x)[i] = state[now][i];
  return 0;
}
"""


def _moves_source() -> str:
    """C of :func:`moves_kernel`: e1's mass-matrix diagonal and step, two runs at a time."""
    import casadi

    from hgdl.plants.codegen import lane_prelude, lane_source

    q = casadi.SX.sym("q", _N)
    diagonal_mass = casadi.Function("e1_m0", [q], [casadi.diag(puma.mass_matrix(q))])
    return (lane_prelude() + lane_source(diagonal_mass, "e1_m0")
            + lane_source(step_function(), "e1_step") + _MOVES_DRIVER)


@cache
def moves_kernel() -> Any:
    """e1's moves compiled to C, two runs at a time (``int e1_moves(steps, c, u, x)``, see
    ``_MOVES_DRIVER``), through ``ctypes``; None where no C compiler can build it.

    The same operations as the CasADi-generated chunk (:func:`simulator`), one run per SSE2
    lane, and the whole move in one call: neither CasADi's conversion of every argument (which
    cost more than the arithmetic) nor its chunk copies.  Cached on disk like :func:`simulator`
    (:func:`hgdl.plants.codegen.source_library`); on a warm cache CasADi is not imported.  A
    library that fails to load is deleted and built again.
    """
    import ctypes

    from hgdl.plants import codegen
    from hgdl.plants.codegen import LANES, source_library

    recipe = _recipe(LANES) + b"\0" + Path(codegen.__file__).read_bytes()  # + the emitter
    # without a compiler the fallback, simulator(), gives the one warning
    found = source_library("e1_moves", recipe, _moves_source,
                           lambda _name, path: ctypes.CDLL(str(path)).e1_moves,
                           (OSError, AttributeError), warn_missing=False)
    if found is None:
        return None
    function = found[0]
    function.restype = ctypes.c_int
    function.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * 3
    return function


def _chunk_function(width: int) -> Any:
    """The CasADi function :func:`simulator` compiles (see there)."""
    import casadi

    step = step_function()
    q = casadi.SX.sym("q", _N)
    diagonal_mass = casadi.Function("e1_m0", [q], [casadi.diag(puma.mass_matrix(q))])
    x0 = casadi.MX.sym("x0", _STATE)
    c = casadi.MX.sym("c", _PARAMETERS)
    u = casadi.MX.sym("u", _INPUT, CHUNK_STEPS)
    p = casadi.vertcat(diagonal_mass(c[:_N]), c[_N:])
    states = step.mapaccum("e1_steps", CHUNK_STEPS)(x0, casadi.repmat(p, 1, CHUNK_STEPS), u)
    chunk = casadi.Function("e1_chunk", [x0, c, u], [states[:, CHUNK_STEPS - 1]])
    return chunk.map(width, "serial")


def simulate_moves(
    q_start: FloatArray,
    references: list[tuple[FloatArray, FloatArray, FloatArray]],
    noises: list[FloatArray],
    *,
    kp: float,
    kv: float,
    control_period: float = CONTROL_PERIOD,
) -> FloatArray:
    """Simulate computed-torque moves of the full PUMA dynamics, one per run.

    Args:
        q_start: initial joint angles of each run [rad], shape (b, 6) (the arm starts at rest).
        references: per run, the desired ``(q_d, qd_d, qdd_d)`` at the control samples
            ``t_k = k Ts``, each of shape (n_r, 6) [rad, rad/s, rad/s^2].
        noises: per run, the position noise ``n_0 .. n_{n_r}``, shape (n_r + 1, 6) [rad].
        kp: proportional gain [1/s^2].
        kv: derivative gain [1/s].
        control_period: Ts [s].

    Returns:
        the final joint angles of each run (after its own n_r samples) [rad], shape (b, 6).
        The runs are simulated in groups of :data:`MAP_RUNS` and the remaining ``b mod MAP_RUNS``
        one by one (no padding: no compiled work is spent on runs that are thrown away); each
        group runs for as many chunks as its longest move needs, and a run whose move is over
        holds its state.
    """
    b = len(references)
    steps = np.array([len(ref[0]) for ref in references])
    chunks = max(1, math.ceil(int(steps.max(initial=1)) / CHUNK_STEPS))
    horizon = chunks * CHUNK_STEPS
    inputs = np.zeros((b, horizon, _INPUT))
    state = np.zeros((b, _STATE))
    parameters = np.zeros((b, _PARAMETERS))
    for r in range(b):
        q_d, qd_d, qdd_d = references[r]
        n = steps[r]
        inputs[r, :n, : 4 * _N] = np.concatenate([q_d, qd_d, qdd_d, noises[r][1:]], axis=1)
        inputs[r, :n, 4 * _N] = 1.0
        start = q_start[r]
        state[r] = np.concatenate([start, np.zeros(_N), start + noises[r][0]])
        parameters[r] = np.concatenate([start, [kp, kv, control_period]])
    kernel = moves_kernel()
    if kernel is not None:
        for first in range(0, b, 2):
            pair = [first, min(first + 1, b - 1)]  # an odd last run fills both lanes
            n = int(steps[pair].max())
            u = np.ascontiguousarray(inputs[pair, :n].transpose(1, 2, 0))
            constants = np.ascontiguousarray(parameters[pair].T)
            lanes = np.ascontiguousarray(state[pair].T)
            kernel(n, constants.ctypes.data, u.ctypes.data, lanes.ctypes.data)  # overwritten
            state[pair] = lanes.T
        return state[:, :_N]
    whole = b - b % MAP_RUNS
    groups = [(first, MAP_RUNS) for first in range(0, whole, MAP_RUNS)]
    groups += [(first, 1) for first in range(whole, b)]
    for first, width in groups:
        run = simulator(width)
        group = slice(first, first + width)
        x = state[group].T
        p = parameters[group].T
        for c in range(math.ceil(int(steps[group].max()) / CHUNK_STEPS)):
            window = inputs[group, c * CHUNK_STEPS : (c + 1) * CHUNK_STEPS]
            x = run(x, p, window.reshape(width * CHUNK_STEPS, _INPUT).T)
        state[group] = np.asarray(x).T
    return state[:, :_N]


@batched
def computed_torque(
    batch: Batch,
    *,
    kp: float,
    kv: float,
    settle_time: float = SETTLE_TIME,
    control_period: float = CONTROL_PERIOD,
    noise_variance: float = NOISE_VARIANCE,
) -> dict[str, Any]:
    """e1 / a11, a12: follow ``world.plan`` under computed-torque control.

    Args:
        batch: the runs that chose this algorithm.
        kp: proportional gain [1/s^2] (100 for a11 and a12).
        kv: derivative gain [1/s] (10 for a11, 8 for a12).
        settle_time: regulation time after the planned duration [s].
        control_period: control sample period Ts [s].
        noise_variance: variance of the joint-position noise [rad^2] (1e-5).

    Returns:
        ``final_error``: tip position error at ``t_f`` [m], shape (len(batch),); NaN for a run
        without a plan (e4 did not produce one) or whose simulation did not stay finite.
    """
    kp = positive_parameter("computed_torque", "kp", kp)
    kv = positive_parameter("computed_torque", "kv", kv)
    control_period = positive_parameter("computed_torque", "control_period", control_period)
    noise_variance = float(noise_variance)
    if not np.isfinite(noise_variance) or noise_variance < 0.0 or settle_time < 0.0:
        raise HgdlRuntimeError(
            "computed_torque: noise_variance and settle_time must be non-negative numbers"
        )
    error = np.full(len(batch), np.nan)
    members = [i for i, world in enumerate(batch.worlds) if world.plan is not None]
    if not members:
        return {"final_error": error}
    starts, references, noises = [], [], []
    for i in members:
        plan = batch.worlds[i].plan
        n = max(1, math.ceil((plan.duration + settle_time) / control_period - 1e-9))
        references.append(plan.sample(np.arange(n) * control_period))
        noises.append(batch.rngs[i].normal(0.0, math.sqrt(noise_variance), size=(n + 1, _N)))
        starts.append(plan.q_start)
    final = simulate_moves(
        np.array(starts), references, noises, kp=kp, kv=kv, control_period=control_period
    )
    for row, i in enumerate(members):
        if not np.all(np.isfinite(final[row])):
            continue
        world = batch.worlds[i]
        world.q = final[row]
        world.tip = forward_kinematics(final[row])
        error[i] = float(np.linalg.norm(world.tip[:3, 3] - world.plan.goal_pose[:3, 3]))
    return {"final_error": error}
