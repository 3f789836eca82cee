"""The world model of the strut-grabbing case study (the thesis's Matlab globals, Appendix A.2).

One :class:`StrutWorld` is built per sample function; the runtime calls
:meth:`StrutWorld.begin_task` before each task run with the true environment state.  The events of
a task share it, in task order (e.g. e3 e4 e1 e2):

* e3 (:func:`~hgdl.plants.robot.stereo.locate_object`) overwrites ``estimate`` (T_tip,final);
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
from typing import Any

import numpy as np

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot.geometry import STRUT_IN_WORLD
from hgdl.plants.robot.kinematics import forward_kinematics, inverse_kinematics_nearest

__all__ = ["StrutWorld", "ROUGH_JOINT_NOISE", "LIGHTS"]

ROUGH_JOINT_NOISE = float(np.sqrt(1e-5))
"""Default standard deviation [rad] of the noise added to each joint of the true grasp
configuration to make the rough a-priori pose estimate: the joint-position noise of the arm's own
sensors (variance 1e-5 rad^2, Appendix A), i.e. the pose the arm would report if it had been
taught the strut by hand; about 3.2 mrad, 1-2 mm at the strut (docs/robot.md)."""

LIGHTS = ("on", "off")


class StrutWorld:
    """What the events of one sample function share: the strut, its estimates, the arm.

    Args:
        rough_joint_noise: standard deviation [rad] of the independent Gaussian noise added to each
            of the six joint angles of the true grasp configuration to obtain the rough estimate
            ("noise added to the joint positions corresponding to the actual pose", Appendix A).

    Attributes:
        true_pose: the true strut pose T_s^w (A.5), shape (4, 4).
        grasp_configuration: the joint angles [rad] that put the tool on the true strut frame
            (the inverse-kinematics branch nearest the zero position), shape (6,).
        rough_estimate: the a-priori estimate of this task run, shape (4, 4).
        estimate: the current strut-pose estimate T_tip,final, shape (4, 4).
        plan: the trajectory set by e4 (None until then).
        q: current joint angles [rad], shape (6,).
        tip: current tool pose (forward kinematics of ``q``), shape (4, 4).
        lights: the true lights state, ``"on"`` or ``"off"``.
    """

    def __init__(self, *, rough_joint_noise: float = ROUGH_JOINT_NOISE) -> None:
        if not (np.isfinite(rough_joint_noise) and rough_joint_noise >= 0):
            raise HgdlRuntimeError(
                f"StrutWorld: rough_joint_noise must be a finite number >= 0 [rad], got "
                f"{rough_joint_noise}"
            )
        self.rough_joint_noise = float(rough_joint_noise)
        self.true_pose = STRUT_IN_WORLD.copy()
        self.grasp_configuration = inverse_kinematics_nearest(self.true_pose, np.zeros(6))
        self.q = np.zeros(6)
        self.tip = forward_kinematics(self.q)
        self.rough_estimate = self.true_pose.copy()
        self.estimate = self.true_pose.copy()
        self.plan: Any = None
        self.lights = "on"

    def begin_task(self, state: Mapping[str, str], rng: np.random.Generator) -> None:
        """Reset for a new task run in the true ``state`` (``{"lights": "on" | "off"}``).

        Draws the rough estimate from ``rng`` (six normal variates, always, so the run's stream
        does not depend on the state): ``FK(q_grasp + noise)``.
        """
        lights = state.get("lights", "on")
        if lights not in LIGHTS:
            raise HgdlRuntimeError(f"StrutWorld: lights must be 'on' or 'off', got {lights!r}")
        self.lights = lights
        noise = rng.normal(0.0, 1.0, 6) * self.rough_joint_noise
        self.rough_estimate = forward_kinematics(self.grasp_configuration + noise)
        self.estimate = self.rough_estimate.copy()
        self.plan = None
        self.q = np.zeros(6)
        self.tip = forward_kinematics(self.q)

    def __repr__(self) -> str:
        return f"StrutWorld(rough_joint_noise={self.rough_joint_noise})"
