"""The order in which the runs of a lockstep group execute their tasks' events (thesis 5.7,
step 5), as rounds: each round one event, executed by a set of runs at once.

Each run executes its own task's events one after the other (step 5: choose, execute, read the
outcome, update, for position 1, 2, ... of the task); the runs are independent sample functions
(their own learning arrays, random streams and world models), so in which round a run's next
event is executed changes no run's result, only how many runs share each call of an
implementation.  Two orders:

* :func:`by_position`: position by position over all runs, at each position one round per
  event (the order for table-driven machines);
* :func:`merged`: a run's next event waits while another run still has that event later in
  its task, so runs whose tasks differ before an event (``e3 e4 e1 ...`` and ``e4 e1 ...``)
  execute it in one call: fewer and larger batches for implementations that simulate many
  runs at once (the robot's computed-torque moves on vector lanes).

Both yield ``(event, runs, positions)``: the runs (increasing local indices) executing
``event`` in this round and each one's position in its task; between two rounds the caller may
clear entries of ``alive`` (an event declared ``abort`` that failed), which ends those tasks.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from hgdl.runtime.arrays import groups

Round = tuple[int, np.ndarray, np.ndarray]


def by_position(tasks: np.ndarray, lengths: np.ndarray, alive: np.ndarray) -> Iterator[Round]:
    """Position by position; at each position the events in increasing order of index."""
    for l in range(int(lengths.max(initial=0))):  # the positions of the longest task
        column = tasks[:, l]
        todo = (column >= 0) & alive
        if not todo.any():
            continue
        active = np.flatnonzero(todo)
        for e, where in groups(column[active]):
            runs = active[where]
            yield e, runs, np.full(len(runs), l, dtype=np.int64)


def merged(tasks: np.ndarray, lengths: np.ndarray, alive: np.ndarray) -> Iterator[Round]:
    """Each round, the event of lowest index among the runs' next events that no run still has
    later in its task (all the runs waiting for it execute it together); where every next event
    also comes later in some task, the next event of the lowest position (then of the lowest
    index), so every round executes at least one run's next event and the rounds end."""
    n, width = tasks.shape
    position = np.zeros(n, dtype=np.int64)
    columns = np.arange(width)
    size = int(tasks.max(initial=0)) + 2  # tasks is not written while the rounds run
    while True:
        ready = np.flatnonzero(alive & (position < lengths))
        if len(ready) == 0:
            return
        at = position[ready]
        following = tasks[ready]
        nxt = following[np.arange(len(ready)), at]
        later = (columns > at[:, None]) & (columns < lengths[ready, None])
        pending = np.zeros(size, dtype=bool)
        pending[following[later]] = True
        candidates = np.unique(nxt)
        free = candidates[~pending[candidates]]
        if len(free):
            e = int(free[0])
        else:
            lowest = at == at.min()
            e = int(nxt[lowest].min())
        runs = ready[nxt == e]
        yield e, runs, position[runs].copy()
        position[runs] += 1


def at_positions(
    draw: Callable[[np.ndarray, int], np.ndarray | None], runs: np.ndarray,
    positions: np.ndarray,
) -> np.ndarray | None:
    """``draw(rows, l)`` (a task run's uniforms of position ``l``, :class:`TaskUniforms
    <hgdl.runtime.uniforms.TaskUniforms>`) for runs at different positions: each run's row of
    its own position, in the order of ``runs``."""
    first = int(positions[0])
    if (positions == first).all():
        return draw(runs, first)
    out: np.ndarray | None = None
    for l, where in groups(positions):
        part = draw(runs[where], l)
        if part is None:
            return None
        if out is None:
            out = np.empty((len(runs),) + part.shape[1:], dtype=part.dtype)
        out[where] = part
    return out
