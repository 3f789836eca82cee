"""Event e4, plan trajectory: a minimum-jerk joint-space trajectory (algorithm a41).

Appendix A: the manipulator moves "from the zero position to 10 cm above the estimated strut",
``TRANS((0, 0, 0.1)) . T_tip,final``, at a tip velocity of 0.6 m/s, along a minimum-jerk
trajectory (Kyriakopoulos & Saridis).  In joint space the minimum-jerk motion between two rest
states is the quintic

    q_d(t) = q_0 + (q_f - q_0) s(tau),   s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,   tau = t / T,

with zero velocity and acceleration at both ends.  The goal ``q_f`` is the inverse-kinematics
branch nearest the current joints.  The duration ``T`` is the length of the tip's path (the
forward kinematics of the joint path, which does not depend on the timing) divided by the mean
tip speed (0.6 m/s by default; the peak tip speed is then about 1.9 times higher, 15/8 for a
straight path).

Everything is numpy, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot import chain
from hgdl.plants.robot.kinematics import (
    GEOMETRY,
    compiled_chain,
    forward_kinematics,
    inverse_kinematics_nearest,
    trans,
)
from hgdl.plants.robot.parameters import TOOL_OFFSET
from hgdl.protocol import Batch, batched

__all__ = [
    "minimum_jerk",
    "JointTrajectory",
    "plan_minimum_jerk",
    "plan_minimum_jerk_batch",
    "tip_path_lengths",
    "plan_trajectory",
    "positive_parameter",
    "PATH_SAMPLES",
]

FloatArray = NDArray[np.float64]

#: Points along the path used to measure the tip's path length.
PATH_SAMPLES = 200


def minimum_jerk(tau: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The quintic minimum-jerk profile and its first two derivatives with respect to ``tau``.

    Args:
        tau: normalized time ``t / T``, any shape; values are clipped to [0, 1] (at rest outside).

    Returns:
        ``(s, ds/dtau, d2s/dtau2)``, each of the shape of ``tau``.
    """
    tau = np.asarray(tau, dtype=float)
    inside = (tau > 0.0) & (tau < 1.0)
    t = np.clip(tau, 0.0, 1.0)
    s = t**3 * (10.0 - 15.0 * t + 6.0 * t**2)
    ds = np.where(inside, 30.0 * t**2 * (1.0 - t) ** 2, 0.0)
    dds = np.where(inside, 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t), 0.0)
    return s, ds, dds


@dataclass(frozen=True)
class JointTrajectory:
    """A minimum-jerk joint trajectory from rest at ``q_start`` to rest at ``q_goal``.

    Attributes:
        q_start: initial joint angles [rad], shape (6,).
        q_goal: final joint angles [rad], shape (6,).
        duration: motion time T [s]; the trajectory holds ``q_goal`` afterwards.
        goal_pose: the tool pose the goal reaches, shape (4, 4) [m].
    """

    q_start: FloatArray
    q_goal: FloatArray
    duration: float
    goal_pose: FloatArray

    def sample(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Desired joint positions [rad], velocities [rad/s], accelerations [rad/s^2] at ``t`` [s].

        Args:
            t: times [s], shape (n,).

        Returns:
            three arrays of shape (n, 6).
        """
        t = np.asarray(t, dtype=float)
        s, ds, dds = minimum_jerk(t / self.duration)
        delta = self.q_goal - self.q_start
        q = self.q_start + s[:, None] * delta
        qd = (ds / self.duration)[:, None] * delta
        qdd = (dds / self.duration**2)[:, None] * delta
        return q, qd, qdd

    def tip_path_length(self, samples: int = PATH_SAMPLES) -> float:
        """Length of the tool-tip path [m] (polyline through ``samples`` points)."""
        return float(tip_path_lengths(self.q_start, self.q_goal, samples))


def tip_path_lengths(
    q_start: ArrayLike, q_goal: ArrayLike, samples: int = PATH_SAMPLES
) -> FloatArray:
    """Lengths [m] of the tool-tip paths of minimum-jerk moves (polylines through ``samples``
    points), vectorized: ``q_start``, ``q_goal`` of shape (..., 6) give shape (...)."""
    s = _path_fractions(samples)
    q_start = np.asarray(q_start, dtype=float)[..., None, :]
    q = q_start + s[:, None] * (np.asarray(q_goal, dtype=float)[..., None, :] - q_start)
    compiled = compiled_chain()
    if compiled is not None and q.ndim == 3:  # the same bits (compiled_chain checks it)
        segments = chain.segments(compiled, np.cos(q), np.sin(q), GEOMETRY, TOOL_OFFSET)
    else:
        tips = forward_kinematics(q)[..., :3, 3]
        segments = np.linalg.norm(np.diff(tips, axis=-2), axis=-1)
    return np.sum(segments, axis=-1)


@lru_cache(maxsize=4)
def _path_fractions(samples: int) -> FloatArray:
    """s(tau) of :func:`minimum_jerk` at ``samples`` equally spaced tau in [0, 1] (read-only)."""
    s = minimum_jerk(np.linspace(0.0, 1.0, samples))[0]
    s.setflags(write=False)
    return s


def plan_minimum_jerk(
    q_start: ArrayLike, goal_pose: ArrayLike, *, tip_speed: float = 0.6
) -> JointTrajectory | None:
    """Plan a minimum-jerk move from ``q_start`` to a tool pose (a41).

    Args:
        q_start: current joint angles [rad], shape (6,).
        goal_pose: desired tool pose in the world frame, shape (4, 4) [m].
        tip_speed: mean tip speed along the path [m/s] (the thesis's 0.6 m/s).

    Returns:
        the trajectory, or None when the pose is out of the arm's reach.
    """
    q_start = np.asarray(q_start, dtype=float)
    goal_pose = np.asarray(goal_pose, dtype=float)
    return plan_minimum_jerk_batch(q_start[None], goal_pose[None], tip_speed=tip_speed)[0]


def plan_minimum_jerk_batch(
    q_start: ArrayLike, goal_pose: ArrayLike, *, tip_speed: float = 0.6
) -> list[JointTrajectory | None]:
    """:func:`plan_minimum_jerk` for a batch of moves, vectorized (one inverse-kinematics call
    and one path-length evaluation for the whole batch; the same numbers, run by run).

    Args:
        q_start: current joint angles [rad], shape (b, 6).
        goal_pose: desired tool poses in the world frame, shape (b, 4, 4) [m].
        tip_speed: mean tip speed along the path [m/s].

    Returns:
        b trajectories, None where the pose is out of the arm's reach.
    """
    q_start = np.asarray(q_start, dtype=float)
    goal_pose = np.asarray(goal_pose, dtype=float)
    q_goal = inverse_kinematics_nearest(goal_pose, q_start)
    reachable = np.all(np.isfinite(q_goal), axis=-1)
    lengths = np.full(len(q_start), np.nan)
    if reachable.any():
        lengths[reachable] = tip_path_lengths(q_start[reachable], q_goal[reachable])
    return [
        JointTrajectory(q_start[i], q_goal[i], max(float(lengths[i]) / tip_speed, 1e-3),
                        goal_pose[i])
        if reachable[i] else None
        for i in range(len(q_start))
    ]


def positive_parameter(implementation: str, name: str, value: float) -> float:
    """``value`` as a float, or an :class:`HgdlRuntimeError` naming the parameter if not > 0."""
    number = float(value)
    if not np.isfinite(number) or number <= 0.0:
        raise HgdlRuntimeError(f"{implementation}: {name} must be a positive number, got {value!r}")
    return number


@batched
def plan_trajectory(
    batch: Batch, *, tip_speed: float = 0.6, approach_height: float = 0.1
) -> dict[str, Any]:
    """e4 / a41: plan the move to ``approach_height`` above the strut-pose estimate.

    For each run: goal = ``TRANS((0, 0, approach_height)) . world.estimate`` (10 cm above the
    estimate, world z up), planned from ``world.q``; sets ``world.plan`` (None if unreachable).

    Args:
        batch: the runs that chose a41.
        tip_speed: mean tip speed [m/s] (default 0.6).
        approach_height: height above the estimated strut pose [m] (default 0.1).

    Returns:
        ``reachable`` (1.0 or 0.0) and ``duration`` [s] (NaN if unreachable), shape (len(batch),).
    """
    tip_speed = positive_parameter("plan_trajectory", "tip_speed", tip_speed)
    approach = trans(0.0, 0.0, float(approach_height))
    reachable = np.zeros(len(batch))
    duration = np.full(len(batch), np.nan)
    if not len(batch):
        return {"reachable": reachable, "duration": duration}
    goals = np.stack([approach @ world.estimate for world in batch.worlds])
    starts = np.stack([world.q for world in batch.worlds])
    plans = plan_minimum_jerk_batch(starts, goals, tip_speed=tip_speed)
    for i, (world, plan) in enumerate(zip(batch.worlds, plans, strict=True)):
        world.plan = plan
        if plan is not None:
            reachable[i] = 1.0
            duration[i] = plan.duration
    return {"reachable": reachable, "duration": duration}
