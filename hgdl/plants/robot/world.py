"""The world model of the strut-grabbing case study (the thesis's Matlab globals, Appendix A.2).

One :class:`StrutWorld` is built per sample function; the runtime calls
:meth:`StrutWorld.begin_task` before each task run with the true environment state.  The events of
a task share it, in task order (e.g. e3 e4 e1 e2):

* ``rough_estimate`` is the nominal (a-priori) pose of the strut on the workbench, which
  differs from the true pose by where the strut was actually put down (:func:`rough_estimate`);
* e3 (:func:`~hgdl.plants.robot.stereo.locate_object`) images the strut from the cameras' true
  pose ``camera_pose`` and overwrites ``estimate`` (T_tip,final), computed with the calibrated
  camera pose (A.6);
* e4 (trajectory planning) sets ``plan``, the joint-space trajectory to 10 cm above ``estimate``;
* e1 (computed-torque move) sets ``q`` and ``tip`` to the actual final state;
* e2 / e5 (:mod:`~hgdl.plants.robot.compliance`) grasp from ``tip`` and test against
  ``true_pose``.

All poses are 4x4 homogeneous transforms in the world frame (PUMA frame 1 at the zero position),
metres and radians; the tool frame is the one of :mod:`~hgdl.plants.robot.kinematics` (frame 6
plus the gripper offset along z_6), and at a perfect grasp it coincides with the strut frame.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot.geometry import (
    CAMERA_IN_WORLD,
    STRUT_IN_TABLE,
    STRUT_IN_WORLD,
    small_rotation,
    small_rotations,
    strut_extremes,
)
from hgdl.plants.robot.kinematics import forward_kinematics, inverse_kinematics_nearest
from hgdl.plants.robot.stereo import pose_from_extremes
from hgdl.protocol import Batch

__all__ = ["StrutWorld", "rough_estimate", "rough_estimates", "PLACEMENT_ERROR",
           "CAMERA_REGISTRATION_ERROR", "LIGHTS"]

PLACEMENT_ERROR = 10e-3
"""Default standard deviation [m] of the error, along each axis of the table top, of each of the
strut's two end-points between where the strut was put down and its nominal place on the
workbench (the a-priori pose, which the rough estimate is): about 7 mm sideways at the grasp and
5 deg of yaw, so that a grasp from the rough estimate succeeds about a quarter of the time
(docs/robot.md, where it is calibrated against section 7.2.2's direct-reinforcement findings)."""

_TRUE_EXTREMES = strut_extremes(STRUT_IN_TABLE)
_TRUE_EXTREMES.setflags(write=False)

CAMERA_REGISTRATION_ERROR = 0.9e-3
"""Default standard deviation [rad] of each of the three angles by which the cameras' true pose
differs from the calibrated T_c^w (A.6) in a task run: the angular error of the hand-eye
registration of the ceiling-mounted stereo head to the arm.  0.9 mrad (0.05 deg) moves the
strut's image-derived position about 1.8 mm sideways at the 1.97 m working distance
(docs/robot.md, where it is calibrated against Table 7.3's grasp reliabilities)."""

LIGHTS = ("on", "off")

_ZERO_TIP = forward_kinematics(np.zeros(6))
_ZERO_TIP.setflags(write=False)


@lru_cache(maxsize=1)
def _grasp_configuration() -> NDArray[np.float64]:
    """The joints putting the tool on the strut of (A.5), IK branch nearest q = 0, shape (6,),
    computed once per process (it costs about 0.5 ms, every world has the same strut)."""
    q = inverse_kinematics_nearest(STRUT_IN_WORLD, np.zeros(6))
    q.setflags(write=False)
    return q


def rough_estimate(placement: ArrayLike) -> NDArray[np.float64]:
    """The a-priori strut pose of a task run: the nominal place on the workbench.

    The thesis fixes the true pose (A.4)-(A.5); the strut is put down each time with an error
    relative to its nominal place, so hgdl draws the nominal place relative to the true one:
    each end-point P_i of the top edge moved on the table top by ``placement[i]`` (a zero-mean
    Gaussian error, so its sign is immaterial), and the pose rebuilt from the two end-points by
    e3's own steps 4-7 (:func:`~hgdl.plants.robot.stereo.pose_from_extremes`).  The strut lies on
    the table whatever the error, so its height, roll and pitch are exact; its position across
    and along its axis and its yaw are not.

    Args:
        placement: shape (2, 2), the (X^t, Y^t) errors [m] of P_1 and P_2.

    Returns:
        T_s^w of the nominal pose, shape (4, 4).
    """
    return rough_estimates(np.asarray(placement, dtype=float)[None])[0]


def rough_estimates(placements: ArrayLike) -> NDArray[np.float64]:
    """:func:`rough_estimate` of each of ``placements`` (b, 2, 2) -> (b, 4, 4): the same
    operations row by row, so each row's bits are :func:`rough_estimate`'s."""
    placements = np.asarray(placements, dtype=float)
    extremes = np.broadcast_to(_TRUE_EXTREMES, (len(placements), 2, 3)).copy()
    extremes[:, :, :2] += placements
    return pose_from_extremes(extremes)


def _lights(state: Mapping[str, str]) -> str:
    """The lights of a true state (``on`` where the state does not say), checked."""
    lights = state.get("lights", "on")
    if lights not in LIGHTS:
        raise HgdlRuntimeError(f"StrutWorld: lights must be 'on' or 'off', got {lights!r}")
    return lights


class StrutWorld:
    """What the events of one sample function share: the strut, its estimates, the arm.

    Args:
        placement_error: standard deviation [m] of the independent Gaussian errors, along the
            table's X and Y axes, of each of the strut's two end-points relative to the nominal
            place on the workbench, drawn every task run; the rough estimate is the nominal pose
            (:func:`rough_estimate`).
        camera_registration_error: standard deviation [rad] of each of the three independent
            Gaussian angles (a rotation vector in the camera frame, about the camera origin) of
            the cameras' true pose relative to the calibrated T_c^w (A.6), drawn every task run.

    Attributes:
        true_pose: the true strut pose T_s^w (A.5), shape (4, 4).
        grasp_configuration: the joint angles [rad] that put the tool on the true strut frame
            (the inverse-kinematics branch nearest the zero position), shape (6,).
        rough_estimate: the a-priori estimate of this task run, shape (4, 4).
        estimate: the current strut-pose estimate T_tip,final, shape (4, 4).
        plan: the trajectory set by e4 (None until then).
        q: current joint angles [rad], shape (6,).
        tip: current tool pose (forward kinematics of ``q``), shape (4, 4).
        camera_pose: the cameras' true pose T_c^w of this task run, shape (4, 4); the calibrated
            (A.6) until the first ``begin_task``.
        lights: the true lights state, ``"on"`` or ``"off"``.
    """

    def __init__(
        self,
        *,
        placement_error: float = PLACEMENT_ERROR,
        camera_registration_error: float = CAMERA_REGISTRATION_ERROR,
    ) -> None:
        for name, value in (
            ("placement_error", placement_error),
            ("camera_registration_error", camera_registration_error),
        ):
            if not (np.isfinite(value) and value >= 0):
                raise HgdlRuntimeError(
                    f"StrutWorld: {name} must be a finite number >= 0, got {value}"
                )
        self.placement_error = float(placement_error)
        self.camera_registration_error = float(camera_registration_error)
        self.camera_pose = CAMERA_IN_WORLD.copy()
        self.true_pose = STRUT_IN_WORLD.copy()
        self.grasp_configuration = _grasp_configuration().copy()
        self._q: NDArray[np.float64] = np.zeros(6)
        self._q_near: NDArray[np.float64] | None = None
        self.tip = _ZERO_TIP.copy()
        self.rough_estimate = self.true_pose.copy()
        self.estimate = self.true_pose.copy()
        self.plan: Any = None
        self.lights = "on"

    def begin_task(self, state: Mapping[str, str], rng: np.random.Generator) -> None:
        """Reset for a new task run in the true ``state`` (``{"lights": "on" | "off"}``).

        Draws from ``rng``, always in this order and whatever the state (so the run's stream does
        not depend on it): four normal variates for the rough estimate (the placement errors
        (x_1, y_1, x_2, y_2) of the two end-points, :func:`rough_estimate`), then three for the
        cameras' registration error, ``camera_pose = T_c^w R(phi)`` with
        ``phi ~ N(0, sigma^2 I_3)`` a rotation vector in the camera frame.
        """
        lights = _lights(state)
        placement = rng.normal(0.0, 1.0, (2, 2)) * self.placement_error
        rough = rough_estimate(placement)
        registration = rng.normal(0.0, 1.0, 3) * self.camera_registration_error
        self._reset(lights, rough, CAMERA_IN_WORLD @ small_rotation(registration))

    def _reset(self, lights: str, rough: NDArray[np.float64],
               camera: NDArray[np.float64]) -> None:
        """The state of a task run's start: the lights, the rough estimate of the strut's pose
        (also the estimate so far), the cameras' pose, no plan, the zero joints and tip."""
        self.lights = lights
        self.rough_estimate = rough
        self.estimate = rough.copy()
        self.camera_pose = camera
        self.plan = None
        self.q = np.zeros(6)
        self.tip = _ZERO_TIP.copy()

    @classmethod
    def begin_tasks(cls, batch: Batch) -> None:
        """:meth:`begin_task` of every world of ``batch`` in one call (the batched hook of
        :mod:`hgdl.runtime.world_hooks`; ``begin_task`` stays the cheaper form for one run, and
        the two are tested equal bit for bit): each run's seven variates in one draw from its own
        generator (the same stream as four, then three), the poses of all the runs computed
        together by per-run operations (:func:`rough_estimates`,
        :func:`~hgdl.plants.robot.geometry.small_rotations`), so every run gets the bits it gets
        alone."""
        worlds = batch.worlds
        lights = [_lights(state) for state in batch.states]
        n = len(worlds)
        draws = np.array([rng.normal(0.0, 1.0, 7) for rng in batch.rngs]).reshape(n, 7)
        placement_error = np.array([w.placement_error for w in worlds])
        registration_error = np.array([w.camera_registration_error for w in worlds])
        rough = rough_estimates(draws[:, :4].reshape(n, 2, 2) * placement_error[:, None, None])
        cameras = CAMERA_IN_WORLD @ small_rotations(draws[:, 4:] * registration_error[:, None])
        for world, on, estimate, camera in zip(worlds, lights, rough, cameras, strict=True):
            world._reset(on, estimate, camera)

    @property
    def q(self) -> NDArray[np.float64]:
        """Current joint angles [rad], shape (6,).

        After :meth:`move_tool` they are the inverse-kinematics solution of ``tip`` nearest the
        joints before the move, computed when first read: a grasp ends the task, and the next
        task run starts from the zero position, so in a simulation they are seldom read.
        """
        if self._q_near is not None:
            self._q = inverse_kinematics_nearest(self.tip[None], self._q_near[None])[0]
            self._q_near = None
        return self._q

    @q.setter
    def q(self, value: ArrayLike) -> None:
        self._q = np.asarray(value, dtype=float)
        self._q_near = None

    def move_tool(self, tip: ArrayLike) -> None:
        """The tool moved to the pose ``tip`` (4, 4) under Cartesian control (e2, e5); the
        joints follow (:attr:`q`)."""
        reference = self.q
        self.tip = np.asarray(tip, dtype=float)
        self._q_near = reference

    def __repr__(self) -> str:
        return (
            f"StrutWorld(placement_error={self.placement_error}, "
            f"camera_registration_error={self.camera_registration_error})"
        )
