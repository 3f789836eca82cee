"""The strut world model shared by the robot events."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot import geometry as g
from hgdl.plants.robot.kinematics import forward_kinematics
from hgdl.plants.robot.world import StrutWorld, rough_estimate


def test_grasp_configuration_puts_the_tool_on_the_strut() -> None:
    world = StrutWorld()
    np.testing.assert_allclose(forward_kinematics(world.grasp_configuration), g.STRUT_IN_WORLD,
                               atol=1e-12)


def test_begin_task_resets_and_draws_the_rough_estimate() -> None:
    world = StrutWorld(placement_error=0.01)
    world.plan, world.q = object(), np.ones(6)
    world.begin_task({"lights": "off"}, np.random.default_rng(1))
    assert world.lights == "off" and world.plan is None
    np.testing.assert_array_equal(world.q, np.zeros(6))
    np.testing.assert_allclose(world.tip, forward_kinematics(np.zeros(6)))
    np.testing.assert_array_equal(world.estimate, world.rough_estimate)
    assert world.estimate is not world.rough_estimate
    reference = np.random.default_rng(1)
    placement = reference.normal(0.0, 1.0, (2, 2)) * 0.01
    np.testing.assert_allclose(world.rough_estimate, rough_estimate(placement))
    # then three variates for the cameras' registration error, a rotation about the camera origin
    registration = reference.normal(0.0, 1.0, 3) * world.camera_registration_error
    np.testing.assert_allclose(world.camera_pose,
                               g.CAMERA_IN_WORLD @ g.small_rotation(registration), atol=1e-15)
    np.testing.assert_allclose(world.camera_pose[:3, 3], g.CAMERA_IN_WORLD[:3, 3], atol=1e-15)


def test_small_rotation_is_rodrigues() -> None:
    np.testing.assert_allclose(g.small_rotation([0.0, 0.0, 0.3]), g.ROT("z", 0.3), atol=1e-15)
    np.testing.assert_allclose(g.small_rotation([-0.2, 0.0, 0.0]), g.ROT("x", -0.2), atol=1e-15)
    np.testing.assert_array_equal(g.small_rotation(np.zeros(3)), np.eye(4))
    rotation = g.small_rotation([0.1, -0.2, 0.3])[:3, :3]
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-15)
    assert np.arccos((np.trace(rotation) - 1) / 2) == pytest.approx(np.sqrt(0.14))


def test_camera_pose_is_calibrated_until_the_first_task_and_without_registration_error() -> None:
    assert np.array_equal(StrutWorld().camera_pose, g.CAMERA_IN_WORLD)
    world = StrutWorld(camera_registration_error=0.0)
    world.begin_task({"lights": "on"}, np.random.default_rng(4))
    np.testing.assert_array_equal(world.camera_pose, g.CAMERA_IN_WORLD)


def test_rough_estimate_is_the_nominal_place_of_the_end_points() -> None:
    # The nominal pose's end-points are the true ones moved by the placement errors, on the table
    # top: height, roll and pitch exact; the origin moves by the mean of the two errors and the
    # yaw by the difference across the strut over its length (first order).
    placement = np.array([[0.004, -0.002], [-0.001, 0.003]])
    nominal = rough_estimate(placement)
    table = np.linalg.inv(g.TABLE_IN_WORLD)
    moved = g.strut_extremes(table @ nominal)
    expected = g.strut_extremes(g.STRUT_IN_TABLE)
    expected[:, :2] += placement
    # the rebuilt strut keeps the length d, so each end moves along the axis by half the change
    axis = (expected[1] - expected[0]) / np.linalg.norm(expected[1] - expected[0])
    np.testing.assert_allclose(moved.mean(axis=0), expected.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(np.cross(moved[1] - moved[0], axis), 0.0, atol=1e-12)
    np.testing.assert_allclose(nominal[2, 3], g.STRUT_IN_WORLD[2, 3], atol=1e-15)
    np.testing.assert_allclose(nominal[:3, 2], g.STRUT_IN_WORLD[:3, 2], atol=1e-15)  # Z_s down
    small = placement / 10  # first order: errors of a few tenths of a millimetre
    dy, yaw = g.grasp_error(rough_estimate(small)[None], g.STRUT_IN_WORLD)
    across = g.STRUT_IN_TABLE[:2, 1]  # Y_s in the table plane
    assert abs(dy[0]) == pytest.approx(abs(float(small.mean(axis=0) @ across)), rel=1e-2)
    assert abs(yaw[0]) == pytest.approx(
        abs(float((small[1] - small[0]) @ across)) / g.STRUT_LENGTH, rel=1e-2)


def test_rough_estimate_spread_follows_the_placement_error() -> None:
    # sigma per axis per end-point: the centre moves by sigma / sqrt 2 per axis, the yaw by
    # sqrt(2) sigma / d; sample standard deviations of n values have relative standard error
    # 1 / sqrt(2 n) - checked within 4 of them
    sigma, n = 0.01, 2000
    world = StrutWorld(placement_error=sigma, camera_registration_error=0.0)
    rng = np.random.default_rng(2)
    offsets, yaws = [], []
    for _ in range(n):
        world.begin_task({"lights": "on"}, rng)
        relative = np.linalg.inv(world.true_pose) @ world.rough_estimate
        offsets.append(relative[:3, 3])
        yaws.append(np.arctan2(relative[1, 0], relative[0, 0]))
    tolerance = 4 / np.sqrt(2 * n)
    spread = np.std(offsets, axis=0)
    assert spread[0] == pytest.approx(sigma / np.sqrt(2), rel=tolerance)
    assert spread[1] == pytest.approx(sigma / np.sqrt(2), rel=tolerance)
    assert spread[2] < 1e-12
    assert np.std(yaws) == pytest.approx(np.sqrt(2) * sigma / g.STRUT_LENGTH, rel=tolerance + 0.01)


def test_zero_noise_gives_the_true_pose() -> None:
    world = StrutWorld(placement_error=0.0)
    world.begin_task({"lights": "on"}, np.random.default_rng(0))
    np.testing.assert_allclose(world.estimate, world.true_pose, atol=1e-12)


def test_bad_parameters_and_states() -> None:
    with pytest.raises(HgdlRuntimeError):
        StrutWorld(placement_error=-1.0)
    with pytest.raises(HgdlRuntimeError):
        StrutWorld(camera_registration_error=float("nan"))
    with pytest.raises(TypeError):
        StrutWorld(rough_pose_nois=0.1)  # type: ignore[call-arg]
    with pytest.raises(HgdlRuntimeError, match="lights"):
        StrutWorld().begin_task({"lights": "dim"}, np.random.default_rng(0))


def test_package_import_does_not_import_control_or_casadi() -> None:
    code = (
        "import sys, hgdl.plants.robot as r; r.StrutWorld; r.locate_object; r.grasp_hard; "
        "print('control' in sys.modules or 'casadi' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_batched_reset_gives_each_run_its_own_reset_bit_for_bit() -> None:
    # StrutWorld.begin_tasks (the runtime's batched hook) draws each run's seven variates in
    # one call and computes the poses of all runs together: every run's poses and generator
    # state after 5 resets must be those of begin_task run by run.
    from hgdl.protocol import Batch

    n = 9
    states = tuple({"lights": "on" if i % 3 else "off"} for i in range(n))
    worlds_one = [StrutWorld(placement_error=0.01 * (1 + i % 2)) for i in range(n)]
    worlds_all = [StrutWorld(placement_error=0.01 * (1 + i % 2)) for i in range(n)]
    worlds_one[4].camera_registration_error = worlds_all[4].camera_registration_error = 0.0
    rngs_one = [np.random.default_rng([3, i]) for i in range(n)]
    rngs_all = [np.random.default_rng([3, i]) for i in range(n)]
    for iteration in range(5):
        for world, state, rng in zip(worlds_one, states, rngs_one, strict=True):
            world.begin_task(state, rng)
        StrutWorld.begin_tasks(Batch(np.arange(n), iteration, tuple(worlds_all),
                                     tuple(rngs_all), states))
        for one, every in zip(worlds_one, worlds_all, strict=True):
            assert one.lights == every.lights and every.plan is None
            for name in ("rough_estimate", "estimate", "camera_pose", "tip", "q"):
                np.testing.assert_array_equal(getattr(every, name), getattr(one, name))
            assert every.estimate is not every.rough_estimate
    assert [r.random() for r in rngs_one] == [r.random() for r in rngs_all]
    with pytest.raises(HgdlRuntimeError, match="lights"):
        StrutWorld.begin_tasks(Batch(np.arange(1), 0, (worlds_all[0],), (rngs_all[0],),
                                     ({"lights": "dim"},)))


def test_small_rotations_are_each_rows_small_rotation() -> None:
    phi = np.random.default_rng(8).normal(0.0, 1e-3, (50, 3))
    phi[3] = 0.0
    expected = np.array([g.small_rotation(p) for p in phi])
    np.testing.assert_array_equal(g.small_rotations(phi), expected)
