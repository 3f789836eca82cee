"""Recording the statistics: the block the raw arrays are buffered in changes nothing."""

import numpy as np
from handmade import furnace

from hgdl.runtime import accumulation
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.program import compile_machine


def _partial(prog, runs=5, iterations=23):
    return Lockstep(prog, np.arange(runs), gather=("task_cost_function",)).run(iterations)


def test_series_do_not_depend_on_the_block_length(monkeypatch):
    prog = compile_machine(furnace())
    whole = _partial(prog)
    monkeypatch.setattr(accumulation, "BLOCK_BYTES", 1)  # one task run per block
    assert accumulation.block_rows(10**6) == 1
    single = _partial(prog)
    monkeypatch.setattr(accumulation, "BLOCK_BYTES", 7 * 2**10)  # a few task runs per block
    few = _partial(prog)
    assert 1 < accumulation.block_rows(sum(
        v.nbytes for v in Lockstep(prog, np.arange(5)).snapshot().values())) < 23
    for other in (single, few):
        assert set(other.sums) == set(whole.sums)
        for name, sums in whole.sums.items():
            np.testing.assert_array_equal(other.sums[name], sums, err_msg=name)
        np.testing.assert_array_equal(other.per_run["task_cost_function"],
                                      whole.per_run["task_cost_function"])
        np.testing.assert_array_equal(other.success, whole.success)


def test_block_rows_bounds():
    assert accumulation.block_rows(0) == accumulation.BLOCK
    assert accumulation.block_rows(accumulation.BLOCK_BYTES // 3) == 3
    assert accumulation.block_rows(accumulation.BLOCK_BYTES * 10) == 1


def test_the_live_arrays_are_copied_when_recorded():
    prog = compile_machine(furnace())
    lock = Lockstep(prog, np.arange(3))
    lock.step(0)
    live = lock.snapshot(copy=False)
    copied = lock.snapshot()
    assert any(np.shares_memory(live[k], lock.hlsa.bottom.state["observations"]) for k in live)
    assert not any(np.shares_memory(v, lock.hlsa.bottom.state["observations"])
                   for v in copied.values())


def test_a_group_stopped_before_its_first_block_merges():
    """Interrupted before any block was reduced, a group has no sums and no gathered series
    yet; merged with one that has them, the result has every name, with no task run."""
    import dataclasses

    part = _partial(compile_machine(furnace()))
    empty = dataclasses.replace(part, iterations=0, sums={}, tasks={}, success=part.success[:0],
                                per_run={"task_success": part.per_run["task_success"][:0]})
    for parts in ([part, empty], [empty, part]):
        merged = accumulation.merge(parts)
        assert merged.iterations == 0 and merged.runs == 2 * part.runs
        assert list(merged.sums) == list(part.sums)
        assert all(len(v) == 0 for v in merged.sums.values())
        assert set(merged.per_run) == set(part.per_run)
        assert all(v.shape[:2] == (0, 2 * part.runs) for v in merged.per_run.values())
