"""Parallel pin-hole stereo and event e3, locate object (thesis Appendix A.3, eqs A.8-A.10).

Two cameras with parallel optical axes (Z_c, pointing down at the table), image frames aligned and
offset by the baseline ``B`` along Y_c; the camera frame's origin is halfway between them.  A point
``(X, Y, Z)`` of the camera frame images at::

    X^l = X^r = lambda X / Z,   Y^l = lambda (Y + B/2) / Z,   Y^r = lambda (Y - B/2) / Z

so the disparity is ``delta = Y^l - Y^r = lambda B / Z`` and (A.8)-(A.10) invert it exactly::

    X^c = B X^l / delta,   Y^c = B (Y^l + Y^r) / (2 delta),   Z^c = B lambda / delta.

(A.8) reads "X^{l or r}"; hgdl uses the left camera.  The thesis's images are 512 x 512 pixels,
but with B = 0.5 m and a 0.64 m field of view at the strut one extreme of the strut falls outside
the right image (|Y^r| = 324 pixels > 256); the simulation, like the thesis's, uses unbounded image
planes.

e3 (:func:`locate_object`) follows the thesis's procedure: the nominal image coordinates of the
strut's extremes (imaged from the cameras' true pose, the calibrated (A.6) rotated by the task's
registration error, :class:`~hgdl.plants.robot.world.StrutWorld`), plus pixel-resolution noise
U[-rho pw, rho pw] (the thesis's open loop rho = 1/2; its closed loop has none, hgdl's a residual
calibrated against Table 7.3), plus, in a fraction of the runs (spot noise), +-1 pixel on each
image coordinate independently with a calibrated probability (the spot's coverage); then
(A.8)-(A.10), the estimated pose (steps 3-7, with the calibrated (A.6)) written to the world
model's ``estimate``, and the output ``depth_disagreement = |Z_1^c - Z_2^c|`` [m] for the
specification (< 5 mm in the thesis).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot.geometry import (
    BASELINE,
    CAMERA_IN_TABLE,
    CAMERA_IN_WORLD,
    FOCAL_LENGTH,
    PIXEL_WIDTH,
    TABLE_IN_WORLD,
    invert,
    strut_extremes,
)
from hgdl.protocol import Batch, batched

__all__ = [
    "project",
    "triangulate",
    "nominal_image",
    "pose_from_extremes",
    "stereo_estimate",
    "image_noise",
    "locate_object",
    "N_IMAGE_COORDINATES",
]

FloatArray = NDArray[np.float64]

N_IMAGE_COORDINATES = 8
"""(X^l, Y^l, X^r, Y^r) for each of the two strut extremes."""

_WORLD_TO_CAMERA = invert(CAMERA_IN_WORLD)


def project(points: ArrayLike) -> FloatArray:
    """Image coordinates of camera-frame points in the left and right cameras.

    Args:
        points: shape (..., 3), camera frame [m], Z > 0.

    Returns:
        shape (..., 4): ``(X^l, Y^l, X^r, Y^r)`` on the image planes [m].
    """
    points = np.asarray(points, dtype=float)
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    x_image = FOCAL_LENGTH * x / z
    return np.stack(
        [
            x_image,
            FOCAL_LENGTH * (y + BASELINE / 2) / z,
            x_image,
            FOCAL_LENGTH * (y - BASELINE / 2) / z,
        ],
        axis=-1,
    )


def triangulate(image: ArrayLike) -> FloatArray:
    """Camera-frame points from stereo image coordinates, eqs. (A.8)-(A.10).

    Args:
        image: shape (..., 4), ``(X^l, Y^l, X^r, Y^r)`` [m].

    Returns:
        shape (..., 3), camera frame [m]; NaN where the disparity is not positive.
    """
    image = np.asarray(image, dtype=float)
    disparity = image[..., 1] - image[..., 3]  # delta_i = Y^l - Y^r
    disparity = np.where(disparity > 0, disparity, np.nan)
    return np.stack(
        [
            BASELINE * image[..., 0] / disparity,  # (A.8), left camera
            BASELINE * (image[..., 1] + image[..., 3]) / (2 * disparity),  # (A.9)
            BASELINE * FOCAL_LENGTH / disparity,  # (A.10)
        ],
        axis=-1,
    )


def nominal_image(strut_pose: ArrayLike, camera_pose: ArrayLike | None = None) -> FloatArray:
    """Noise-free image coordinates of the strut's two extremes.

    Args:
        strut_pose: true strut pose(s) T_s^w, shape (..., 4, 4).
        camera_pose: the cameras' true pose(s) T_c^w, shape (..., 4, 4); default the calibrated
            (A.6).

    Returns:
        shape (..., 2, 4) [m]: for P_1 and P_2, ``(X^l, Y^l, X^r, Y^r)``.
    """
    world_to_camera = _WORLD_TO_CAMERA if camera_pose is None else invert(camera_pose)
    extremes = strut_extremes(world_to_camera @ np.asarray(strut_pose, dtype=float))
    return project(extremes)


def pose_from_extremes(points_table: ArrayLike) -> FloatArray:
    """Steps 4-7 of e3: the strut pose in the world from its estimated extremes on the table.

    Step 4 levels the extremes (Z_1^t = Z_2^t = their mean); step 5 takes
    ``d = |P_2 - P_1|`` in the table plane and ``theta = arctan((Y_2 - Y_1)/(X_2 - X_1))``
    (computed with ``arctan2``, identical here since X_2 > X_1); step 6
    ``T_s^t = TRANS(P_1) ROT(X, pi) ROT(Z, -theta) TRANS((d/2, 0, 0))``; step 7
    ``T_s^w = T_t^w T_s^t``.

    Args:
        points_table: shape (b, 2, 3), P_1 and P_2 in the table frame [m].

    Returns:
        shape (b, 4, 4), the estimated strut poses T_s^w (NaN where the points are NaN).
    """
    points = np.asarray(points_table, dtype=float)
    z_mean = points[:, :, 2].mean(axis=1)
    dx = points[:, 1, 0] - points[:, 0, 0]
    dy = points[:, 1, 1] - points[:, 0, 1]
    length = np.hypot(dx, dy)
    theta = np.arctan2(dy, dx)
    c, s = np.cos(theta), np.sin(theta)
    # TRANS(P_1) ROT(X, pi) ROT(Z, -theta) TRANS((d/2, 0, 0)), written out for a batch:
    rotation = np.zeros((len(points), 3, 3))
    rotation[:, 0, 0], rotation[:, 0, 1] = c, s
    rotation[:, 1, 0], rotation[:, 1, 1] = s, -c
    rotation[:, 2, 2] = -1.0
    pose = np.zeros((len(points), 4, 4))
    pose[:, :3, :3] = rotation
    pose[:, 0, 3] = points[:, 0, 0] + c * length / 2
    pose[:, 1, 3] = points[:, 0, 1] + s * length / 2
    pose[:, 2, 3] = z_mean
    pose[:, 3, 3] = 1.0
    return TABLE_IN_WORLD @ pose


def stereo_estimate(image: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Steps 3-7 of e3 for a batch of (noisy) image coordinates.

    Args:
        image: shape (b, 2, 4), ``(X^l, Y^l, X^r, Y^r)`` of P_1 and P_2 [m].

    Returns:
        ``(depth_disagreement, estimate)``: |Z_1^c - Z_2^c| [m], shape (b,), and the estimated
        strut poses T_s^w, shape (b, 4, 4).
    """
    points_camera = triangulate(image)  # (b, 2, 3), step 3
    depth_disagreement = np.abs(points_camera[:, 0, 2] - points_camera[:, 1, 2])
    homogeneous = np.concatenate([points_camera, np.ones(points_camera.shape[:-1] + (1,))], -1)
    points_table = np.einsum("ij,bkj->bki", CAMERA_IN_TABLE, homogeneous)[..., :3]
    return depth_disagreement, pose_from_extremes(points_table)


def image_noise(
    rng: np.random.Generator,
    *,
    resolution_error: float,
    spot_fraction: float,
    spot_coverage: float,
) -> FloatArray:
    """Steps 1-2 of e3: the image-coordinate errors of one run, shape (2, 4) [m].

    Pixel resolution: U[-rho pw, rho pw] on every coordinate, rho = ``resolution_error`` (the
    thesis's open loop: rho = 1/2).  Spot noise: with probability ``spot_fraction`` the run has
    spot noise, and then each coordinate independently, with probability ``spot_coverage``, is
    moved by +-1 pixel (each sign with probability 1/2).  The same number of variates is drawn in
    every run, so a run's stream does not depend on the outcome.
    """
    resolution = rng.uniform(-PIXEL_WIDTH, PIXEL_WIDTH, N_IMAGE_COORDINATES) * resolution_error
    spot = float(rng.random() < spot_fraction)
    hit = rng.random(N_IMAGE_COORDINATES) < spot_coverage
    signs = 2.0 * rng.integers(0, 2, N_IMAGE_COORDINATES) - 1.0
    noise = resolution + spot * PIXEL_WIDTH * signs * hit
    return np.asarray(noise, dtype=np.float64).reshape(2, 4)


#: the raw 64-bit PCG64 outputs of :func:`image_noise`'s doubles: 8 uniforms, then 1 + 8
_RAW_PER_RUN = 2 * N_IMAGE_COORDINATES + 1
_DOUBLE = 1.0 / 9007199254740992.0  # 2^-53: numpy's next_double, (raw >> 11) 2^-53


def image_noises(
    rngs: Sequence[np.random.Generator],
    *,
    resolution_error: float,
    spot_fractions: ArrayLike,
    spot_coverage: float,
) -> FloatArray:
    """:func:`image_noise` of a batch of runs, shape (b, 2, 4): each run's variates from its
    own generator, the arithmetic over the batch at once.

    A run's 17 doubles are its PCG64's next 17 raw outputs (one ``random_raw`` call) made
    doubles as numpy's ``Generator.random`` makes them, ``(raw >> 11) 2^-53``, and
    ``uniform(low, high)`` is numpy's ``low + (high - low) double``; the signs are drawn by
    ``integers`` as there.  So each run's noise has the bits of ``image_noise(rng, ...)`` and
    leaves its generator in the same state (tested).  A generator that is not a PCG64 goes
    through :func:`image_noise`.
    """
    fractions = np.asarray(spot_fractions, dtype=float)
    b, n = len(rngs), N_IMAGE_COORDINATES
    noise = np.empty((b, n))
    plain = np.array([type(rng.bit_generator) is np.random.PCG64 for rng in rngs], dtype=bool)
    rows = np.flatnonzero(plain)
    if len(rows):
        raw = np.empty((len(rows), _RAW_PER_RUN), dtype=np.uint64)
        draws = np.empty((len(rows), n), dtype=np.int64)
        for k, i in enumerate(rows.tolist()):
            raw[k] = rngs[i].bit_generator.random_raw(_RAW_PER_RUN)
            draws[k] = rngs[i].integers(0, 2, n)
        doubles = (raw >> np.uint64(11)) * _DOUBLE
        low, high = -PIXEL_WIDTH, PIXEL_WIDTH
        resolution = (low + (high - low) * doubles[:, :n]) * resolution_error
        spot = (doubles[:, n] < fractions[rows]).astype(float)
        hit = doubles[:, n + 1 :] < spot_coverage
        signs = 2.0 * draws - 1.0
        noise[rows] = resolution + (spot * PIXEL_WIDTH)[:, None] * signs * hit
    for i in np.flatnonzero(~plain).tolist():
        noise[i] = image_noise(rngs[i], resolution_error=resolution_error,
                               spot_fraction=float(fractions[i]),
                               spot_coverage=spot_coverage).reshape(-1)
    return noise.reshape(b, 2, 4)


def _fraction(name: str, value: float, top: float = 1.0) -> float:
    if not 0.0 <= value <= top:
        raise HgdlRuntimeError(f"locate_object: {name} must be in [0, {top:g}], got {value}")
    return float(value)


@batched
def locate_object(
    batch: Batch,
    *,
    resolution_error: float,
    spot_noise_on: float,
    spot_noise_off: float,
    spot_coverage: float,
) -> Mapping[str, FloatArray]:
    """e3, locate object by stereo vision (a31: open loop, a32: closed loop), Appendix A.3.

    Reads each run's true strut pose, the cameras' true pose ``camera_pose`` (the calibrated
    (A.6) rotated by the task's registration error) and the lights; the images are formed from
    the true camera pose, the estimate is computed with the calibrated one (steps 3 and 7 use
    T_c^t and T_t^w as printed).  Writes the stereo estimate to the world model's ``estimate``
    (T_tip,final) whether or not the specification is met (steps 4-7 follow the check in the
    thesis).

    Args:
        batch: the runs that chose this algorithm; each world is a
            :class:`~hgdl.plants.robot.world.StrutWorld`.
        resolution_error: half-width of the uniform pixel-resolution error, in pixels, in [0, 1]
            (open loop a31: 1/2, the thesis's U[-pw/2, pw/2]; closed loop a32: the residual
            calibrated against Table 7.3, docs/robot.md - the thesis has none).
        spot_noise_on: fraction of runs with spot noise when the lights are on (a31 0.20, a32 0.05).
        spot_noise_off: the same with the lights off (a31 0.40, a32 0.30).
        spot_coverage: in a spot-noise run, the probability that a given image coordinate is
            moved by +-1 pixel, in [0, 1] (calibrated, docs/robot.md).

    Returns:
        ``{"depth_disagreement": |Z_1^c - Z_2^c|}`` [m], shape (len(batch),).
    """
    fractions = {
        "on": _fraction("spot_noise_on", spot_noise_on),
        "off": _fraction("spot_noise_off", spot_noise_off),
    }
    resolution = _fraction("resolution_error", resolution_error)
    coverage = _fraction("spot_coverage", spot_coverage)
    worlds = batch.worlds
    noise = image_noises(batch.rngs, resolution_error=resolution,
                         spot_fractions=[fractions[world.lights] for world in worlds],
                         spot_coverage=coverage)
    true_poses = np.stack([world.true_pose for world in worlds])
    camera_poses = np.stack([world.camera_pose for world in worlds])
    depth_disagreement, estimates = stereo_estimate(nominal_image(true_poses, camera_poses) + noise)
    for world, estimate in zip(worlds, estimates, strict=True):
        world.estimate = estimate
    return {"depth_disagreement": depth_disagreement}
