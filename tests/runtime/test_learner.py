"""On-line use: hand-computed updates, save/restore continuity, misuse errors; each test on the
learner's compiled step (HGDL_KERNEL=1, where it can be compiled) and on its Python path."""

import gc
import json
import weakref

import numpy as np
import pytest
from compiled_step import compiled_learner_step
from handmade import robot_tables, two_choices

from hgdl.errors import HgdlError
from hgdl.machine import Machine


@pytest.fixture(autouse=True, params=["compiled", "python"])
def path(request, monkeypatch):
    """Every test on both of the learner's paths (the compiled one where it can be had)."""
    if request.param == "compiled":
        compiled_learner_step()
    monkeypatch.setenv("HGDL_KERNEL", "1" if request.param == "compiled" else "0")
    return request.param


def test_scripted_outcomes_match_the_equations_by_hand():
    """Three episodes of S -> e1 | (empty), outcomes scripted; every number recomputed by hand.

    Bottom stage: R(1) = y (W = 0), untried R = 1 (binding 2); J = 1 - R + C (5.19); the winner
    gets delta = 1 (5.22); p(k+1) = p(k) + (delta - p(k)) / (k + 2) (5.20 with 6.6's gain).
    Top stage: R(prod 0) = sum_j p_j R_j (5.2, 5.5), C = sum_j p_j C_j (5.1, 5.3); the empty
    production has R = 0.5, C = 0 (binding 7).
    """
    machine = Machine(two_choices())
    learner = machine.learner(seed=5)
    cost = {"a1": 0.2, "a2": 0.1}
    p = {"a1": 0.5, "a2": 0.5}
    r = {"a1": 1.0, "a2": 1.0}
    n = {"a1": 0, "a2": 0}
    k_bottom = 0
    q = [0.5, 0.5]
    script = [False, True, False, True, True, False]
    used = 0
    for k_top in range(6):
        ep = learner.start()
        if ep.task == ("e1",):
            step = ep.next_step()
            y = script[used]
            used += 1
            step.report(success=y)
            a = step.algorithm
            r[a] = (n[a] * r[a] + y) / (n[a] + 1)  # (5.18)
            n[a] += 1
            j = {b: 1 - r[b] + cost[b] for b in p}
            best = min(j.values())
            winners = [b for b in p if abs(j[b] - best) < 1e-12]
            for b in p:
                d = (1 / len(winners)) if b in winners else 0.0
                p[b] = p[b] + (d - p[b]) / (k_bottom + 2)
            k_bottom += 1
            assert ep.next_step() is None
        else:
            assert ep.next_step() is None
        ep.finish()
        r0 = sum(p[b] * r[b] for b in p)
        c0 = sum(p[b] * cost[b] for b in p)
        j_top = [1 - r0 + c0, 1 - 0.5 + 0.0]
        best = min(j_top)
        win = [i for i in (0, 1) if abs(j_top[i] - best) < 1e-12]
        q = [q[i] + ((1 / len(win) if i in win else 0) - q[i]) / (k_top + 2) for i in (0, 1)]
        snap = learner.snapshot()
        for b in p:
            got = snap["algorithms"]["e1"][b]["-"]
            assert got["probability"] == pytest.approx(p[b], abs=1e-12)
            assert got["reliability"] == pytest.approx(r[b], abs=1e-12)
            assert got["cost_function"] == pytest.approx(1 - r[b] + cost[b], abs=1e-12)
        for i in (0, 1):
            assert snap["productions"][i]["-"]["probability"] == pytest.approx(q[i], abs=1e-12)
        assert snap["productions"][0]["-"]["reliability"] == pytest.approx(r0, abs=1e-12)
        assert snap["productions"][0]["-"]["cost"] == pytest.approx(c0, abs=1e-12)
    assert used >= 1


def drive(learner, episodes, rng):
    """Drive a learner with outcomes from ``rng``; return the chosen (task, algorithms) trail."""
    trail = []
    for _ in range(episodes):
        ep = learner.start(state={"lights": "on"})
        algs = []
        for step in ep:
            algs.append(step.algorithm)
            step.report(success=bool(rng.random() < 0.8))
        ep.finish()
        trail.append((ep.task, tuple(algs)))
    return trail


def test_save_restore_continue_equals_uninterrupted(tmp_path):
    machine = Machine(robot_tables())
    a = machine.learner(seed=11)
    full = drive(a, 40, np.random.default_rng(0))

    b = machine.learner(seed=11)
    outcomes = np.random.default_rng(0)
    first = drive(b, 15, outcomes)
    path = tmp_path / "learned.json"
    b.save(path)
    c = machine.restore(path)
    rest = drive(c, 25, outcomes)
    assert first + rest == full
    assert c.snapshot() == a.snapshot()


def test_execute_uses_the_reliability_table():
    """Step.execute draws from the table: each algorithm's success rate is its R (0.9 / 0.6)."""
    machine = Machine(two_choices())
    learner = machine.learner(seed=2)
    tally = {"a1": [0, 0], "a2": [0, 0]}
    for _ in range(3000):
        ep = learner.start()
        for step in ep:
            tally[step.algorithm][0] += step.execute()
            tally[step.algorithm][1] += 1
        ep.finish()
    assert tally["a1"][1] > 1000  # the learner settles on a1 (J = 0.3 against 0.5)
    for name, r in (("a1", 0.9), ("a2", 0.6)):
        ok, n = tally[name]
        assert n > 0
        assert abs(ok / n - r) < 4 * (r * (1 - r) / n) ** 0.5, (name, ok, n)


@pytest.fixture
def learner():
    return Machine(robot_tables()).learner(seed=1)


def test_report_twice(learner):
    ep = learner.start()
    step = ep.next_step()
    step.report(success=True)
    with pytest.raises(HgdlError, match="already reported"):
        step.report(success=True)


def test_next_before_report(learner):
    ep = learner.start()
    ep.next_step()
    with pytest.raises(HgdlError, match="before the next one"):
        ep.next_step()


def test_finish_with_skipped_event(learner):
    ep = learner.start()
    ep.next_step().report(success=True)
    with pytest.raises(HgdlError, match="was not reported"):
        ep.finish()


def test_finish_twice(learner):
    ep = learner.start()
    for step in ep:
        step.report(success=True)
    ep.finish()
    with pytest.raises(HgdlError, match="already finished"):
        ep.finish()


def test_finished_episodes_are_freed_without_the_cycle_collector(learner):
    """An episode and its steps hold no reference cycle: dropped, they are freed at once."""
    gc.disable()
    try:
        ep = learner.start()
        kept = []
        for step in ep:
            step.report(success=True)
            kept.append(step)
        assert kept
        ep.finish()
        gone = weakref.ref(ep)
        del ep, step
        assert gone() is None
        for step in kept:  # the steps outlive their episode and still refuse a second report
            with pytest.raises(HgdlError, match="already reported"):
                step.report(success=True)
            with pytest.raises(HgdlError, match="already reported"):
                step.execute()
            assert step.event and step.algorithm
    finally:
        gc.enable()


def test_start_while_open(learner):
    learner.start()
    with pytest.raises(HgdlError, match="not finished"):
        learner.start()


def test_save_while_open(learner, tmp_path):
    learner.start()
    with pytest.raises(HgdlError, match="finish the current episode"):
        learner.save(tmp_path / "x.json")


def test_unknown_state_and_command(learner):
    with pytest.raises(HgdlError, match="unknown value 'dim' of lights"):
        learner.start(state={"lights": "dim"})
    with pytest.raises(HgdlError, match="unknown state variable 'light'"):
        learner.start(state={"light": "on"})
    with pytest.raises(HgdlError, match="unknown command"):
        learner.start("grab")


def test_report_both_or_neither(learner):
    step = learner.start().next_step()
    with pytest.raises(HgdlError, match="either"):
        step.report()


def _saved(learner, tmp_path):
    ep = learner.start()
    for step in ep:
        step.report(success=True)
    ep.finish()
    path = tmp_path / "s.json"
    learner.save(path)
    return path


def test_restore_into_another_machine(learner, tmp_path):
    path = _saved(learner, tmp_path)
    with pytest.raises(HgdlError, match="different machine"):
        Machine(two_choices()).restore(path)


def test_restore_truncated(learner, tmp_path):
    path = _saved(learner, tmp_path)
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    with pytest.raises(HgdlError, match="corrupt or truncated"):
        Machine(robot_tables()).restore(path)


def test_restore_edited(learner, tmp_path):
    path = _saved(learner, tmp_path)
    data = json.loads(path.read_text())
    data["bottom"]["p"][0][0][0] = 1.7
    path.write_text(json.dumps(data))
    with pytest.raises(HgdlError, match="outside"):
        Machine(robot_tables()).restore(path)
    data["bottom"]["p"] = [[1, 2]]
    path.write_text(json.dumps(data))
    with pytest.raises(HgdlError, match="shape"):
        Machine(robot_tables()).restore(path)
    del data["bottom"]
    path.write_text(json.dumps(data))
    with pytest.raises(HgdlError, match="not a usable learner state"):
        Machine(robot_tables()).restore(path)


def test_restore_missing_file(tmp_path):
    with pytest.raises(HgdlError, match="no such file"):
        Machine(robot_tables()).restore(tmp_path / "none.json")


def test_save_is_atomic(learner, tmp_path, monkeypatch):
    """A crash while writing leaves the previous file intact."""
    path = _saved(learner, tmp_path)
    before = path.read_text()
    import hgdl.files as files

    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "replace", boom)
    with pytest.raises(HgdlError):
        learner.save(path)
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"]
