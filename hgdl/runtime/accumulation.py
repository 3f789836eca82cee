"""Exact accumulation of the statistics of many runs, so that merging is independent of the split.

The per-iteration statistics are accumulated as exact integer sums of values quantized to 2^-40
(:data:`QUANTUM`), so merging runs simulated in different processes gives bit-identical means
whatever ``jobs`` is.  On the numpy path raw learning arrays are buffered for blocks of
iterations and reduced block-wise (:class:`Accumulator`), so the statistics cost a few vectorized
operations per block, not per task run; the C series (:class:`RowSums`) read the live arrays
once per task run instead, recomputing only what the table kernel updated.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any, Protocol

import numpy as np

from hgdl.model import cost
from hgdl.records import record
from hgdl.runtime import subset_series
from hgdl.runtime.entropies import COUNTED
from hgdl.runtime.spread import CUMULATIVE_SUCCESS, SUCCESS, Spread, spread_of
from hgdl.runtime.subset_series import SubsetSums
from hgdl.runtime.task_codes import TaskCodes, task_counts

#: Values are summed as integers in units of QUANTUM, so sums are exact and associative.
QUANTUM = 2.0**-40
#: Series that count (observations, updates): summed as plain integers, not quantized.
COUNTS = frozenset(
    {"algorithm_observations", "event_updates", "subset_updates", "true_state_occupancy"}
) | COUNTED
#: iterations of raw learning arrays buffered before they are reduced (at most), and the bytes
#: of raw arrays buffered at most (fewer iterations per block for wide machines; the series do
#: not depend on the block: every statistic is per run and task run)
BLOCK, BLOCK_BYTES = cost.BLOCK, cost.BLOCK_BYTES
_SCALE = 1.0 / QUANTUM


class Statistics(Protocol):
    """Every recorded series of raw snapshots (:meth:`hgdl.runtime.series.Series.statistics`;
    ``derived`` False: without the productions' R, C, J, for the sparse layout)."""

    def __call__(self, raw: dict[str, np.ndarray], derived: bool = True
                 ) -> dict[str, np.ndarray]: ...


class RowSums(Protocol):
    """The sums over runs of every series, fed one task run at a time (the C series,
    :class:`hgdl.runtime.kernel.statistics.BlockSeries`): the same sums :func:`quantize_sum`
    gives of ``statistics``, read from the live arrays, so no raw array is buffered."""

    def row_bytes(self, gather: tuple[str, ...]) -> int:
        """The bytes one task run of a block holds."""

    def begin(self, rows: int, gather: tuple[str, ...]) -> None:
        """Open a block of at most ``rows`` task runs, keeping the values of ``gather``."""

    def row(self, row: int, raw: dict[str, np.ndarray]) -> None:
        """Add task run ``row`` of the block (``raw``: the snapshot after it, live arrays)."""

    def end(self, rows: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Close the block: name -> sums over runs (rows, ...) as :func:`quantize_sum` gives
        them, name -> per-run values (rows, runs, ...) of the gathered series."""


def quantize_sum(values: np.ndarray, name: str = "", axis: int = 0) -> np.ndarray:
    """Sum over ``axis`` (runs) as exact int64 multiples of :data:`QUANTUM`.

    Series in :data:`COUNTS` hold whole numbers and are summed as they are.  (Scaling by
    1 / QUANTUM, a power of two, is exact, so it is the division by QUANTUM bit for bit.)
    """
    if name in COUNTS:
        return values.astype(np.int64).sum(axis=axis)
    scaled = np.multiply(values, _SCALE)
    np.rint(scaled, out=scaled)
    return scaled.astype(np.int64).sum(axis=axis)


def mean_of_sums(sums: np.ndarray, name: str, runs: int) -> np.ndarray:
    """The mean over ``runs`` runs of series ``name`` from its sums of :func:`quantize_sum`:
    a count's sums divided by the runs, any other's multiples of :data:`QUANTUM` times
    QUANTUM / runs."""
    if name in COUNTS:
        return sums / runs  # type: ignore[no-any-return]
    return sums * (QUANTUM / runs)  # type: ignore[no-any-return]


def block_rows(per_task_run: int) -> int:
    """Task runs buffered per block (:func:`hgdl.model.cost.block_rows` with
    :data:`BLOCK_BYTES`)."""
    return cost.block_rows(per_task_run, BLOCK_BYTES)


@record
class Partial:
    """What one group of runs produced; groups merge exactly (integer sums)."""

    runs: int
    iterations: int  # completed task runs
    sums: dict[str, np.ndarray]  # name -> (iterations, ...) int64
    tasks: dict[tuple[int, ...], np.ndarray]  # event indices -> (iterations,) counts
    success: np.ndarray  # (iterations,) counts
    final: dict[str, np.ndarray]  # name -> (runs, ...) per-run final values
    invalid: np.ndarray  # (events, K) counts of NaN outputs
    executions: np.ndarray  # (events, K)
    #: gathered series (see hgdl.runtime.spread): name -> (iterations, runs, ...) per-run values
    per_run: dict[str, np.ndarray] = field(default_factory=dict)
    #: when one group held every run: the gathered series already reduced block by block,
    #: (name -> spread, name -> the first runs' values), what spread.reduce gives (else None)
    reduced: tuple[dict[str, Spread], dict[str, np.ndarray]] | None = None
    #: the subset automata's series in the sparse layout (hgdl.runtime.subset_series; None:
    #: they are in ``sums``)
    subset: SubsetSums | None = None

    def truncate(self, iterations: int) -> Partial:
        reduced = None
        if self.reduced is not None:
            spreads, kept = self.reduced
            reduced = ({k: Spread(v.std[:iterations], v.quantiles[:, :iterations])
                        for k, v in spreads.items()},
                       {k: v[:iterations] for k, v in kept.items()})
        return Partial(
            self.runs,
            iterations,
            {k: v[:iterations] for k, v in self.sums.items()},
            {k: v[:iterations] for k, v in self.tasks.items()},
            self.success[:iterations],
            self.final,
            self.invalid,
            self.executions,
            {k: v[:iterations] for k, v in self.per_run.items()},
            reduced,
            self.subset.truncate(iterations) if self.subset is not None else None,
        )


def merge(parts: list[Partial]) -> Partial:
    """Combine groups of runs (in run order) into one; exact, so independent of the split."""
    if any(p.reduced is not None for p in parts):
        raise ValueError("a group reduced as the whole simulation cannot merge")
    done = min(p.iterations for p in parts)
    parts = [p.truncate(done) for p in parts]
    def total(arrays: list[np.ndarray]) -> np.ndarray:
        return np.sum(arrays, axis=0)  # integer sums: exact in any order

    # a group stopped before its first block has no sums yet (then done is 0): every name
    # any group recorded, in the first recording group's order
    names = list(dict.fromkeys(k for p in parts for k in p.sums))
    sums = {k: total([p.sums[k] for p in parts if k in p.sums]) for k in names}
    tasks: dict[tuple[int, ...], np.ndarray] = {}
    for p in parts:
        for key, counts in p.tasks.items():
            tasks[key] = tasks[key] + counts if key in tasks else counts.copy()
    final = {k: _joined([p.final[k] for p in parts]) for k in parts[0].final}
    per_run = {}
    for k in dict.fromkeys(k for p in parts for k in p.per_run):
        ref = next(p.per_run[k] for p in parts if k in p.per_run)
        per_run[k] = np.concatenate([
            p.per_run[k] if k in p.per_run
            else np.zeros((0, p.runs, *ref.shape[2:]), dtype=ref.dtype) for p in parts], axis=1)
    return Partial(
        sum(p.runs for p in parts),
        done,
        sums,
        tasks,
        total([p.success for p in parts]),
        final,
        total([p.invalid for p in parts]),
        total([p.executions for p in parts]),
        per_run,
        subset=(subset_series.merge([p.subset for p in parts if p.subset is not None])
                if any(p.subset is not None for p in parts) else None),
    )


def _joined(values: list[Any]) -> Any:
    """The groups' final values of one series side by side (runs first): concatenated, or
    joined by their own ``joined`` (the sparse layout's ``subset_means.CompressedFinal``)."""
    joined = getattr(type(values[0]), "joined", None)
    if joined is not None and all(type(v) is type(values[0]) for v in values):
        return joined(values)
    return np.concatenate([np.asarray(v) for v in values])


class Accumulator:
    """The statistics of ``iterations`` task runs of ``n`` runs, summed exactly as they come.

    ``statistics`` turns raw snapshots of shape (block, runs, ...) into every recorded series
(the raw arrays are copied into block buffers of :func:`block_rows` task runs);
    ``gather`` names series kept per run and iteration (``hgdl.runtime.spread``); when it is not
    empty, each run's task success is kept too.  ``block``, when given, computes the sums task
    run by task run from the live arrays instead of ``statistics`` and :func:`quantize_sum`
    (the same sums, in C: :mod:`hgdl.runtime.kernel.statistics`), and no raw array is
    buffered.  ``subset``: the subset automata's series are recorded in the sparse layout
    (:mod:`hgdl.runtime.subset_series`: the own series compressed block by block, the runs'
    event estimates kept, the productions' R, C, J not computed).
    """

    def __init__(
        self,
        iterations: int,
        n: int,
        events: int,
        statistics: Statistics,
        gather: tuple[str, ...] = (),
        block: RowSums | None = None,
        whole: int | None = None,
        subset: bool = False,
    ) -> None:
        self.iterations = iterations
        self.subset = subset
        #: the own series' compressors and the runs' event estimates (sparse layout)
        self._own = {name: subset_series.Compressor() for name in subset_series.OWN}
        self._events: dict[str, np.ndarray] = {}
        #: the per-run values the block series keep: the gathered ones and the estimates
        self._kept = (tuple(dict.fromkeys((*gather, *subset_series.EVENTS))) if subset
                      else gather)
        self.n = n
        self.statistics = statistics
        self.block = block
        track = getattr(block, "track", None)
        if subset and track is not None:  # the own series' changes, task run by task run
            track(self._own)
        #: the runs are every run of the simulation: the spread of the gathered series is
        #: reduced block by block and only the first ``whole`` runs' values are kept
        self.whole = whole
        self._successes = np.zeros(n, dtype=np.int64)  # each run's successes so far
        self._spreads: dict[str, Spread] = {}
        self.gather = gather
        self.codes = TaskCodes(events)
        self.sums: dict[str, np.ndarray] = {}
        self.task_codes = np.zeros((iterations, n), dtype=np.int64)
        self.success = np.zeros(iterations, dtype=np.int64)
        self.per_run: dict[str, np.ndarray] = {}
        if gather:
            self.per_run["task_success"] = np.zeros((iterations, n), dtype=bool)
        #: the raw arrays of the task runs since the last flush, (BLOCK, ...) each
        self.buffers: dict[str, np.ndarray] = {}
        self._first = 0  # the first task run in the buffers
        self.rows = BLOCK  # task runs per block (set from the first task run's arrays)
        self.done = 0

    def record(self, snapshot: dict[str, np.ndarray], tasks: np.ndarray, met: np.ndarray,
               codes: np.ndarray | None = None) -> None:
        """Add one task run: the raw learning arrays after it (read now, may be the live arrays),
        its tasks (n, L), success (n,); ``codes``: the tasks' codes when they were computed
        with them (``TaskCodes.encode``'s, by the compiled kernel), else encoded here.

        Each raw array is copied once, into a block buffer of :data:`BLOCK` task runs allocated
        at the first task run (a raw array keeps its shape throughout).
        """
        it = self.done
        row = it - self._first
        if self.block is not None:  # the series of this task run, now, from the live arrays
            if row == 0:
                if it == 0:
                    self.rows = block_rows(self.block.row_bytes(self._kept))
                self.block.begin(self.rows, self._kept)
            self.block.row(row, snapshot)
        else:
            buffers = self.buffers
            if not buffers:
                self.rows = block_rows(sum(v.nbytes for v in snapshot.values()))
            for name, value in snapshot.items():
                held = buffers.get(name)
                if held is None:
                    held = buffers[name] = np.empty((self.rows,) + value.shape,
                                                    dtype=value.dtype)
                held[row] = value
        self.task_codes[it] = self.codes.encode(tasks) if codes is None else codes
        self.success[it] = np.count_nonzero(met)
        if self.gather:
            self.per_run["task_success"][it] = met
        self.done = it + 1
        if self.done - self._first == self.rows:
            self.flush()

    def flush(self) -> None:
        """Reduce the buffered task runs into the sums."""
        done, sums, per_run = self.done, self.sums, self.per_run
        first = self._first
        if done == first:
            return
        count = done - first
        if self.block is not None:  # the same sums, computed in C
            block_sums, gathered = self.block.end(count)
        else:
            raw = {k: v[:count] for k, v in self.buffers.items()}
            computed = self.statistics(raw, derived=not self.subset)
            block_sums = {name: quantize_sum(v, name, axis=1) for name, v in computed.items()}
            gathered = {name: v for name, v in computed.items() if name in self._kept}
        if self.subset:
            self._keep_subset(block_sums, gathered, first, done)
        for name, total in block_sums.items():
            if name not in sums:
                sums[name] = np.zeros((self.iterations,) + total.shape[1:], dtype=np.int64)
            sums[name][first:done] = total
        if self.whole is not None:
            self._reduce_spread(gathered, first, done)
        else:
            for name, values in gathered.items():
                if name not in per_run:
                    per_run[name] = np.zeros((self.iterations,) + values.shape[1:])
                per_run[name][first:done] = values
        self._first = done

    def _keep_subset(self, block_sums: dict[str, np.ndarray], gathered: dict[str, np.ndarray],
                     first: int, done: int) -> None:
        """The sparse layout's part of a block: the subset automata's own sums compressed, the
        runs' event estimates kept (taken out of ``block_sums`` and ``gathered``)."""
        for name in subset_series.OWN:
            if name in block_sums:  # (else given task run by task run: BlockSeries.track)
                self._own[name].add(first, block_sums.pop(name))
        for name in subset_series.EVENTS:
            values = gathered[name] if name in self.gather else gathered.pop(name)
            held = self._events.get(name)
            if held is None:
                held = self._events[name] = np.zeros((self.iterations, *values.shape[1:]))
            held[first:done] = values

    def _reduce_spread(self, gathered: dict[str, np.ndarray], first: int, done: int) -> None:
        """The spread over runs of task runs ``first``..``done`` - 1 and the first runs' values
        (:func:`hgdl.runtime.spread.reduce`, one block at a time: every figure is per task
        run)."""
        series = dict(gathered)
        if self.gather:
            success = self.per_run[SUCCESS][first:done]
            counts = self._successes + np.cumsum(success, axis=0, dtype=np.int64)
            self._successes = counts[-1].copy()
            series[CUMULATIVE_SUCCESS] = counts / np.arange(first + 1, done + 1,
                                                             dtype=float)[:, None]
        from hgdl.runtime.kernel import build_for

        keep = min(self.whole or 0, self.n)
        build = build_for(self.n, self.iterations)  # compile the C as the kernel would
        for name, values in series.items():
            block = spread_of(values, build)
            held = self._spreads.get(name)
            if held is None:
                shape = values.shape[2:]
                held = self._spreads[name] = Spread(
                    np.zeros((self.iterations, *shape)),
                    np.zeros((len(block.quantiles), self.iterations, *shape)))
            held.std[first:done] = block.std
            held.quantiles[:, first:done] = block.quantiles
            if keep:
                kept = self.per_run.get(name)
                if kept is None:
                    kept = self.per_run[name] = np.zeros((self.iterations, keep, *values.shape[2:]))
                kept[first:done] = values[:, :keep]

    def tasks(self) -> dict[tuple[int, ...], np.ndarray]:
        """Event indices -> (iterations,) how many runs derived exactly that task."""
        done = self.done
        tasks: dict[tuple[int, ...], np.ndarray] = {}
        if done:
            values, counts = task_counts(self.task_codes[:done])
            for code, count in zip(values.tolist(), counts, strict=True):
                tasks[self.codes.decode(code)] = count
        return tasks

    def partial(
        self, final: dict[str, np.ndarray], invalid: np.ndarray, executions: np.ndarray
    ) -> Partial:
        """Everything recorded (after a last flush), with the runs' final values and counts."""
        self.flush()
        tasks = self.tasks()
        per_run, reduced = self.per_run, None
        if self.whole is not None:
            kept = {k: v for k, v in per_run.items() if k != SUCCESS}
            per_run, reduced = {}, (self._spreads, kept)
        subset = None
        if self.subset:
            own = {name: c.compressed(self.iterations) for name, c in self._own.items()}
            subset = SubsetSums({k: v for k, v in own.items() if v is not None}, self._events,
                                self.n)
        part = Partial(
            self.n,
            self.iterations,
            self.sums,
            tasks,
            self.success,
            final,
            invalid,
            executions,
            per_run,
            reduced,
            subset,
        )
        return part.truncate(self.done)
