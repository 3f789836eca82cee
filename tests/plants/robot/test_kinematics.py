"""PUMA 560 forward and closed-form inverse kinematics (hgdl.plants.robot.kinematics)."""

from __future__ import annotations

import numpy as np
import pytest

from hgdl.plants.robot import puma
from hgdl.plants.robot.kinematics import (
    N_BRANCHES,
    forward_kinematics,
    inverse_kinematics,
    inverse_kinematics_nearest,
    link_transforms,
    trans,
    wrist_center,
)


def test_zero_position_by_hand() -> None:
    # q = 0: upper arm along x (a_2), elbow offset a_3, forearm up (d_4), shoulder offset
    # d_2 + d_3 along y; frames 0 and 6 are parallel, the tool sits TOOL_OFFSET above the wrist.
    pose = forward_kinematics(np.zeros(6))
    expected = np.eye(4)
    expected[:3, 3] = (0.4318 - 0.0203, 0.2435 - 0.0934, 0.4331 + puma.TOOL_OFFSET)
    np.testing.assert_allclose(pose, expected, atol=1e-15)


def test_ready_position_arm_upright() -> None:
    # q = (0, -90, 90, 0, 0, 0) deg: upper arm and forearm point up; the elbow offset
    # a_3 = -0.0203 m lies along x_3 = x_world.
    pose = forward_kinematics(puma.READY, tool=False)
    np.testing.assert_allclose(pose[:3, 3], (-0.0203, 0.1501, 0.4318 + 0.4331), atol=1e-12)


def test_link_transform_is_modified_dh() -> None:
    # RotX(alpha) TransX(a) RotZ(q) TransZ(d) written out for link 4 at q4 = 0.3.
    q = np.array([0.0, 0.0, 0.0, 0.3, 0.0, 0.0])
    c, s = np.cos(0.3), np.sin(0.3)
    expected = np.array([[c, -s, 0, -0.0203], [0, 0, -1, -0.4331], [s, c, 0, 0], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(link_transforms(q)[3], expected, atol=1e-15)


def test_forward_kinematics_is_vectorized() -> None:
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, (3, 5, 6))
    poses = forward_kinematics(q)
    assert poses.shape == (3, 5, 4, 4)
    np.testing.assert_allclose(poses[2, 4], forward_kinematics(q[2, 4]), atol=1e-15)


def test_round_trip_on_every_branch() -> None:
    rng = np.random.default_rng(560)
    q = rng.uniform(-np.pi, np.pi, (2000, 6))
    poses = forward_kinematics(q)
    branches = inverse_kinematics(poses)
    assert branches.shape == (2000, N_BRANCHES, 6)
    assert np.all(np.isfinite(branches))  # a pose reached by some q has all eight branches
    residual = forward_kinematics(branches) - poses[:, None]
    assert np.max(np.abs(residual)) < 1e-10
    # the eight branches are distinct solutions (away from singular configurations)
    gaps = [
        np.min(np.abs(branches[:, i] - branches[:, j]).max(axis=-1))
        for i in range(N_BRANCHES)
        for j in range(i)
    ]
    assert min(gaps) > 0.0


def test_nearest_branch_recovers_the_joints() -> None:
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, (500, 6))
    recovered = inverse_kinematics_nearest(forward_kinematics(q), q)
    # joints differ from the originals only near wrist singularities (q5 ~ 0)
    regular = np.abs(np.sin(q[:, 4])) > 1e-3
    np.testing.assert_allclose(recovered[regular], q[regular], atol=1e-8)


def test_nearest_branch_is_shifted_next_to_the_reference() -> None:
    q = np.array([0.1, -0.2, 0.3, 3.0, 0.5, -3.0])
    q_ref = q + np.array([0, 0, 0, 0.3, 0, -0.3])
    q_ref[3] -= 2 * np.pi  # the same wrist pose, one turn away
    recovered = inverse_kinematics_nearest(forward_kinematics(q), q_ref)
    assert np.all(np.abs(recovered - q_ref) <= np.pi)
    np.testing.assert_allclose(forward_kinematics(recovered), forward_kinematics(q), atol=1e-12)


def test_unreachable_pose_gives_nan() -> None:
    far = trans(2.0, 0.0, 0.0)  # 2 m away, the arm reaches about 0.86 m
    assert np.all(np.isnan(inverse_kinematics(far)))
    assert np.all(np.isnan(inverse_kinematics_nearest(far, np.zeros(6))))


def test_wrist_singularity_is_handled() -> None:
    q = np.array([0.2, -0.4, 0.9, 0.0, 0.0, 0.7])  # q5 = 0: q4 and q6 not separable
    branches = inverse_kinematics(forward_kinematics(q))
    finite = branches[np.all(np.isfinite(branches), axis=-1)]
    assert len(finite) == N_BRANCHES
    np.testing.assert_allclose(
        forward_kinematics(finite), np.broadcast_to(forward_kinematics(q), (8, 4, 4)), atol=1e-10
    )


def test_wrist_center_is_tool_offset_behind_the_tip() -> None:
    q = np.array([0.3, -1.0, 0.5, 0.2, 1.1, -0.4])
    np.testing.assert_allclose(
        wrist_center(forward_kinematics(q)), forward_kinematics(q, tool=False)[:3, 3], atol=1e-15
    )


@pytest.mark.parametrize("shape", [(), (4,)])
def test_inverse_kinematics_shapes(shape: tuple[int, ...]) -> None:
    poses = np.broadcast_to(forward_kinematics(np.full(6, 0.4)), shape + (4, 4))
    assert inverse_kinematics(poses).shape == shape + (8, 6)
    assert inverse_kinematics_nearest(poses, np.zeros(shape + (6,))).shape == shape + (6,)
