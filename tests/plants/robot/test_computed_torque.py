"""e1 / a11, a12: computed-torque moves of the full PUMA 560 (hgdl.plants.robot.computed_torque)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hgdl import native
from hgdl.errors import HgdlRuntimeError
from hgdl.plants.robot import computed_torque as ct
from hgdl.plants.robot import puma
from hgdl.plants.robot.kinematics import forward_kinematics
from hgdl.plants.robot.sampling import fresh_batch
from hgdl.plants.robot.trajectory import JointTrajectory
from hgdl.protocol import Batch

A32 = {"resolution_error": 0.46, "spot_noise_on": 0.05, "spot_noise_off": 0.30,
       "spot_coverage": 0.4}


def _batch(indices: range | list[int], seed: int = 11, stereo: bool = False) -> Batch:
    """Fresh task runs after e4; sample i always uses the generator default_rng([seed, i])."""
    return fresh_batch(indices, seed, stereo=A32 if stereo else None)


def test_same_seeds_same_outputs_whatever_the_batch_split() -> None:
    whole = ct.computed_torque(_batch(range(7)), kp=100, kv=10)["final_error"]
    parts = np.concatenate(
        [
            ct.computed_torque(_batch(part), kp=100, kv=10)["final_error"]
            for part in ([0, 1], [2], [3, 4, 5, 6])
        ]
    )
    np.testing.assert_array_equal(parts, whole)
    assert np.all(np.isfinite(whole))


def test_outputs_and_world_update() -> None:
    batch = _batch(range(3))
    error = ct.computed_torque(batch, kp=100, kv=8)["final_error"]
    assert error.shape == (3,)
    for world, e in zip(batch.worlds, error, strict=True):
        np.testing.assert_allclose(world.tip, forward_kinematics(world.q), atol=0)
        assert e == pytest.approx(np.linalg.norm(world.tip[:3, 3] - world.plan.goal_pose[:3, 3]))
        # the move ends near the goal: within a few mm, far from the start (about 1 m away)
        assert e < 5e-3


def test_without_noise_the_arm_settles_on_the_goal() -> None:
    # PD + exact gravity compensation at the true position: zero steady-state error.
    batch = _batch(range(1))
    error = ct.computed_torque(batch, kp=100, kv=10, noise_variance=0.0, settle_time=2.0)
    assert error["final_error"][0] < 1e-6
    np.testing.assert_allclose(batch.worlds[0].q, batch.worlds[0].plan.q_goal, atol=1e-5)


def _numpy_reference(plan: JointTrajectory, noise: np.ndarray, kp: float, kv: float) -> np.ndarray:
    """The same control law and RK4 plant, written as a plain numpy loop."""
    ts = ct.CONTROL_PERIOD
    m0 = np.diag(puma.mass_matrix(plan.q_start))
    n = len(noise) - 1
    q_d, qd_d, qdd_d = plan.sample(np.arange(n) * ts)
    q, qd, y_prev = plan.q_start.copy(), np.zeros(6), plan.q_start + noise[0]
    for k in range(n):
        y = q + noise[k + 1]
        tau = m0 * (qdd_d[k] + kv * (qd_d[k] - (y - y_prev) / ts) + kp * (q_d[k] - y))
        tau = tau + puma.gravity_torque(y)

        def rate(a: np.ndarray, b: np.ndarray, tau: np.ndarray = tau) -> tuple:
            return b, puma.forward_dynamics(a, b, tau)

        k1 = rate(q, qd)
        k2 = rate(q + ts / 2 * k1[0], qd + ts / 2 * k1[1])
        k3 = rate(q + ts / 2 * k2[0], qd + ts / 2 * k2[1])
        k4 = rate(q + ts * k3[0], qd + ts * k3[1])
        q, qd = (
            q + ts / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            qd + ts / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
        )
        y_prev = y
    return q


def test_compiled_simulation_matches_a_numpy_loop() -> None:
    q_goal = np.array([0.2, -0.3, 0.25, 0.1, 0.4, -0.2])
    plan = JointTrajectory(np.zeros(6), q_goal, 0.15, forward_kinematics(q_goal))
    n = math.ceil(0.15 / ct.CONTROL_PERIOD) + 60  # crosses a chunk boundary
    noise = np.random.default_rng(3).normal(0, math.sqrt(ct.NOISE_VARIANCE), (n + 1, 6))
    reference = plan.sample(np.arange(n) * ct.CONTROL_PERIOD)
    simulated = ct.simulate_moves(plan.q_start[None], [reference], [noise], kp=100, kv=10)
    np.testing.assert_allclose(simulated[0], _numpy_reference(plan, noise, 100, 10), atol=1e-10)


def test_run_without_plan_gives_nan_and_keeps_the_world() -> None:
    batch = _batch(range(2))
    batch.worlds[0].plan = None
    error = ct.computed_torque(batch, kp=100, kv=10)["final_error"]
    assert np.isnan(error[0]) and np.isfinite(error[1])
    np.testing.assert_array_equal(batch.worlds[0].q, np.zeros(6))


def test_bad_parameters_are_rejected() -> None:
    batch = _batch(range(1))
    with pytest.raises(HgdlRuntimeError, match="kv"):
        ct.computed_torque(batch, kp=100, kv=-1)
    with pytest.raises(HgdlRuntimeError, match="non-negative"):
        ct.computed_torque(batch, kp=100, kv=8, settle_time=-0.1)
    with pytest.raises(TypeError):
        ct.computed_torque(batch, kp=100, kv=8, settle=0.1)  # type: ignore[call-arg]


def test_calibrated_reliabilities_near_table_7_3() -> None:
    # 400 executions per algorithm in the optimal task's context (a32 stereo, a41 plan); the
    # e1 specification final_error^2 < 1e-6 m^2.  Tolerance: 4 standard errors of a Bernoulli
    # mean around Table 7.3's 0.77 (a11) and 0.90 (a12); a12 must beat a11.
    n = 400
    rates = {}
    for name, kv, target in (("a11", 10.0, 0.77), ("a12", 8.0, 0.90)):
        errors = ct.computed_torque(_batch(range(n), seed=5, stereo=True), kp=100, kv=kv)
        rates[name] = float(np.mean(errors["final_error"] ** 2 < 1e-6))
        assert abs(rates[name] - target) < 4 * math.sqrt(target * (1 - target) / n), rates
    assert rates["a12"] > rates["a11"]


@pytest.fixture
def interpreted(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setattr(native, "_WARNED", set())
    ct.simulator.cache_clear()
    ct.moves_kernel.cache_clear()
    yield
    ct.simulator.cache_clear()
    ct.moves_kernel.cache_clear()


def test_interpreted_fallback_agrees_with_compiled(interpreted: None) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        slow = ct.computed_torque(_batch(range(2)), kp=100, kv=10)["final_error"]
        ct.computed_torque(_batch(range(2)), kp=100, kv=10)
    assert sum("interpreted" in str(w.message) for w in caught) == 1
    assert ct.moves_kernel() is None
    ct.simulator.cache_clear()
    ct.moves_kernel.cache_clear()
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("CC", "gcc")
        fast = ct.computed_torque(_batch(range(2)), kp=100, kv=10)["final_error"]
    np.testing.assert_allclose(slow, fast, rtol=0, atol=TRIG_DRIFT)


def test_moves_of_different_lengths_share_a_call() -> None:
    def shortened(indices: list[int]) -> Batch:
        b = _batch(indices)
        for i, world in zip(indices, b.worlds, strict=True):
            if i == 2:
                plan = world.plan
                world.plan = JointTrajectory(plan.q_start, plan.q_goal, 0.3, plan.goal_pose)
        return b

    together = ct.computed_torque(shortened([0, 1, 2, 3, 4]), kp=100, kv=8)["final_error"]
    alone = ct.computed_torque(shortened([2]), kp=100, kv=8)["final_error"]
    assert together[2] == alone[0]
    assert together[2] > together[[0, 1, 3, 4]].max()  # a 0.3 s move of about 1 m lags badly


#: Bound on the kernel's difference from CasADi's chunk (libm's sin and cos): the kernel's
#: lane_trig is within one ulp (2.2e-16 relative) of libm, 25 sine-cosine pairs per sample over
#: at most ~700 samples of a contracting closed loop add at most ~25 * 700 * 2.2e-16 = 4e-12
#: to the joint angles (of order 1 rad), hence to the tip (a 1 m arm) and final_error [m].
TRIG_DRIFT = 5e-12


def test_two_lane_kernel_agrees_with_the_casadi_chunk(monkeypatch: pytest.MonkeyPatch) -> None:
    # The lane kernel (two runs per SSE2 register, whole moves in C) performs the operations of
    # CasADi's generated chunk one by one, except sin and cos (codegen.lane_trig, one ulp from
    # libm's); odd batch sizes put the last run in both lanes.
    assert ct.moves_kernel() is not None
    lanes = ct.computed_torque(b := _batch(range(5), seed=3), kp=100, kv=8)["final_error"]
    lanes_q = [w.q.copy() for w in b.worlds]
    monkeypatch.setattr(ct, "moves_kernel", lambda: None)
    chunk = ct.computed_torque(b := _batch(range(5), seed=3), kp=100, kv=8)["final_error"]
    np.testing.assert_allclose(lanes, chunk, rtol=0, atol=TRIG_DRIFT)
    np.testing.assert_allclose(lanes_q, [w.q for w in b.worlds], rtol=0, atol=TRIG_DRIFT)


def test_every_lane_width_gives_the_two_lane_bits(monkeypatch: pytest.MonkeyPatch) -> None:
    # The AVX widths (four, eight runs per call, where this processor has them) perform the
    # two-lane code's IEEE operations (no contraction): the same final joints and errors, bit
    # for bit, whatever the widths the runs are grouped in.  13 runs of unequal lengths fill
    # an eight-lane group, then a group with spare lanes.
    kernels = ct.moves_kernel()
    assert kernels is not None and 2 in kernels
    results = {}
    for widths in ({2}, {2, 4}, {2, 4, 8}):
        usable = {w: f for w, f in kernels.items() if w in widths}
        monkeypatch.setattr(ct, "moves_kernel", lambda usable=usable: usable)
        batch = _batch(range(13), seed=4)
        error = ct.computed_torque(batch, kp=100, kv=8)["final_error"]
        results[len(usable)] = (error, np.array([w.q for w in batch.worlds]))
    two = results[1]
    assert np.all(np.isfinite(two[0]))
    for error, q in results.values():
        np.testing.assert_array_equal(error, two[0])
        np.testing.assert_array_equal(q, two[1])


def test_planned_moves_equal_moves_along_the_sampled_plans_bit_for_bit() -> None:
    # e1_planned computes each sample's reference in C by JointTrajectory.sample's operations:
    # the same final joints as the kernel fed with plan.sample's arrays, at every lane width
    # (9 runs: eight lanes, then two); moves shorter and longer than their plans included.
    kernels = ct.moves_kernel()
    assert kernels is not None
    batch = _batch(range(9), seed=6)
    plans = [w.plan for w in batch.worlds]
    counts = [max(1, round(p.duration / ct.CONTROL_PERIOD) + 15 - 5 * i)
              for i, p in enumerate(plans)]
    rng = np.random.default_rng(2)
    noises = [rng.normal(0, math.sqrt(ct.NOISE_VARIANCE), (n + 1, 6)) for n in counts]
    planned = ct.simulate_planned_moves(plans, counts, noises, kp=100, kv=8)
    references = [p.sample(np.arange(n) * ct.CONTROL_PERIOD)
                  for p, n in zip(plans, counts, strict=True)]
    sampled = ct.simulate_moves(np.array([p.q_start for p in plans]), references, noises,
                                kp=100, kv=8)
    assert np.all(np.isfinite(planned))
    np.testing.assert_array_equal(planned, sampled)


def test_lane_groups_cover_every_run_once_longest_first() -> None:
    steps = np.array([5, 40, 7, 40, 12, 3, 9, 1, 30, 8, 6, 2, 11])
    groups = ct.lane_groups(steps, (2, 4, 8))
    assert [len(g) for g in groups] == [8, 8]  # 13 runs: eight, then eight with 3 spare lanes
    assert sorted(set(sum(groups, []))) == list(range(13))
    assert sum(len(set(g)) for g in groups) == 13
    assert list(steps[groups[0]]) == sorted(steps, reverse=True)[:8]
    assert ct.lane_groups(np.array([4]), (2, 4)) == [[0, 0]]
    assert [len(g) for g in ct.lane_groups(np.arange(3), (2, 4))] == [4]
    assert [len(g) for g in ct.lane_groups(np.arange(5), (2,))] == [2, 2, 2]


def test_a_broken_moves_kernel_entry_is_built_again(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """Both names of e1's moves library (the recipe's and the source's, hard links of one
    file) hold junk: the kernel is deleted, built again and loaded - not given up on."""
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))

    def load() -> None:  # in a new process: a loaded library stays mapped under its path
        loaded = subprocess.run(
            [sys.executable, "-c", "from hgdl.plants.robot.computed_torque import moves_kernel\n"
                                   "print(moves_kernel() is not None)"],
            capture_output=True, text=True, timeout=300, env={**os.environ})
        assert loaded.stdout.strip() == "True", loaded.stderr

    load()  # a cold build
    entries = sorted(tmp_path.glob("e1_moves-*.so"))
    assert len(entries) == 2
    for entry in entries:
        entry.write_bytes(b"not a shared library")
    load()
    assert all(e.read_bytes()[:4] == b"\x7fELF" for e in tmp_path.glob("e1_moves-*.so"))


def test_the_fallback_without_the_kernel_makes_the_same_choices(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Without the lane kernel (no C compiler: CasADi's function, with libm's sin and cos) e1's
    # errors differ by at most TRIG_DRIFT from the kernel's; no specification verdict is that
    # close to its bound here, so the whole simulation - every choice and series - is the same.
    from hgdl.machine import load

    example = Path(__file__).resolve().parents[3] / "examples" / "robot.hgd"
    machine = load(example)

    def results() -> dict[str, object]:
        found = machine.simulate(runs=3, iterations=6, seed=5).to_dict()
        found.pop("elapsed_seconds")
        return found

    with_kernel = results()
    monkeypatch.setattr(ct, "moves_kernel", lambda: None)
    assert results() == with_kernel
