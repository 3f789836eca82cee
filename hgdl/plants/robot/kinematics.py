"""PUMA 560 forward and closed-form inverse kinematics (modified DH, Armstrong-Khatib-Burdick).

Frames: the world frame is PUMA frame 1 at the zero position (= frame 0 of the modified-DH chain,
z up); the *tool* (gripper) frame is frame 6 translated by
:data:`~hgdl.plants.robot.puma.TOOL_OFFSET` along ``z_6``, with frame 6's orientation.  At the
zero position ``q = 0`` the tool points up (``z_tool = z_world``) and sits at
(0.4115, 0.1501, 0.5831) m.

The inverse kinematics is the closed-form Paul & Zhang style solution for the PUMA's geometry
(wrist centre from the tool pose, then joints 1-3 from the arm, joints 4-6 from a Y-Z-Y Euler
decomposition of the wrist rotation).  It returns all eight branches::

    branch = 4 * shoulder + 2 * elbow + wrist      (each of shoulder, elbow, wrist is 0 or 1)

with NaN rows where a branch does not exist (target out of reach).  Joint limits are not imposed:
the thesis's moves stay well inside them.

Everything is numpy, vectorized over leading axes, in metres and radians.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hgdl.plants.robot import chain
from hgdl.plants.robot.parameters import ALPHA, TOOL_OFFSET, A, D

__all__ = [
    "link_transforms",
    "forward_kinematics",
    "numpy_chain",
    "compiled_chain",
    "inverse_kinematics",
    "inverse_kinematics_nearest",
    "wrist_center",
    "trans",
    "N_BRANCHES",
]

N_BRANCHES = 8

FloatArray = NDArray[np.float64]

# The arm's constant geometry (see the derivation in inverse_kinematics).
_A2 = float(A[2])  # a_2 = 0.4318 m, upper arm
_A3 = float(A[3])  # a_3 = -0.0203 m, elbow offset
_D4 = float(D[3])  # d_4 = 0.4331 m, forearm
_SHOULDER_OFFSET = float(D[1] + D[2])  # d_2 + d_3 = 0.1501 m
_RHO = float(np.hypot(_A3, _D4))  # distance elbow axis -> wrist centre in the arm plane
_PHI = float(np.arctan2(_A3, _D4))
_ROT_X_MINUS_90 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_SINGULAR = 1e-12


def trans(x: float, y: float, z: float) -> FloatArray:
    """The homogeneous translation TRANS((x, y, z)), shape (4, 4), metres."""
    transform = np.eye(4)
    transform[:3, 3] = (x, y, z)
    return transform


def link_transforms(q: ArrayLike) -> FloatArray:
    """Modified-DH link transforms ``T_{i-1}^{i}`` for joint angles ``q``.

    Args:
        q: joint angles [rad], shape (..., 6).

    Returns:
        shape (..., 6, 4, 4): ``RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i) TransZ(d_i)``.
    """
    q = np.asarray(q, dtype=float)
    c, s = np.cos(q), np.sin(q)
    ca, sa = np.cos(ALPHA), np.sin(ALPHA)
    out = np.zeros(q.shape + (4, 4))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 0, 3] = A
    out[..., 1, 0] = s * ca
    out[..., 1, 1] = c * ca
    out[..., 1, 2] = -sa
    out[..., 1, 3] = -sa * D
    out[..., 2, 0] = s * sa
    out[..., 2, 1] = c * sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = ca * D
    out[..., 3, 3] = 1.0
    return out


def numpy_chain(links: FloatArray, count: int) -> FloatArray:
    """The product of the first ``count`` link transforms, ``links[..., 0] @ links[..., 1] ...``."""
    result = links[..., 0, :, :]
    for i in range(1, count):
        result = result @ links[..., i, :, :]
    return result



#: The links' constant geometry as the compiled chain reads it (:mod:`~hgdl.plants.robot.chain`):
#: rows ``cos alpha_{i-1}``, ``sin alpha_{i-1}``, ``a_{i-1}``, ``d_i`` as :func:`link_transforms`
#: computes them.
GEOMETRY = np.stack([np.cos(ALPHA), np.sin(ALPHA), np.asarray(A, dtype=float),
                     np.asarray(D, dtype=float)])
GEOMETRY.setflags(write=False)

@cache
def compiled_chain() -> Any:
    """:func:`hgdl.plants.robot.chain.kernel` if its poses are :func:`numpy_chain`'s bit for bit
    on random joints, and its tool-tip path segments those of numpy's tips and norm (checked
    once per process), else None."""
    function = chain.kernel()
    if function is None:
        return None
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (64, 6))
    poses = numpy_chain(link_transforms(q), 6)
    got = chain.chain(function, np.cos(q), np.sin(q), GEOMETRY)
    tips = poses[:, :3, 3] + TOOL_OFFSET * poses[:, :3, 2]
    lengths = np.linalg.norm(np.diff(tips.reshape(4, 16, 3), axis=-2), axis=-1)
    paths = q.reshape(4, 16, 6)
    same = (np.array_equal(got, poses) and np.array_equal(
        chain.segments(function, np.cos(paths), np.sin(paths), GEOMETRY, TOOL_OFFSET), lengths))
    return function if same else None


#: From this many poses on, :func:`forward_kinematics` runs the compiled chain (where it gives
#: numpy's bits): below it, the call costs more than it saves.
COMPILED_POSES = 16


def forward_kinematics(q: ArrayLike, tool: bool = True) -> FloatArray:
    """The tool pose (or frame 6's pose) in the world frame.

    Args:
        q: joint angles [rad], shape (..., 6).
        tool: include the tool offset along ``z_6`` (default) or return frame 6.

    Returns:
        homogeneous transforms, shape (..., 4, 4), metres.
    """
    q = np.asarray(q, dtype=float)
    compiled = compiled_chain() if q.size >= 6 * COMPILED_POSES else None
    if compiled is not None:  # the same bits (compiled_chain checks it), without a BLAS call
        pose = chain.chain(compiled, np.cos(q), np.sin(q), GEOMETRY)  # per matrix
    else:
        pose = numpy_chain(link_transforms(q), 6)
        if tool:
            pose = pose.copy()
    if tool:
        pose[..., :3, 3] += TOOL_OFFSET * pose[..., :3, 2]
    return pose


def wrist_center(pose: ArrayLike) -> FloatArray:
    """Wrist centre (origin of frames 4, 5, 6) of a tool pose, shape (..., 3) [m]."""
    pose = np.asarray(pose, dtype=float)
    return pose[..., :3, 3] - TOOL_OFFSET * pose[..., :3, 2]


def inverse_kinematics(pose: ArrayLike) -> FloatArray:
    """All eight closed-form inverse-kinematics branches of a tool pose.

    Derivation (modified DH): the wrist centre in the world frame is
    ``(c1 u - s1 v, s1 u + c1 v, w)`` with ``v = d_2 + d_3`` and, in the arm plane,
    ``u = c2 X - s2 Y``, ``w = -(s2 X + c2 Y)``, ``X = a_2 + a_3 c3 + d_4 s3``,
    ``Y = a_3 s3 - d_4 c3``.  Hence ``u = +-sqrt(px^2 + py^2 - v^2)`` (shoulder), then
    ``a_3 c3 + d_4 s3 = (|p|^2 - v^2 - a_2^2 - a_3^2 - d_4^2) / (2 a_2)`` (two elbow solutions),
    then ``q2`` from a 2x2 rotation.  The wrist rotation satisfies
    ``R_3^6 RotX(-90 deg) = RotY(-q4) RotZ(q5) RotY(-q6)`` (two wrist solutions, ``+-q5``).

    Args:
        pose: tool poses in the world frame, shape (..., 4, 4).

    Returns:
        joint angles [rad], shape (..., 8, 6), branch ``4 shoulder + 2 elbow + wrist``; a branch
        that does not exist (out of reach) is a row of NaN.
    """
    pose = np.asarray(pose, dtype=float)
    center = wrist_center(pose)
    px, py, pz = center[..., 0], center[..., 1], center[..., 2]
    with np.errstate(invalid="ignore"):
        u_abs = np.sqrt(px**2 + py**2 - _SHOULDER_OFFSET**2)
        k = (px**2 + py**2 + pz**2 - _SHOULDER_OFFSET**2 - _A2**2 - _RHO**2) / (2 * _A2)
        ratio = k / _RHO
        ratio = np.where(np.abs(ratio) <= 1.0 + 1e-12, np.clip(ratio, -1.0, 1.0), np.nan)
        elbow_angle = np.arcsin(ratio)
    # every branch at once: axes (shoulder, elbow, wrist) in front of the poses' own, so
    # branch 4 shoulder + 2 elbow + wrist; each element computed by the same operations
    u = np.stack([u_abs, -u_abs])[:, None]  # (2, 1, ...)
    q1 = np.arctan2(py, px) - np.arctan2(_SHOULDER_OFFSET, u)
    q3 = (np.stack([elbow_angle, np.pi - elbow_angle]) - _PHI)[None]  # (1, 2, ...)
    s3, c3 = np.sin(q3), np.cos(q3)
    x_arm = _A2 + _A3 * c3 + _D4 * s3
    y_arm = _A3 * s3 - _D4 * c3
    q2 = np.arctan2(-x_arm * pz - y_arm * u, x_arm * u - y_arm * pz)  # (2, 2, ...)
    q1, q3 = np.broadcast_to(q1, q2.shape), np.broadcast_to(q3, q2.shape)
    zero = np.zeros_like(q2)
    q_arm = np.stack([q1, q2, q3, zero, zero, zero], axis=-1)
    r03 = numpy_chain(link_transforms(q_arm), 3)[..., :3, :3]
    m = np.swapaxes(r03, -1, -2) @ pose[..., :3, :3] @ _ROT_X_MINUS_90
    sigma = np.array([1.0, -1.0]).reshape((2,) + (1,) * q2.ndim)
    branches = _wrist(q1, q2, q3, m, sigma)  # (2 wrist, 2 shoulder, 2 elbow, ..., 6)
    out = np.moveaxis(branches, (1, 2, 0), (-4, -3, -2)).reshape(pose.shape[:-2] + (N_BRANCHES, 6))
    out[np.any(np.isnan(out), axis=-1)] = np.nan
    return _wrap(out)


def _wrist(
    q1: FloatArray, q2: FloatArray, q3: FloatArray, m: FloatArray, sigma: FloatArray | float
) -> FloatArray:
    """Joints 4-6 from ``m = RotY(-q4) RotZ(q5) RotY(-q6)`` on the wrist branch ``sigma = +-1``
    (an array: every branch at once, broadcast in front of ``q1``'s shape)."""
    h = np.hypot(m[..., 0, 1], m[..., 2, 1])
    q5 = np.arctan2(sigma * h, m[..., 1, 1])
    regular = h > _SINGULAR
    minus_q4 = np.where(regular, np.arctan2(sigma * m[..., 2, 1], -sigma * m[..., 0, 1]), 0.0)
    cb = np.sign(m[..., 1, 1])
    minus_q6 = np.where(
        regular,
        np.arctan2(sigma * m[..., 1, 2], sigma * m[..., 1, 0]),
        np.arctan2(cb * m[..., 0, 2], cb * m[..., 0, 0]),
    )
    shape = np.broadcast_shapes(np.shape(q5), np.shape(q1))
    return np.stack([np.broadcast_to(v, shape) for v in (q1, q2, q3, -minus_q4, q5, -minus_q6)],
                    axis=-1)


def _wrap(q: FloatArray, reference: FloatArray | float = 0.0) -> FloatArray:
    """Angles shifted by multiples of 2 pi into ``[reference - pi, reference + pi)``."""
    return reference + np.mod(q - reference + np.pi, 2 * np.pi) - np.pi


def inverse_kinematics_nearest(pose: ArrayLike, q_ref: ArrayLike) -> FloatArray:
    """The inverse-kinematics solution nearest (Euclidean, in joint space) to ``q_ref``.

    Each branch's angles are first shifted by multiples of 2 pi to lie within pi of ``q_ref``.

    Args:
        pose: tool poses in the world frame, shape (..., 4, 4).
        q_ref: reference joint angles [rad], shape (..., 6) (broadcast against ``pose``).

    Returns:
        joint angles [rad], shape (..., 6); NaN where the pose is out of reach.
    """
    q_ref = np.asarray(q_ref, dtype=float)
    branches = _wrap(inverse_kinematics(pose), q_ref[..., None, :])
    distance = np.sum((branches - q_ref[..., None, :]) ** 2, axis=-1)
    distance = np.where(np.isnan(distance), np.inf, distance)
    best = np.argmin(distance, axis=-1)
    chosen = np.take_along_axis(branches, best[..., None, None], axis=-2)[..., 0, :]
    reachable = np.isfinite(np.take_along_axis(distance, best[..., None], axis=-1))
    return np.where(reachable, chosen, np.nan)
