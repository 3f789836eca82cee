"""Geometry of the strut-grabbing workspace (thesis Appendix A.1, Figs A.3 and A.5).

Homogeneous transforms in the notation of the thesis (``TRANS``, ``ROT``), the frames (A.3)-(A.6),
the strut and gripper dimensions, the gripper's position and orientation clearances, the camera
constants and the differential pose error of a grasp.

Frames (all 4x4 homogeneous, metres and radians): ``w`` world = PUMA frame 1 at the zero position
(z up), ``t`` table, ``s`` strut (origin at the middle top of the strut, X_s along the strut, Z_s
down), ``c`` camera (origin halfway between the two image-plane origins, Z_c down).

The rotation printed in (A.4)/(A.5), ``[0.45 0.89; 0.89 -0.45]``, is the 2-decimal rounding of
``cos(theta) = 1/sqrt(5)``, ``sin(theta) = 2/sqrt(5)``: with the strut length ``d = 0.2236 m =
sqrt(0.05)`` the strut's extremes lie exactly at (0.1, 0.2) and (0.2, 0.4) m on the table.  hgdl
uses the exact orthonormal rotation (the printed matrix is not orthonormal: 0.45^2 + 0.89^2 =
0.9946); it agrees with the printed one to the printed precision.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hgdl.plants.robot.kinematics import trans

__all__ = [
    "TRANS",
    "ROT",
    "invert",
    "STRUT_RADIUS",
    "STRUT_LENGTH",
    "GRIPPER_HEIGHT",
    "GRIPPER_WIDTH",
    "GRIPPER_OPENING",
    "POSITION_CLEARANCE",
    "ORIENTATION_CLEARANCE",
    "STRUT_ANGLE",
    "TABLE_IN_WORLD",
    "STRUT_IN_TABLE",
    "STRUT_IN_WORLD",
    "CAMERA_IN_WORLD",
    "CAMERA_IN_TABLE",
    "PIXELS",
    "PIXEL_WIDTH",
    "FOCAL_LENGTH",
    "BASELINE",
    "CAMERA_HEIGHT",
    "strut_in_table",
    "strut_extremes",
    "grasp_error",
    "small_rotation",
    "small_rotations",
]

FloatArray = NDArray[np.float64]

TRANS = trans


def ROT(axis: str, angle: float) -> FloatArray:  # noqa: N802 - the thesis's name
    """The homogeneous rotation ROT(axis, angle) about ``"x"``, ``"y"`` or ``"z"``, shape (4, 4)."""
    c, s = float(np.cos(angle)), float(np.sin(angle))
    rotations: dict[str, list[list[float]]] = {
        "x": [[1, 0, 0], [0, c, -s], [0, s, c]],
        "y": [[c, 0, s], [0, 1, 0], [-s, 0, c]],
        "z": [[c, -s, 0], [s, c, 0], [0, 0, 1]],
    }
    out = np.eye(4)
    out[:3, :3] = rotations[axis.lower()]
    return out


def invert(transform: ArrayLike) -> FloatArray:
    """Inverse of rigid homogeneous transforms, shape (..., 4, 4) -> (..., 4, 4)."""
    transform = np.asarray(transform, dtype=float)
    rotation_t = np.swapaxes(transform[..., :3, :3], -1, -2)
    out = np.zeros(transform.shape)
    out[..., :3, :3] = rotation_t
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", rotation_t, transform[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


# --- dimensions (Fig. A.3), metres ---------------------------------------------------------------
STRUT_RADIUS = 0.013  # r
STRUT_LENGTH = 0.2236  # d
GRIPPER_HEIGHT = 0.015  # h
GRIPPER_WIDTH = 0.015  # w (finger width, along the strut)
GRIPPER_OPENING = 0.030  # l (distance between the open fingers, across the strut)

# --- clearances (Fig. A.5) -----------------------------------------------------------------------
POSITION_CLEARANCE = GRIPPER_OPENING / 2 - STRUT_RADIUS
"""Delta Y_max = l/2 - r = 2 mm: lateral offset of the strut axis the open fingers tolerate [m]."""

_DIAGONAL = float(np.hypot(GRIPPER_OPENING, GRIPPER_WIDTH))  # b, b^2 = l^2 + w^2
ORIENTATION_CLEARANCE = float(
    np.arccos(2 * STRUT_RADIUS / _DIAGONAL) - np.arcsin(GRIPPER_WIDTH / _DIAGONAL)
)
"""Delta theta_z,max = acos(2r/b) - asin(w/b) = 12.6 deg: yaw the open fingers tolerate [rad]."""

# --- frames (A.3)-(A.6) --------------------------------------------------------------------------
STRUT_ANGLE = float(np.arctan2(2.0, 1.0))
"""theta: angle of the strut axis X_s with the table's X axis, 63.43 deg [rad]."""

TABLE_IN_WORLD = TRANS(0.3, -0.3, -0.46)
"""(A.3) T_t^w: the table top frame."""


def strut_in_table(x: float, y: float, theta: float) -> FloatArray:
    """T_s^t of a strut lying on the table: TRANS((x, y, 0.03)) ROT(X, pi) ROT(Z, -theta).

    The strut's top is 0.03 m above the table frame, as printed in (A.4) (the strut's bottom is
    then 4 mm above the table frame's origin; kept as printed).

    Args:
        x, y: strut origin on the table [m].
        theta: angle of X_s with the table's X axis [rad].
    """
    return TRANS(x, y, 0.03) @ ROT("x", np.pi) @ ROT("z", -theta)


STRUT_IN_TABLE = strut_in_table(0.15, 0.3, STRUT_ANGLE)
"""(A.4) T_s^t."""

STRUT_IN_WORLD = TABLE_IN_WORLD @ STRUT_IN_TABLE
"""(A.5) T_s^w = T_t^w T_s^t."""

CAMERA_IN_WORLD = np.array(
    [[1.0, 0.0, 0.0, 0.55], [0.0, -1.0, 0.0, -0.05], [0.0, 0.0, -1.0, 1.54], [0.0, 0.0, 0.0, 1.0]]
)
"""(A.6) T_c^w: the camera frame, Z_c down, 1.97 m above the strut top."""

CAMERA_IN_TABLE = invert(TABLE_IN_WORLD) @ CAMERA_IN_WORLD
"""T_c^t = (T_t^w)^-1 T_c^w, used in step 3 of e3."""

# --- camera (A.1)-(A.2) --------------------------------------------------------------------------
PIXELS = 512
PIXEL_WIDTH = 10e-6  # pw [m]
FOCAL_LENGTH = 0.016  # lambda [m]
BASELINE = 0.5  # B [m], along Y_c
CAMERA_HEIGHT = 2.0  # H, camera above the table top [m]


def strut_extremes(strut_pose: ArrayLike) -> FloatArray:
    """The two extremes of the strut's top edge, P_1 and P_2, in ``strut_pose``'s parent frame.

    ``P_1 = T (-d/2, 0, 0)`` and ``P_2 = T (+d/2, 0, 0)``, so that step 6 of e3,
    ``TRANS(P_1) ROT(X, pi) ROT(Z, -theta) TRANS((d/2, 0, 0))``, returns the strut origin.

    Args:
        strut_pose: strut pose(s), shape (..., 4, 4).

    Returns:
        shape (..., 2, 3) [m].
    """
    strut_pose = np.asarray(strut_pose, dtype=float)
    half = STRUT_LENGTH / 2
    local = np.array([[-half, 0.0, 0.0, 1.0], [half, 0.0, 0.0, 1.0]])
    return np.einsum("...ij,kj->...ki", strut_pose, local)[..., :3]


def grasp_error(tip: ArrayLike, strut: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Lateral and yaw error of a grasp: T = (T_tip^w)^-1 T_s^w (Appendix A, e2/e5 tests).

    With T's rotation read as the differential rotation ``[1 -dz dy; dz 1 -dx; -dy dx 1]``, the
    position error is ``P = (dx, dy, dz)``; the clearance tests use ``dy`` (across the strut, along
    the fingers' closing direction Y_tip) and the yaw ``delta_z``.  The yaw is computed exactly as
    ``atan2(T[1, 0], T[0, 0])`` and wrapped into ``(-pi/2, pi/2]`` (a cylinder grasped the other
    way round is the same grasp); for small errors it is the thesis's ``delta_z``.

    Args:
        tip: tool pose(s) in the world, shape (..., 4, 4).
        strut: true strut pose(s) in the world, shape (..., 4, 4).

    Returns:
        ``(dy, delta_z)``, each shape (...), metres and radians.
    """
    error = invert(tip) @ np.asarray(strut, dtype=float)
    yaw = np.arctan2(error[..., 1, 0], error[..., 0, 0])
    yaw = np.pi / 2 - np.mod(np.pi / 2 - yaw, np.pi)
    return error[..., 1, 3], yaw


def small_rotation(rotation_vector: ArrayLike) -> FloatArray:
    """The homogeneous rotation by a rotation vector ``phi`` (axis phi/|phi|, angle |phi|),
    Rodrigues' formula, exact for any angle, shape (3,) [rad] -> (4, 4)."""
    phi = np.asarray(rotation_vector, dtype=float)
    angle = float(np.linalg.norm(phi))
    out = np.eye(4)
    if angle == 0.0:
        return out
    k = phi / angle
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    out[:3, :3] += np.sin(angle) * cross + (1.0 - np.cos(angle)) * (cross @ cross)
    return out


def small_rotations(rotation_vectors: ArrayLike) -> FloatArray:
    """:func:`small_rotation` of each row of ``rotation_vectors`` (b, 3) [rad] -> (b, 4, 4), the
    same operations row by row (tested equal bit for bit).

    Rodrigues' formula ``I + sin|phi| [k]x + (1 - cos|phi|) [k]x^2``, k = phi/|phi| (the identity
    where phi = 0), with |phi| as ``numpy.linalg.norm`` computes it (the square root of the
    vector's dot product with itself), so a row's bits do not depend on the batch."""
    phi = np.asarray(rotation_vectors, dtype=float)
    angle = np.sqrt(np.array([row.dot(row) for row in phi]))
    out = np.broadcast_to(np.eye(4), (len(phi), 4, 4)).copy()
    turned = angle != 0.0
    if not turned.any():
        return out
    phi, angle = phi[turned], angle[turned]
    k = phi / angle[:, None]
    zero = np.zeros(len(k))
    cross = np.stack([np.stack([zero, -k[:, 2], k[:, 1]], -1),
                      np.stack([k[:, 2], zero, -k[:, 0]], -1),
                      np.stack([-k[:, 1], k[:, 0], zero], -1)], 1)
    out[turned, :3, :3] += (np.sin(angle)[:, None, None] * cross
                            + (1.0 - np.cos(angle))[:, None, None] * (cross @ cross))
    return out
