"""The accommodation loop gives every run the same numbers whatever batch it is simulated in."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from hgdl import native
from hgdl.plants.robot import accommodation
from hgdl.plants.robot import compliance as c
from hgdl.plants.robot import geometry as g


def test_a_run_alone_and_in_a_batch_agree_bit_for_bit() -> None:
    rng = np.random.default_rng(8)
    distance = np.array([0.1, 0.02, np.inf, 0.13, -0.01, np.nan])  # early, never, at once, NaN
    noise = rng.normal(0.0, 0.1, (len(distance), c.TIMEOUT_STEPS + 1))
    together = c.accommodate(30, 10, distance, noise)
    for i in range(len(distance)):
        alone = c.accommodate(30, 10, distance[i : i + 1], noise[i : i + 1])
        for name in ("position", "force", "sensed_force", "contact_step"):
            np.testing.assert_array_equal(getattr(alone, name)[0], getattr(together, name)[i])
    assert together.contact_step[2] == c.TIMEOUT_STEPS + 1  # never in contact: no force
    assert not together.force[2].any()
    # the strut above the start: contact at once, the force of the spring's compression
    assert together.contact_step[4] == 0
    assert together.force[4, 0] == pytest.approx(c.CONTACT_STIFFNESS * 0.01)
    assert np.isnan(together.force[5]).all()  # a NaN distance gives a NaN force, as before


def test_the_force_is_zero_until_contact() -> None:
    response = c.accommodate(50, 10, [0.1], np.zeros((1, c.TIMEOUT_STEPS + 1)))
    k = int(response.contact_step[0])
    assert 0 < k <= c.TIMEOUT_STEPS
    assert not response.force[0, :k].any()
    assert response.position[0, k] >= 0.1 > response.position[0, k - 1]


@pytest.mark.parametrize("damping, stiffness", [(50.0, 10.0), (30.0, 10.0), (30.0, 50.0)])
def test_run_by_run_loop_equals_the_vectorized_one_bit_for_bit(
    damping: float, stiffness: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Without the compiled loop, small batches run on Python floats, large ones vectorized:
    # the same operations in the same order, so the same numbers - including runs that never
    # touch, touch late, start in contact, and a NaN distance.
    rng = np.random.default_rng(7)
    distance = np.concatenate([rng.normal(0.1, 0.01, 9), [0.0, 0.5, -0.02, np.nan]])
    noise = rng.normal(0.0, 0.1, (len(distance), c.TIMEOUT_STEPS + 1))
    # The compiled loop performs them too (in C, without contraction).
    compiled = c.accommodate(damping, stiffness, distance, noise)
    monkeypatch.setattr(accommodation, "kernel", lambda: None)
    monkeypatch.setattr(c, "SCALAR_RUNS", 0)
    vectorized = c.accommodate(damping, stiffness, distance, noise)
    monkeypatch.setattr(c, "SCALAR_RUNS", len(distance))
    by_run = c.accommodate(damping, stiffness, distance, noise)
    for name in ("position", "force", "sensed_force", "contact_step"):
        np.testing.assert_array_equal(getattr(by_run, name), getattr(vectorized, name))
        np.testing.assert_array_equal(getattr(compiled, name), getattr(vectorized, name))
    assert np.isnan(by_run.force[-1]).any() and (by_run.contact_step[:-1] <= c.TIMEOUT_STEPS).any()


def test_the_compiled_loop_is_used_where_a_compiler_exists() -> None:
    assert accommodation.kernel() is not None  # gcc is part of this project's set-up


def test_without_a_compiler_the_python_loops_run_with_one_warning(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setattr(native, "_WARNED", set())
    accommodation.kernel.cache_clear()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            slow = c.accommodate(30, 10, [0.1, 0.09], np.zeros((2, c.TIMEOUT_STEPS + 1)))
            c.accommodate(30, 10, [0.1], np.zeros((1, c.TIMEOUT_STEPS + 1)))
        assert accommodation.kernel() is None
    finally:
        accommodation.kernel.cache_clear()
    assert sum("accommodation loop" in str(w.message) for w in caught) == 1
    fast = c.accommodate(30, 10, [0.1, 0.09], np.zeros((2, c.TIMEOUT_STEPS + 1)))
    np.testing.assert_array_equal(slow.position, fast.position)
    np.testing.assert_array_equal(slow.force, fast.force)


def test_joints_after_a_grasp_are_the_batch_inverse_kinematics() -> None:
    # The grasps leave world.q to be computed when read (StrutWorld.move_tool): it must be the
    # inverse-kinematics solution nearest the joints before the grasp, as for the whole batch.
    from hgdl.plants.robot.kinematics import inverse_kinematics_nearest
    from hgdl.plants.robot.sampling import fresh_batch

    batch = fresh_batch(range(5), 4, plan=False)
    before = []
    for world in batch.worlds:
        world.tip = g.TRANS(0, 0, 0.1) @ world.rough_estimate
        world.q = world.grasp_configuration.copy()
        before.append(world.q)
    c.grasp_with_compliance(batch, B=30, K=10, position_widening=0.2, orientation_widening=0.5)
    tips = np.stack([world.tip for world in batch.worlds])
    expected = inverse_kinematics_nearest(tips, np.stack(before))
    np.testing.assert_array_equal(np.stack([world.q for world in batch.worlds]), expected)
    assert not np.allclose(expected, np.stack(before))  # the grasp moved the arm
