"""Compliant grasp (e2) and hard grasp (e5): position accommodation control (Appendix A, e2/e5).

**Admittance.** The tool is made to behave like a mass-spring-damper (MSD) driven by the force
error along its approach axis Z_tip (pointing down at the strut)::

    J x'' + B x' + K (x - x_0) = f_d - f_sensed,        f_sensed = f + n,  n ~ N(0, 0.01 N^2)

where ``x`` [m] is the distance travelled along Z_tip from the start pose (10 cm above the
estimated strut, where e1 left the tool).  The discrete version is Fig. A.4's: two rectangular
integrators with their feedback taken from the previous sample, i.e.::

    v_{k+1} = v_k + Ts (u_k - B v_k - K (x_k - x_0)) / J,    x_{k+1} = x_k + Ts v_{k+1}

(semi-implicit Euler), Ts = 25 ms, N2 = 100 samples (timeout).  It is built once per (B, K) with
python-control as a discrete state-space system (:func:`msd_model`, cached).  Why not
``control.c2d``: none of its methods is this scheme, and with its zero-order-hold discretisation
the sampled contact loop (J = 6 kg, Be = 20 N s/m) is unstable from Ke = 4.1 kN/m (B = 30) or
5.9 kN/m (B = 50), with forward Euler from 2.0 or 2.8 kN/m; Fig. A.4's scheme has, in contact,
the per-sample decay ``sqrt(1 - Ts (B + Be) / J)`` whatever K and Ke, which is the thesis's
observation that the steps-to-settle Ns depend on B only.

**Free motion.** ``J = 6 kg``, ``f_d = 10 N``, nominal approach ``D = 0.1 m``: started at rest,
the free MSD first reaches ``x = D`` after Nc = 25, 19, 21, 30 samples for Table A.1's (B, K) =
(50, 10), (30, 10), (30, 50), (50, 50) - exactly (theory.md 4.3; any J in [5.85, 6.23] does).

**Contact model** (the thesis's is lost; hgdl's choice, see docs/robot.md).  The strut, through
the fingers and the wrist's force sensor, is a unilateral Kelvin-Voigt contact
``f = max(0, Ke (x - D_true) + Be x')`` while ``x > D_true`` (0 otherwise), where ``D_true`` is
the true distance to the strut top along Z_tip (it differs from D by the errors of the pose
estimate and of e1).  Contact is detected at the first sample with ``x >= D_true``; the
accommodation controller then moves its spring's rest point from the start to the planned contact
depth ``D`` (before contact ``x_0 = 0``: a guarded move, which is what the Nc fit needs; after it
``x_0 = D``: the tool is held where the estimate says the strut is).  The steady contact force is
then ``Ke (f_d - K (D_true - D)) / (Ke + K)``: a stiffer virtual spring K turns both the contact
compliance and the height error of the estimate into force error - this is what makes the
K = 50 algorithms fail the force test more often.  ``Ke = 6 kN/m`` and ``Be = 20 N s/m`` are
calibrated: with them the noise-free steps-to-settle come out as 24, 43, 38, 21 against Table
A.1's Ns = 24, 40, 40, 24, and the K = 50 algorithms meet the whole specification (clearances
and force test) about half the time, as Table 7.3 says.

**Tests** (Appendix A): T = (T_tip)^-1 T_s^w with the tool after the fine approach (the
position-controller error ignored); ``dy`` within ``Delta Y_max (1 + pc)`` and the yaw ``delta_z``
within ``Delta theta_z,max (1 + oc)``; e2 also ``|f_d - mean f_sensed(N2-10..N2)| < 0.1 N``.  The
implementations return the margins and the force error; the event's specification decides.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot import accommodation
from hgdl.plants.robot.geometry import (
    ORIENTATION_CLEARANCE,
    POSITION_CLEARANCE,
    grasp_error,
    invert,
)
from hgdl.protocol import Batch, batched

__all__ = [
    "SAMPLE_TIME",
    "TIMEOUT_STEPS",
    "VIRTUAL_MASS",
    "DESIRED_FORCE",
    "APPROACH_DISTANCE",
    "FORCE_NOISE_VARIANCE",
    "CONTACT_STIFFNESS",
    "CONTACT_DAMPING",
    "FORCE_WINDOW",
    "MsdModel",
    "msd_model",
    "GraspResponse",
    "accommodate",
    "steps_to_contact",
    "steps_to_settle",
    "clearance_margins",
    "grasp_with_compliance",
    "grasp_hard",
]

FloatArray = NDArray[np.float64]

SAMPLE_TIME = 0.025  # Ts [s]
TIMEOUT_STEPS = 100  # N2
VIRTUAL_MASS = 6.0  # J [kg]
DESIRED_FORCE = 10.0  # f_d [N]
APPROACH_DISTANCE = 0.1  # D [m]: e1 stops 10 cm above the estimated strut
FORCE_NOISE_VARIANCE = 0.01  # [N^2]
CONTACT_STIFFNESS = 6000.0  # Ke [N/m], hgdl's calibrated choice (docs/robot.md)
CONTACT_DAMPING = 20.0  # Be [N s/m], hgdl's calibrated choice (docs/robot.md)
FORCE_WINDOW = 10  # the force test averages samples N2 - 10 .. N2
#: Batches of at most this many runs are simulated run by run on Python floats (same numbers).
SCALAR_RUNS = 16


@dataclass(frozen=True)
class MsdModel:
    """Discrete MSD admittance of Fig. A.4: state (x, v), input u [N], output x [m].

    Attributes:
        A: shape (2, 2); B: shape (2,), so that ``state_{k+1} = A state_k + B u_k``.
        sample_time: Ts [s].
    """

    A: FloatArray
    B: FloatArray
    sample_time: float = SAMPLE_TIME

    @cached_property
    def system(self) -> Any:
        """The python-control ``StateSpace`` (dt = Ts), for analysis (poles, responses).

        Built on first use: a simulation needs only ``A`` and ``B``, and importing python-control
        costs about 2 s and 60 MB in every process that does it.
        """
        import control  # heavy: imported only for analysis

        return control.ss(self.A, self.B[:, None], [[1.0, 0.0]], 0, dt=self.sample_time)


@lru_cache(maxsize=64)
def msd_model(damping: float, stiffness: float, mass: float = VIRTUAL_MASS) -> MsdModel:
    """Fig. A.4's discrete MSD for damper B [N s/m], spring K [N/m] and mass J [kg], cached.

    Continuous model ``x' = v, J v' = u - B v - K x`` (state matrices ``a_c``, ``b_c``),
    discretised by the two rectangular integrators of Fig. A.4 (semi-implicit Euler, see the
    module docstring).  The discrete python-control system is :attr:`MsdModel.system`.
    """
    if damping < 0 or stiffness < 0 or mass <= 0:
        raise HgdlRuntimeError(
            f"MSD parameters must be B >= 0, K >= 0, J > 0; got B={damping}, K={stiffness}, "
            f"J={mass}"
        )
    ts = SAMPLE_TIME
    a_c = np.array([[0.0, 1.0], [-stiffness / mass, -damping / mass]])
    b_c = np.array([0.0, 1.0 / mass])
    # v_{k+1} = v_k + Ts (row 1 of the continuous model); x_{k+1} = x_k + Ts v_{k+1}.
    a_d = np.eye(2)
    a_d[1] += ts * a_c[1]
    a_d[0] += ts * a_d[1]
    b_d = np.array([ts * ts * b_c[1], ts * b_c[1]])
    return MsdModel(A=a_d, B=b_d, sample_time=ts)


@dataclass(frozen=True)
class GraspResponse:
    """A batch of accommodation runs (:func:`accommodate`).

    Attributes:
        position: x_k [m], shape (b, N2 + 1), k = 0..N2.
        force: the true contact force f_k [N], shape (b, N2 + 1).
        sensed_force: f_k + n_k [N], shape (b, N2 + 1).
        contact_step: first k with x_k >= D_true, shape (b,) (N2 + 1 if no contact).
    """

    position: FloatArray
    force: FloatArray
    sensed_force: FloatArray
    contact_step: NDArray[np.int64]


def accommodate(
    damping: float,
    stiffness: float,
    contact_distance: ArrayLike,
    force_noise: ArrayLike,
    *,
    contact_stiffness: float = CONTACT_STIFFNESS,
    contact_damping: float = CONTACT_DAMPING,
    desired_force: float = DESIRED_FORCE,
    approach_distance: float = APPROACH_DISTANCE,
    mass: float = VIRTUAL_MASS,
) -> GraspResponse:
    """Run the position-accommodation loop for a batch, vectorized (module docstring).

    Args:
        damping, stiffness: the MSD's B [N s/m] and K [N/m].
        contact_distance: D_true, distance to the strut top along Z_tip [m], shape (b,).
        force_noise: force-sensor noise n_k [N], shape (b, samples); samples = N2 + 1 for e2.
        contact_stiffness, contact_damping: Ke [N/m] and Be [N s/m] of the contact.
        desired_force: f_d [N].
        approach_distance: D, the planned contact depth [m] (the spring's rest point in contact).
        mass: J [kg].
    """
    if contact_stiffness < 0 or contact_damping < 0:
        raise HgdlRuntimeError(
            f"contact stiffness and damping must be >= 0, got Ke={contact_stiffness}, "
            f"Be={contact_damping}"
        )
    model = msd_model(float(damping), float(stiffness), float(mass))
    distance = np.asarray(contact_distance, dtype=float)
    noise = np.asarray(force_noise, dtype=float)
    b, samples = noise.shape
    compiled = accommodation.kernel()
    if compiled is not None:  # the same operations as both loops below, in C
        a00, a01, a10, a11 = (float(c) for c in np.asarray(model.A).ravel())
        b0, b1 = (float(c) for c in np.asarray(model.B).ravel())
        position, force, contact_step = accommodation.accommodate_runs(
            compiled, (a00, a01, a10, a11, b0, b1),
            (float(stiffness) * approach_distance, contact_stiffness, contact_damping,
             desired_force), distance, noise)
        return GraspResponse(position, force, force + noise, contact_step)
    if b <= SCALAR_RUNS:
        return _accommodate_runs(
            model, float(stiffness), distance, noise, contact_stiffness=contact_stiffness,
            contact_damping=contact_damping, desired_force=desired_force,
            approach_distance=approach_distance,
        )
    # rows are samples (each sample's values contiguous); transposed on return
    position = np.zeros((samples, b))
    force = np.zeros((samples, b))
    x = np.zeros(b)
    v = np.zeros(b)
    contact_step = np.full(b, samples, dtype=np.int64)
    in_contact = np.zeros(b, dtype=bool)
    a00, a01, a10, a11 = (float(c) for c in np.asarray(model.A).ravel())
    b0, b1 = (float(c) for c in np.asarray(model.B).ravel())
    drive = np.ascontiguousarray((desired_force - noise).T)  # u_k = f_d - (f_k + n_k) + K x_0
    spring_rest = np.zeros(b)  # K x_0
    any_in_contact = all_in_contact = False
    # with no run in contact no penetration is positive, so the force is 0 (unless a distance is
    # NaN, whose force the general expression makes NaN)
    finite = not np.isnan(distance).any()
    for k in range(samples):
        if not all_in_contact:
            new = (x >= distance) & ~in_contact
            if new.any():
                contact_step[new] = k
                spring_rest[new] = stiffness * approach_distance
                in_contact |= new
                any_in_contact = True
                all_in_contact = bool(in_contact.all())
        position[k] = x
        if any_in_contact or not finite:
            penetration = x - distance
            f = np.maximum(contact_stiffness * penetration + contact_damping * v, 0.0)
            f[penetration <= 0] = 0.0
            force[k] = f
            u = drive[k] - f + spring_rest
        else:
            u = drive[k] + spring_rest  # bit for bit drive - f + K x_0 with f = 0
        x, v = a00 * x + a01 * v + b0 * u, a10 * x + a11 * v + b1 * u
    position, force = position.T, force.T
    return GraspResponse(position, force, force + noise, contact_step)


def _accommodate_runs(
    model: MsdModel,
    stiffness: float,
    distance: FloatArray,
    noise: FloatArray,
    *,
    contact_stiffness: float,
    contact_damping: float,
    desired_force: float,
    approach_distance: float,
) -> GraspResponse:
    """:func:`accommodate` run by run on Python floats, for batches of a few runs.

    The same IEEE operations in the same order as the vectorized loop (so the same numbers,
    tested), without the cost of a dozen numpy calls per sample on arrays of a few elements.
    """
    b, samples = noise.shape
    position = np.zeros((b, samples))
    force = np.zeros((b, samples))
    contact_step = np.full(b, samples, dtype=np.int64)
    a00, a01, a10, a11 = (float(c) for c in np.asarray(model.A).ravel())
    b0, b1 = (float(c) for c in np.asarray(model.B).ravel())
    rest_in_contact = stiffness * approach_distance
    for i in range(b):
        d = float(distance[i])
        drive = (desired_force - noise[i]).tolist()
        x = v = spring_rest = 0.0
        contact = samples
        xs = [0.0] * samples
        fs = [0.0] * samples
        for k in range(samples):
            if contact == samples and x >= d:
                contact = k
                spring_rest = rest_in_contact
            xs[k] = x
            penetration = x - d
            if penetration <= 0.0:
                u = drive[k] + spring_rest  # bit for bit drive - f + K x_0 with f = 0
            else:
                f = contact_stiffness * penetration + contact_damping * v
                if f < 0.0:  # np.maximum(f, 0): NaN stays NaN
                    f = 0.0
                fs[k] = f
                u = drive[k] - f + spring_rest
            x, v = a00 * x + a01 * v + b0 * u, a10 * x + a11 * v + b1 * u
        position[i] = xs
        force[i] = fs
        contact_step[i] = contact
    return GraspResponse(position, force, force + noise, contact_step)


@lru_cache(maxsize=64)
def steps_to_contact(
    damping: float, stiffness: float, distance: float = APPROACH_DISTANCE
) -> int:
    """Nc: samples from rest until the free MSD first reaches ``distance`` (Table A.1), no noise."""
    response = accommodate(damping, stiffness, [distance], np.zeros((1, 4 * TIMEOUT_STEPS)))
    return int(response.contact_step[0])


def steps_to_settle(
    damping: float,
    stiffness: float,
    *,
    contact_stiffness: float = CONTACT_STIFFNESS,
    contact_damping: float = CONTACT_DAMPING,
    tolerance: float = 0.05,
) -> int:
    """Ns: samples from contact until the force stays within ``tolerance`` f_d, no noise
    (Table A.1), with the strut exactly where it was estimated."""
    response = accommodate(
        damping,
        stiffness,
        [APPROACH_DISTANCE],
        np.zeros((1, 4 * TIMEOUT_STEPS)),
        contact_stiffness=contact_stiffness,
        contact_damping=contact_damping,
    )
    outside = np.nonzero(np.abs(response.force[0] - DESIRED_FORCE) > tolerance * DESIRED_FORCE)[0]
    return int(outside[-1] + 1 - response.contact_step[0])


def clearance_margins(
    tip: ArrayLike,
    strut: ArrayLike,
    *,
    position_widening: float,
    orientation_widening: float,
) -> tuple[FloatArray, FloatArray]:
    """Clearance margins of a grasp: ``Delta Y_max (1 + pc) - |dy|`` and ``Delta theta_max (1 + oc)
    - |delta_z|`` [m, rad], shape (...); positive means the test passes (Fig. A.5)."""
    dy, yaw = grasp_error(tip, strut)
    return (
        POSITION_CLEARANCE * (1 + position_widening) - np.abs(dy),
        ORIENTATION_CLEARANCE * (1 + orientation_widening) - np.abs(yaw),
    )


def _check_widening(position_widening: float, orientation_widening: float) -> None:
    if position_widening < 0 or orientation_widening < 0:
        raise HgdlRuntimeError(
            "clearance widening factors must be >= 0, got "
            f"position_widening={position_widening}, orientation_widening={orientation_widening}"
        )


def _approach(batch: Batch) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Start tool poses, true strut poses and D_true (strut origin's z in the tool frame)."""
    tips = np.stack([world.tip for world in batch.worlds])
    struts = np.stack([world.true_pose for world in batch.worlds])
    distance = (invert(tips) @ struts)[:, 2, 3]
    return tips, struts, distance


def _finish(batch: Batch, tips: FloatArray, travel: FloatArray) -> None:
    """Leave each world's tool where the grasp ended: ``T_tip TRANS((0, 0, x))`` (the joints
    follow by inverse kinematics, :meth:`~hgdl.plants.robot.world.StrutWorld.move_tool`)."""
    offsets = np.zeros((len(travel), 4, 4))
    offsets[:] = np.eye(4)
    offsets[:, 2, 3] = travel
    final = tips @ offsets
    for world, tip in zip(batch.worlds, final, strict=True):
        world.move_tool(tip)


@batched
def grasp_with_compliance(
    batch: Batch,
    *,
    B: float,  # noqa: N803 - the thesis's symbols
    K: float,  # noqa: N803
    position_widening: float,
    orientation_widening: float,
    Nc: float | None = None,  # noqa: N803
    contact_stiffness: float = CONTACT_STIFFNESS,
    contact_damping: float = CONTACT_DAMPING,
) -> Mapping[str, FloatArray]:
    """e2, grasp object with compliance (a21-a24): position accommodation, then the three tests.

    Args:
        batch: the runs that chose this algorithm (worlds: ``StrutWorld``, tool 10 cm above the
            estimated strut where e1 left it).
        B, K: the MSD's damper [N s/m] and spring [N/m] (Table A.1).
        position_widening, orientation_widening: pc and oc, the clearances' compliance widening.
        Nc: the steps-to-contact the file's cost uses; checked against the model if given.
        contact_stiffness, contact_damping: Ke [N/m] and Be [N s/m] of the contact.

    Returns:
        ``position_margin`` [m], ``orientation_margin`` [rad] and ``force_error`` =
        ``|f_d - mean sensed force over samples N2-10..N2|`` [N], each shape (len(batch),).
    """
    _check_widening(position_widening, orientation_widening)
    if Nc is not None and steps_to_contact(B, K) != round(Nc):
        raise HgdlRuntimeError(
            f"grasp_with_compliance: Nc = {Nc} but the MSD with B={B}, K={K} reaches contact "
            f"after {steps_to_contact(B, K)} steps"
        )
    sigma = float(np.sqrt(FORCE_NOISE_VARIANCE))
    noise = np.stack([rng.normal(0.0, sigma, TIMEOUT_STEPS + 1) for rng in batch.rngs])
    tips, struts, distance = _approach(batch)
    response = accommodate(
        B, K, distance, noise, contact_stiffness=contact_stiffness, contact_damping=contact_damping
    )
    window = response.sensed_force[:, TIMEOUT_STEPS - FORCE_WINDOW :]
    force_error = np.abs(DESIRED_FORCE - window.mean(axis=1))
    position_margin, orientation_margin = clearance_margins(
        tips,
        struts,
        position_widening=position_widening,
        orientation_widening=orientation_widening,
    )
    _finish(batch, tips, response.position[:, -1])
    return {
        "position_margin": position_margin,
        "orientation_margin": orientation_margin,
        "force_error": force_error,
    }


@batched
def grasp_hard(
    batch: Batch,
    *,
    position_widening: float = 0.0,
    orientation_widening: float = 0.2,
    Nc: float = 40,  # noqa: N803
) -> Mapping[str, FloatArray]:
    """e5, grasp object hard (a51): position control only, passive compliance (Appendix A).

    The tool is position-controlled down the nominal approach D along Z_tip in Nc samples (the
    position-controller error ignored, as for e2); there is no force feedback and no force test.

    Args:
        batch: the runs that chose this algorithm.
        position_widening, orientation_widening: pc = 0 and oc = 0.2 (passive compliance).
        Nc: steps to contact (40 by design; it only enters the cost).

    Returns:
        ``position_margin`` [m] and ``orientation_margin`` [rad], each shape (len(batch),).
    """
    _check_widening(position_widening, orientation_widening)
    if Nc <= 0:
        raise HgdlRuntimeError(f"grasp_hard: Nc must be positive, got {Nc}")
    tips, struts, distance = _approach(batch)
    position_margin, orientation_margin = clearance_margins(
        tips,
        struts,
        position_widening=position_widening,
        orientation_widening=orientation_widening,
    )
    _finish(batch, tips, np.minimum(distance, APPROACH_DISTANCE))
    return {"position_margin": position_margin, "orientation_margin": orientation_margin}

