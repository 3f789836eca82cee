"""The rounds of step 5 (hgdl.runtime.rounds): every run's events once each, in its task's
order, and the same results whichever order the runs take."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.runtime import rounds
from hgdl.runtime.lockstep import Lockstep

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def tasks_of(rows: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    width = max(len(r) for r in rows)
    tasks = np.full((len(rows), width), -1, dtype=np.int64)
    for i, row in enumerate(rows):
        tasks[i, : len(row)] = row
    return tasks, np.array([len(r) for r in rows], dtype=np.int64)


def executed(order, rows: list[list[int]], abort: dict[tuple[int, int], bool] | None = None):  # type: ignore[no-untyped-def]
    """Every round of ``order`` and each run's events as it executed them; ``abort`` ends a
    run's task after (run, position)."""
    tasks, lengths = tasks_of(rows)
    alive = np.ones(len(rows), dtype=bool)
    seen: list[list[int]] = [[] for _ in rows]
    log = []
    for e, runs, positions in order(tasks, lengths, alive):
        assert (np.diff(runs) > 0).all() and len(runs) == len(positions)
        log.append((e, runs.tolist()))
        for r, l in zip(runs, positions, strict=True):
            assert tasks[r, l] == e and len(seen[r]) == l  # its next event, in order
            seen[r].append(e)
            if abort and abort.get((int(r), int(l))):
                alive[r] = False
    return log, seen


ROWS = [[3, 4, 1, 2], [4, 1, 5], [3, 4, 1, 5], [4, 1, 2], [1, 2, 1], [2, 1]]


@pytest.mark.parametrize("order", [rounds.by_position, rounds.merged])
def test_every_event_once_in_task_order(order) -> None:  # type: ignore[no-untyped-def]
    _, seen = executed(order, ROWS)
    assert seen == ROWS
    _, seen = executed(order, ROWS, abort={(0, 1): True, (4, 0): True})
    assert seen == [[3, 4], [4, 1, 5], [3, 4, 1, 5], [4, 1, 2], [1], [2, 1]]


def test_merged_runs_an_event_once_for_tasks_that_differ_before_it() -> None:
    log, _ = executed(rounds.merged, [[3, 4, 1, 2], [4, 1, 5], [3, 4, 1, 5], [4, 1, 2]])
    assert log == [(3, [0, 2]), (4, [0, 1, 2, 3]), (1, [0, 1, 2, 3]), (2, [0, 3]), (5, [1, 2])]
    log, _ = executed(rounds.by_position, [[3, 4, 1, 2], [4, 1, 5], [3, 4, 1, 5], [4, 1, 2]])
    assert len(log) == 9  # position by position: e4, e1, e2 and e5 twice each


def test_uniforms_of_runs_at_different_positions() -> None:
    table = np.arange(40.0).reshape(5, 8)

    def draw(rows: np.ndarray, l: int) -> np.ndarray:
        return table[rows, 2 * l : 2 * l + 2]

    runs, positions = np.array([0, 2, 3, 4]), np.array([1, 0, 1, 3])
    got = rounds.at_positions(draw, runs, positions)
    assert got is not None
    assert got.tolist() == [table[r, 2 * l : 2 * l + 2].tolist()
                            for r, l in zip(runs, positions, strict=True)]
    assert rounds.at_positions(lambda rows, l: None, runs, positions) is None


@pytest.mark.parametrize(("example", "runs", "iterations"), [("furnace", 6, 15), ("robot", 6, 12)])
def test_the_order_of_the_runs_changes_no_result(example: str, runs: int, iterations: int) -> None:
    """Implementations (the plant models), both orders: the same arrays and the same worlds."""
    program = hgdl.load(EXAMPLES / f"{example}.hgd").program
    snapshots = []
    for order in (rounds.by_position, rounds.merged):
        lock = Lockstep(program, np.arange(runs))
        assert lock.rounds is rounds.merged  # implementations: the merged rounds
        lock.rounds = order
        for it in range(iterations):
            lock.step(it)
        snapshots.append(lock.snapshot())
    for key, value in snapshots[0].items():
        assert np.array_equal(value, snapshots[1][key], equal_nan=True), key
