"""The true J of the chosen task and algorithms (hgdl/runtime/regret.py), against hand values."""

from __future__ import annotations

import numpy as np
import pytest

import hgdl
from hgdl.errors import HgdlRuntimeError
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.regret import true_cost_function

TEXT = """
machine r
environment { light in {bright, dim} = bright  schedule { at 3: light = dim } }
simulation { runs 3  iterations 6  seed 2 }
event e1 find {
    sees light
    algorithm a1 { cost 0    reliability { bright: 0.9, dim: 0.5 } }
    algorithm a2 { cost 0.2  reliability { bright: 0.8, dim: 0.7 } }
}
event e2 pick {
    algorithm b1 { cost 0.1  reliability 0.6 }
}
command c {
    S -> e1     [0.5]
    S -> e1 e2  [0.5]
}
"""


def test_true_cost_function_by_hand() -> None:
    m = hgdl.loads(TEXT)
    lock = Lockstep(m.program, np.arange(3))
    table = lock.executor.table
    prog = m.program
    c = {k: float(prog.bottom.cost[prog.event_automaton[0, 0], k]) for k in (0, 1)}
    c_b1 = float(prog.bottom.cost[prog.event_automaton[1, 0], 0])
    tasks = np.array([[0, -1], [0, 1], [0, 1]])
    algorithms = np.array([[1, -1], [0, 0], [0, -1]])  # run 2 aborted before e2
    bright = int(prog.state_index(np.array([[0]]))[0])
    dim = int(prog.state_index(np.array([[1]]))[0])
    j = true_cost_function(prog, table, tasks, algorithms, np.array([bright, dim, bright]))
    expected = [1 - 0.8 + c[1], 1 - 0.5 * 0.6 + c[0] + c_b1, 1 - 0.9 + c[0]]
    assert np.allclose(j, expected, rtol=0, atol=1e-12)


def test_lockstep_records_what_it_applied() -> None:
    m = hgdl.loads(TEXT)
    lock = Lockstep(m.program, np.arange(3))
    for it in range(6):
        tasks, _ = lock.step(it)
        assert np.all((lock.last_algorithms >= 0) == (tasks >= 0))  # nothing aborts here
        j = true_cost_function(m.program, lock.executor.table, tasks, lock.last_algorithms,
                               lock.last_true_state)
        assert np.all((j >= 0) & (j <= 2))


def test_unknown_true_reliability_is_refused() -> None:
    m = hgdl.loads(TEXT)
    lock = Lockstep(m.program, np.arange(1))
    table = lock.executor.table.copy()
    table[0, 0, :] = np.nan
    with pytest.raises(HgdlRuntimeError, match="true reliability"):
        true_cost_function(m.program, table, np.array([[0, -1]]), np.array([[0, -1]]),
                           np.array([0]))


def test_simulate_records_regret_equal_to_the_lockstep_computation() -> None:
    """The results' regret (means over runs, quantized to 2^-40) equals the per-run computation
    from a lockstep of the same runs; J* from the design-time optimum (0.48 bright, 0.55 dim)."""
    from hgdl.analysis.regret_report import optimal_cost_function

    m = hgdl.load("examples/inspection.hgd")
    res = m.simulate(runs=6, iterations=150, jobs=1)
    report = res.extra["regret"]
    assert report["available"]
    jstar = optimal_cost_function(m.program)
    assert np.allclose(sorted(jstar), [0.48, 0.55], atol=1e-12)
    lock = Lockstep(m.program, np.arange(6))
    cumulative = 0.0
    for it in range(150):
        tasks, _ = lock.step(it)
        j = true_cost_function(m.program, lock.executor.table, tasks, lock.last_algorithms,
                               lock.last_true_state)
        cumulative += float(np.mean(j - jstar[lock.last_true_state]))
        assert abs(report["cumulative_regret"][it] - cumulative) < 1e-9 * (it + 1)
    doc = res.to_dict()
    assert doc["regret"]["final_cumulative_regret"] == report["final_cumulative_regret"]
    assert "cumulative regret against the optimum" in res.summary()


def test_regret_is_unavailable_without_true_reliabilities() -> None:
    from hgdl.runtime.regret import known_table

    m = hgdl.loads(TEXT)
    lock = Lockstep(m.program, np.arange(1))
    assert known_table(m.program, lock.executor.table)
    table = lock.executor.table.copy()
    table[1, 0, 0] = np.nan  # e2's only algorithm, one state
    assert not known_table(m.program, table)
    lock.series.regret_table = None
    raw = lock.snapshot()
    assert lock.series.regret_measures(raw) == {}


@pytest.mark.parametrize("learn", [True, False])
def test_verdict_counts_are_made_only_when_counted(learn: bool) -> None:
    """The verdicts per (event, algorithm, true full state) are dense in the full states: a
    learning lockstep never makes them; one that counts them counts every execution."""
    m = hgdl.loads(TEXT)
    lock = Lockstep(m.program, np.arange(3), learn=learn)
    for it in range(4):
        lock.step(it)
    made = vars(lock.executor)
    assert ("trials" in made, "successes" in made) == (not learn, not learn)
    if not learn:
        np.testing.assert_array_equal(lock.executor.trials.sum(axis=2),
                                      lock.executor.executions)
        assert np.all(lock.executor.successes <= lock.executor.trials)
