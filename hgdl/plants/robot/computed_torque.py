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

Speed: the step is a CasADi SX function.  Its instructions are written out as C on vector
lanes of doubles (:func:`hgdl.plants.codegen.lane_source`): two (SSE2) everywhere, four (AVX)
and eight (AVX-512) where the processor has them, so :func:`moves_kernel` simulates up to eight
runs per call (:func:`lane_groups`), the whole move in C, called through ``ctypes`` with
pointers to numpy arrays; the same IEEE operations as CasADi's own generated code, lane by
lane, so the results are those of the CasADi chunk bit for bit at every width (tested).
Where it cannot be built, the CasADi function (``mapaccum`` over a chunk of
:data:`CHUNK_STEPS` samples, ``map`` over :data:`MAP_RUNS` runs, compiled to C when a compiler
exists, else interpreted) is the fallback.  Both are cached on
disk (:mod:`hgdl.plants.codegen`).
Noise is drawn in numpy from each run's own generator (``n_0 .. n_N`` in one call, N the run's
own number of samples), so a run's result does not depend on the batch it is simulated in.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot import puma
from hgdl.plants.robot.kinematics import forward_kinematics
from hgdl.plants.robot.trajectory import JointTrajectory, positive_parameter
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
    "simulate_planned_moves",
    "lane_groups",
    "moves_kernel",
    "MovesKernel",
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
#: Lane counts of the moves kernel (:func:`moves_kernel`): two (SSE2, every x86-64 processor)
#: and the wider AVX widths, used where the processor has them.
MOVE_WIDTHS = (2, 4, 8)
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
/* Whole moves of {lanes} runs (one per lane): M0 = diag M(q_start), then `steps` control samples.
   c: (9, {lanes}) q_start, Kp, Kv, Ts; u: (steps, 25, {lanes}) the inputs of each sample;
   x: (18, {lanes}) the state, read and overwritten; all row-major doubles, lanes last. */
{attribute}int e1_moves{suffix}(long long steps, const double* c, const double* u, double* x) {{
  {vector} p[9], state[2][18];
  const {vector}* m0_arg[1];
  {vector}* m0_res[1];
  const {vector}* step_arg[3];
  {vector}* step_res[1];
  long long k;
  int i, now = 0;
  for (i = 0; i < 9; ++i) p[i] = ((const {vector}*)c)[i];
  for (i = 0; i < 18; ++i) state[0][i] = ((const {vector}*)x)[i];
  m0_arg[0] = (const {vector}*)c;
  m0_res[0] = p;
  e1_m0{suffix}(m0_arg, m0_res);
  step_arg[1] = p;
  for (k = 0; k < steps; ++k) {{
    step_arg[0] = state[now];
    step_arg[2] = (const {vector}*)u + 25 * k;
    step_res[0] = state[1 - now];
    e1_step{suffix}(step_arg, step_res);
    now = 1 - now;
  }}
  for (i = 0; i < 18; ++i) (({vector}*)x)[i] = state[now][i];
  return 0;
}}
"""

_PLANNED_DRIVER = """
/* Whole minimum-jerk moves of {lanes} runs, as e1_moves, each sample's reference computed here
   as JointTrajectory.sample computes it (the same operations, lane by lane):
     s = t3 ((10 - 15 t) + 6 (t t)),  ds = 30 (t t) ((1 - t)(1 - t)),
     dds = ((60 t)(1 - t))(1 - 2 t)  (ds, dds: +0 outside 0 < t < 1),
     q_d = q_start + s delta,  qd_d = (ds / T) delta,  qdd_d = (dds / T^2) delta.
   plan: (8, {lanes}) delta = q_goal - q_start (6), T, T^2; u: (steps, 9, {lanes}) t = tau
   clipped to [0, 1], t3 = t^3 (numpy's power), n_k (6), active. */
{attribute}int e1_planned{suffix}(long long steps, const double* c, const double* plan,
                           const double* u, double* x) {{
  {vector} p[9], state[2][18], inputs[25];
  const {vector}* start = (const {vector}*)c;
  const {vector}* move = (const {vector}*)plan;
  const {vector}* m0_arg[1];
  {vector}* m0_res[1];
  const {vector}* step_arg[3];
  {vector}* step_res[1];
  long long k;
  int i, now = 0;
  for (i = 0; i < 9; ++i) p[i] = start[i];
  for (i = 0; i < 18; ++i) state[0][i] = ((const {vector}*)x)[i];
  m0_arg[0] = start;
  m0_res[0] = p;
  e1_m0{suffix}(m0_arg, m0_res);
  step_arg[1] = p;
  step_arg[2] = inputs;
  for (k = 0; k < steps; ++k) {{
    const {vector}* sample = (const {vector}*)u + 9 * k;
    const {vector} t = sample[0], t3 = sample[1];
    const {mask} inside = (t > {zero}) & (t < {one});
    const {vector} rest = {one} - t;
    const {vector} s = t3 * (({ten} - {fifteen} * t) + {six} * (t * t));
    const {vector} ds = ({vector})(inside & ({mask})(({thirty} * (t * t)) * (rest * rest)));
    const {vector} bend = (({sixty} * t) * rest) * ({one} - {two} * t);
    const {vector} dds = ({vector})(inside & ({mask})bend);
    const {vector} speed = ds / move[6], acceleration = dds / move[7];
    for (i = 0; i < 6; ++i) {{
      inputs[i] = start[i] + s * move[i];
      inputs[6 + i] = speed * move[i];
      inputs[12 + i] = acceleration * move[i];
      inputs[18 + i] = sample[2 + i];
    }}
    inputs[24] = sample[8];
    step_arg[0] = state[now];
    step_res[0] = state[1 - now];
    e1_step{suffix}(step_arg, step_res);
    now = 1 - now;
  }}
  for (i = 0; i < 18; ++i) (({vector}*)x)[i] = state[now][i];
  return 0;
}}
"""

_WIDTHS_FUNCTION = """
/* The lane counts of the e1_moves functions this processor runs, as a bit set (bit w: width w). */
int e1_moves_widths(void) {{
  int widths = {base};
#if defined(__x86_64__)
  __builtin_cpu_init();
{checks}#endif
  return widths;
}}
"""


def _splat(value: float, vector: str, lanes: int) -> str:
    """A C vector constant of ``lanes`` copies of ``value``."""
    return f"({vector}){{{', '.join([repr(value)] * lanes)}}}"


def _moves_source() -> str:
    """C of :func:`moves_kernel`: e1's mass-matrix diagonal and step on vector lanes, one
    function ``e1_moves<w>`` (any references) and one ``e1_planned<w>`` (minimum-jerk plans)
    per width w of :data:`MOVE_WIDTHS` (no suffix for two lanes), and ``e1_moves_widths()``,
    the widths the processor can run."""
    import casadi

    from hgdl.plants.codegen import (
        LANES,
        WIDE_TARGETS,
        lane_attribute,
        lane_prelude,
        lane_source,
        lane_trig,
        lane_type,
    )

    q = casadi.SX.sym("q", _N)
    diagonal_mass = casadi.Function("e1_m0", [q], [casadi.diag(puma.mass_matrix(q))])
    step = step_function()
    parts = [lane_prelude(MOVE_WIDTHS)]
    for lanes in MOVE_WIDTHS:
        suffix = "" if lanes == LANES else str(lanes)
        if lanes != LANES:  # the AVX widths exist on x86-64 only
            parts.append("#if defined(__x86_64__)\n")
        parts += [lane_trig(lanes),
                  lane_source(diagonal_mass, f"e1_m0{suffix}", lanes, trig="lanes"),
                  lane_source(step, f"e1_step{suffix}", lanes, trig="lanes"),
                  _MOVES_DRIVER.format(lanes=lanes, suffix=suffix, vector=lane_type(lanes),
                                       attribute=lane_attribute(lanes)),
                  _PLANNED_DRIVER.format(
                      lanes=lanes, suffix=suffix, vector=lane_type(lanes),
                      mask=f"{lane_type(lanes)}_mask", attribute=lane_attribute(lanes),
                      **{name: _splat(value, lane_type(lanes), lanes) for name, value in (
                          ("zero", 0.0), ("one", 1.0), ("two", 2.0), ("six", 6.0),
                          ("ten", 10.0), ("fifteen", 15.0), ("thirty", 30.0),
                          ("sixty", 60.0))})]
        if lanes != LANES:
            parts.append("#endif\n")
    checks = "".join(
        f'  if (__builtin_cpu_supports("{WIDE_TARGETS[w]}")) widths |= 1 << {w};\n'
        for w in MOVE_WIDTHS if w != LANES)
    parts.append(_WIDTHS_FUNCTION.format(base=f"1 << {LANES}", checks=checks))
    return "".join(parts)


class MovesKernel(NamedTuple):
    """The compiled moves of one lane width (``ctypes`` functions, see ``_MOVES_DRIVER`` and
    ``_PLANNED_DRIVER``)."""

    moves: Any  #: int e1_moves(steps, c, u, x): any references, u (steps, 25, lanes)
    planned: Any  #: int e1_planned(steps, c, plan, u, x): minimum-jerk plans, u (steps, 9, lanes)


@cache
def moves_kernel() -> dict[int, MovesKernel] | None:
    """e1's moves compiled to C, ``{lanes: MovesKernel}`` for every width of
    :data:`MOVE_WIDTHS` this processor runs (two lanes always), through ``ctypes``; None where
    no C compiler can build it.

    The same operations as the CasADi-generated chunk (:func:`simulator`), one run per vector
    lane, and the whole move in one call: neither CasADi's conversion of every argument (which
    cost more than the arithmetic) nor its chunk copies.  Built with ``-ffp-contract=off``, so
    the AVX widths perform the two-lane code's operations (no fused multiply-add).  Cached on
    disk like :func:`simulator` (:func:`hgdl.plants.codegen.source_library`); on a warm cache
    CasADi is not imported.  A library that fails to load is deleted and built again.
    """
    import ctypes

    from hgdl.plants import codegen
    from hgdl.plants.codegen import FLAGS, LANES, source_library

    def load(_name: str, path: str) -> Any:
        library = ctypes.CDLL(str(path))
        return library, library.e1_planned, library.e1_moves_widths

    recipe = _recipe(LANES) + b"\0" + Path(codegen.__file__).read_bytes()  # + the emitter
    # without a compiler the fallback, simulator(), gives the one warning
    found = source_library("e1_moves", recipe, _moves_source, load, (OSError, AttributeError),
                           warn_missing=False, flags=(*FLAGS, "-ffp-contract=off"))
    if found is None:
        return None
    library, _, widths = found[0]
    widths.restype = ctypes.c_int
    runnable = int(widths())
    kernels = {}
    for lanes in MOVE_WIDTHS:
        if runnable & (1 << lanes):
            suffix = "" if lanes == LANES else str(lanes)
            moves = getattr(library, f"e1_moves{suffix}")
            planned = getattr(library, f"e1_planned{suffix}")
            for function, pointers in ((moves, 3), (planned, 4)):
                function.restype = ctypes.c_int
                function.argtypes = [ctypes.c_longlong] + [ctypes.c_void_p] * pointers
            kernels[lanes] = MovesKernel(moves, planned)
    return kernels


def lane_groups(steps: NDArray[np.int64], widths: tuple[int, ...]) -> list[list[int]]:
    """The runs of one :func:`moves_kernel` call each: indices into ``steps`` (each run's number
    of control samples), longest moves first, in groups of the widest of ``widths`` while the
    remaining runs fill it, then one group of the narrowest width that holds the rest (its
    last run repeated in the spare lanes: a wider call costs less than two narrower ones).
    Sorting by length keeps the samples a group spends on runs already over (held states)
    few; no run's result depends on its group, lane or width."""
    order = [int(r) for r in np.argsort(-steps, kind="stable")]
    groups, first = [], 0
    while first < len(order):
        left = len(order) - first
        lanes = min((w for w in widths if w >= left), default=max(widths))
        group = order[first : first + lanes]
        groups.append(group + [group[-1]] * (lanes - len(group)))
        first += lanes
    return groups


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
        With the moves kernel the runs are simulated in the groups of :func:`lane_groups`, each
        for its longest move's samples; without it, in groups of :data:`MAP_RUNS` and the
        remaining ``b mod MAP_RUNS`` one by one, each group for as many chunks as its longest
        move needs.  A run whose move is over holds its state.
    """
    b = len(references)
    steps = np.array([len(ref[0]) for ref in references])
    kernels = moves_kernel()
    if kernels is not None:
        return _lane_moves(kernels, q_start, references, noises, steps, (kp, kv, control_period))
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


def _lane_moves(
    kernels: dict[int, MovesKernel],
    q_start: FloatArray,
    references: list[tuple[FloatArray, FloatArray, FloatArray]],
    noises: list[FloatArray],
    steps: NDArray[np.int64],
    gains: tuple[float, float, float],
) -> FloatArray:
    """:func:`simulate_moves` on the moves kernel: each group of :func:`lane_groups` in one
    call, its inputs written straight into the kernel's layout (samples, inputs, lanes); after
    a run's own samples its inputs are zero with ``active = 0`` (the state is held)."""
    final = np.zeros((len(references), _N))
    for group in lane_groups(steps, tuple(kernels)):
        n = int(steps[group[0]])  # the longest of the group
        u = np.zeros((n, _INPUT, len(group)))
        constants = np.empty((_PARAMETERS, len(group)))
        state = np.zeros((_STATE, len(group)))
        for lane, r in enumerate(group):
            q_d, qd_d, qdd_d = references[r]
            m, start = int(steps[r]), q_start[r]
            u[:m, :_N, lane] = q_d
            u[:m, _N : 2 * _N, lane] = qd_d
            u[:m, 2 * _N : 3 * _N, lane] = qdd_d
            u[:m, 3 * _N : 4 * _N, lane] = noises[r][1:]
            u[:m, 4 * _N, lane] = 1.0
            constants[:_N, lane] = start
            constants[_N:, lane] = gains
            state[:_N, lane] = start
            state[2 * _N :, lane] = start + noises[r][0]
        kernels[len(group)].moves(n, constants.ctypes.data, u.ctypes.data, state.ctypes.data)
        final[group] = state[:_N].T  # a run repeated in several lanes: the same bits in each
    return final


def simulate_planned_moves(
    plans: list[JointTrajectory],
    counts: list[int],
    noises: list[FloatArray],
    *,
    kp: float,
    kv: float,
    control_period: float = CONTROL_PERIOD,
) -> FloatArray:
    """:func:`simulate_moves` of minimum-jerk plans followed for ``counts[r]`` control samples
    ``t_k = k Ts``: on the moves kernel each sample's reference is computed in C
    (``_PLANNED_DRIVER``) by the operations of :meth:`JointTrajectory.sample` (the normalized
    time, its clipping and cube by numpy here, as there), so the same bits as
    ``simulate_moves(..., [plan.sample(t) ...], ...)``, which runs where there is no kernel.

    Args:
        plans: one minimum-jerk trajectory per run (``q_start`` the initial joints, at rest).
        counts: control samples per run (n_r).
        noises: per run, the position noise ``n_0 .. n_{n_r}``, shape (n_r + 1, 6) [rad].
        kp, kv, control_period: as :func:`simulate_moves`.

    Returns:
        the final joint angles of each run [rad], shape (len(plans), 6).
    """
    kernels = moves_kernel()
    if kernels is None:
        references = [plan.sample(np.arange(n) * control_period)
                      for plan, n in zip(plans, counts, strict=True)]
        return simulate_moves(np.array([plan.q_start for plan in plans]), references, noises,
                              kp=kp, kv=kv, control_period=control_period)
    steps = np.asarray(counts, dtype=np.int64)
    final = np.zeros((len(plans), _N))
    gains = (kp, kv, control_period)
    durations = np.array([plan.duration for plan in plans], dtype=float)
    q_start = np.array([plan.q_start for plan in plans], dtype=float).reshape(-1, _N)
    delta = np.array([plan.q_goal - plan.q_start for plan in plans],
                     dtype=float).reshape(-1, _N)
    first_noise = np.array([noise[0] for noise in noises], dtype=float).reshape(-1, _N)
    for group in lane_groups(steps, tuple(kernels)):
        n = int(steps[group[0]])  # the longest of the group
        u = np.zeros((n, 9, len(group)))
        own = np.arange(n)[:, None] < steps[group][None, :]  # a lane's own samples
        # each lane's tau = (k Ts) / T clipped, and its cube (numpy's power, as minimum_jerk's),
        # element by element as for the lane alone; +0 after its own samples
        t = np.clip((np.arange(n)[:, None] * control_period) / durations[group][None, :],
                    0.0, 1.0)
        u[:, 0, :] = np.where(own, t, 0.0)
        u[:, 1, :] = np.where(own, t**3, 0.0)
        u[:, 8, :] = own
        for lane, r in enumerate(group):
            u[: int(steps[r]), 2:8, lane] = noises[r][1:]
        constants = np.empty((_PARAMETERS, len(group)))
        constants[:_N] = q_start[group].T
        constants[_N:] = np.array(gains)[:, None]
        move = np.empty((8, len(group)))
        move[:_N] = delta[group].T
        move[_N] = durations[group]
        move[_N + 1] = durations[group] ** 2
        state = np.zeros((_STATE, len(group)))
        state[:_N] = q_start[group].T
        state[2 * _N :] = (q_start[group] + first_noise[group]).T
        kernels[len(group)].planned(n, constants.ctypes.data, move.ctypes.data, u.ctypes.data,
                                    state.ctypes.data)
        final[group] = state[:_N].T
    return final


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
    plans, counts, noises = [], [], []
    for i in members:
        plan = batch.worlds[i].plan
        n = max(1, math.ceil((plan.duration + settle_time) / control_period - 1e-9))
        plans.append(plan)
        counts.append(n)
        noises.append(batch.rngs[i].normal(0.0, math.sqrt(noise_variance), size=(n + 1, _N)))
    final = simulate_planned_moves(
        plans, counts, noises, kp=kp, kv=kv, control_period=control_period
    )
    finite = np.flatnonzero(np.all(np.isfinite(final), axis=1))
    tips = forward_kinematics(final[finite])  # elementwise and per matrix: each run's own bits
    for row, tip in zip(finite, tips, strict=True):
        world = batch.worlds[members[row]]
        world.q = final[row]
        world.tip = tip.copy()
        error[members[row]] = float(
            np.linalg.norm(world.tip[:3, 3] - world.plan.goal_pose[:3, 3]))
    return {"final_error": error}
