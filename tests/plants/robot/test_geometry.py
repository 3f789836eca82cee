"""Workspace geometry of case study 2 (Appendix A.1, Figs A.3 and A.5)."""

from __future__ import annotations

import numpy as np
import pytest

from hgdl.plants.robot import geometry as g

PRINTED_A5 = np.array(
    [[0.45, 0.89, 0, 0.45], [0.89, -0.45, 0, 0], [0, 0, -1, -0.43], [0, 0, 0, 1]]
)
PRINTED_A4 = np.array(
    [[0.45, 0.89, 0, 0.15], [0.89, -0.45, 0, 0.3], [0, 0, -1, 0.03], [0, 0, 0, 1]]
)


def test_position_clearance_is_2_mm() -> None:
    assert pytest.approx(0.002, abs=1e-12) == g.POSITION_CLEARANCE


def test_orientation_clearance_is_12_6_deg() -> None:
    assert np.degrees(g.ORIENTATION_CLEARANCE) == pytest.approx(12.6, abs=0.05)


def test_strut_pose_is_table_pose_times_strut_in_table() -> None:
    # (A.5) = (A.3) (A.4), and both agree with the printed 2-decimal matrices
    np.testing.assert_allclose(g.STRUT_IN_WORLD, g.TABLE_IN_WORLD @ g.STRUT_IN_TABLE)
    np.testing.assert_allclose(g.STRUT_IN_WORLD, PRINTED_A5, atol=0.006)
    np.testing.assert_allclose(g.STRUT_IN_TABLE, PRINTED_A4, atol=0.006)
    np.testing.assert_allclose(PRINTED_A4, np.linalg.inv(g.TABLE_IN_WORLD) @ PRINTED_A5)


def test_strut_extremes_lie_on_the_table_grid() -> None:
    np.testing.assert_allclose(
        g.strut_extremes(g.STRUT_IN_TABLE), [[0.1, 0.2, 0.03], [0.2, 0.4, 0.03]], atol=2e-5
    )


def test_camera_heights() -> None:
    camera = np.linalg.inv(g.CAMERA_IN_WORLD) @ g.STRUT_IN_WORLD
    assert camera[2, 3] == pytest.approx(1.97)  # camera to strut top
    assert g.CAMERA_IN_TABLE[2, 3] == pytest.approx(g.CAMERA_HEIGHT)


def test_minimum_camera_height_and_baseline() -> None:
    # (A.1): H >= S lambda / (512 pw) with S = 0.5 m; (A.2): |dZ| = H^2 |d delta| / (lambda B)
    assert pytest.approx(1.5625) == 0.5 * g.FOCAL_LENGTH / (g.PIXELS * g.PIXEL_WIDTH)
    baseline = g.CAMERA_HEIGHT**2 * g.PIXEL_WIDTH / (g.FOCAL_LENGTH * 0.005)
    assert baseline == pytest.approx(g.BASELINE)


def test_rot_and_invert() -> None:
    t = g.TRANS(0.1, -0.2, 0.3) @ g.ROT("z", 0.4) @ g.ROT("x", np.pi) @ g.ROT("y", -1.0)
    np.testing.assert_allclose(g.invert(t) @ t, np.eye(4), atol=1e-15)
    np.testing.assert_allclose(g.ROT("z", np.pi / 2)[:3, 0], [0, 1, 0], atol=1e-15)


def test_grasp_error_reads_lateral_offset_and_yaw() -> None:
    strut = g.STRUT_IN_WORLD
    tip = strut @ g.TRANS(0.01, -0.0015, 0.05) @ g.ROT("z", np.radians(5))
    dy, yaw = g.grasp_error(tip, strut)
    # T = tip^-1 strut: the strut origin seen from the tip
    expected = np.linalg.inv(tip) @ strut
    assert dy == pytest.approx(expected[1, 3])
    assert yaw == pytest.approx(np.radians(-5))
    # a strut is the same grasp turned by pi about its vertical axis
    _, yaw_turned = g.grasp_error(tip @ g.ROT("z", np.pi), strut)
    assert yaw_turned == pytest.approx(np.radians(-5))
