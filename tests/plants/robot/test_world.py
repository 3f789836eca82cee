"""The strut world model shared by the robot events."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot import geometry as g
from hgdl.plants.robot.kinematics import forward_kinematics
from hgdl.plants.robot.world import StrutWorld


def test_grasp_configuration_puts_the_tool_on_the_strut() -> None:
    world = StrutWorld()
    np.testing.assert_allclose(forward_kinematics(world.grasp_configuration), g.STRUT_IN_WORLD,
                               atol=1e-12)


def test_begin_task_resets_and_draws_the_rough_estimate() -> None:
    world = StrutWorld(rough_joint_noise=0.003)
    world.plan, world.q = object(), np.ones(6)
    world.begin_task({"lights": "off"}, np.random.default_rng(1))
    assert world.lights == "off" and world.plan is None
    np.testing.assert_array_equal(world.q, np.zeros(6))
    np.testing.assert_allclose(world.tip, forward_kinematics(np.zeros(6)))
    np.testing.assert_array_equal(world.estimate, world.rough_estimate)
    assert world.estimate is not world.rough_estimate
    reference = np.random.default_rng(1)
    noise = reference.normal(0.0, 1.0, 6) * 0.003
    np.testing.assert_allclose(world.rough_estimate,
                               forward_kinematics(world.grasp_configuration + noise))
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


def test_rough_estimate_spread_scales_with_the_joint_noise() -> None:
    rng = np.random.default_rng(2)
    spreads = []
    for sigma in (0.001, 0.004):
        world = StrutWorld(rough_joint_noise=sigma)
        errors = []
        for _ in range(300):
            world.begin_task({"lights": "on"}, rng)
            errors.append(world.rough_estimate[:3, 3] - world.true_pose[:3, 3])
        spreads.append(np.std(errors))
    # linear in sigma for small noise: four times the noise, about four times the spread
    assert spreads[1] / spreads[0] == pytest.approx(4.0, rel=0.15)


def test_zero_noise_gives_the_true_pose() -> None:
    world = StrutWorld(rough_joint_noise=0.0)
    world.begin_task({"lights": "on"}, np.random.default_rng(0))
    np.testing.assert_allclose(world.estimate, world.true_pose, atol=1e-12)


def test_bad_parameters_and_states() -> None:
    with pytest.raises(HgdlRuntimeError):
        StrutWorld(rough_joint_noise=-1.0)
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
