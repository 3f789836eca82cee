"""The recorded series of the subset automata in the sparse layout: what they cost follows the
automata a simulation visits, not the 2^n macro-states of n binary variables.

A machine has one top (subset) automaton per production subset per macro-state (thesis 5.5);
its recorded series are the productions' p, R (5.3), C (5.5), J (5.23) and the automaton's
updates, summed exactly over the runs (:func:`hgdl.runtime.accumulation.quantize_sum`).  Where
no production is directly reinforced (:func:`sparse`), they are held in two parts:

* **the automata's own series** (p and the updates, :data:`OWN`): an automaton's sums change
  only when some run updates it, so each is held as :class:`Compressed`: one row of sums every
  automaton keeps (``baseline``) and, for the automata whose sums ever differ from it, their
  rows of every task run;
* **the series that follow the event estimates** (R, C, J, :data:`DERIVED`): R and C of a
  production are the product and the sum of its positions' R(e|x), C(e|x) (5.3)/(5.5) in
  every automaton, visited or not, so the runs' event estimates per task run
  (:data:`EVENTS`, (iterations, runs, event automata)) are recorded instead and the
  productions' series are derived from them when read
  (:class:`hgdl.runtime.subset_means.SubsetMeans`), by the numpy path's own operations.

Groups of runs merge exactly (integer sums, the runs' estimates in run order), so the layout
is the same whatever the batching or ``--jobs``.
"""

from __future__ import annotations

from functools import reduce

import numpy as np

from hgdl.model import cost
from hgdl.records import record
from hgdl.runtime.program import Program

__all__ = ["DERIVED", "EVENTS", "LEARNING", "OWN", "Compressed", "Compressor", "SubsetSums",
           "differing", "merge", "sparse"]

#: the subset automata's own series (held as Compressed sums)
OWN = ("production_probability", "subset_updates")
#: the productions' series that follow the event estimates (derived when read)
DERIVED = ("production_reliability", "production_cost", "production_cost_function")
#: the per-run event estimates they follow from, recorded per task run
EVENTS = ("event_reliability", "event_cost")
#: the series of the two stages' learning arrays in the order they are recorded
#: (:meth:`hgdl.runtime.series.Series.statistics`, before the task's; the subset automata's in
#: the sparse layout too, ``Results.means``)
LEARNING = ("algorithm_probability", "algorithm_reliability", "algorithm_cost_function",
            "event_reliability", "event_cost", "event_entropy", *OWN[:1], *DERIVED,
            "algorithm_observations", "event_updates", *OWN[1:])


def sparse(program: Program, runs: int, iterations: int) -> bool:
    """Whether ``program``'s subset automata are recorded in the sparse layout for a simulation
    of ``runs`` x ``iterations`` (every group's runs: the same layout for all): when it holds
    less than the dense one (a wide machine, many subset automata for few event automata, runs
    and iterations) and no production is directly reinforced
    (:func:`hgdl.model.cost.sparse_chosen`)."""
    ab = program.bottom.mask.shape[0]
    at, kt = program.top.mask.shape
    return cost.sparse_chosen(ab, at, kt, runs, iterations, bool(np.any(program.direct)))


@record
class Compressed:
    """The sums (iterations, automata, ...) of one series: ``rows[:, i]`` for automaton
    ``automata[i]`` (increasing), ``baseline[a]`` at every task run for any other ``a``."""

    baseline: np.ndarray  # (automata, ...) int64
    automata: np.ndarray  # (n,) increasing
    rows: np.ndarray  # (iterations, n, ...) int64

    @property
    def iterations(self) -> int:
        return len(self.rows)

    def truncate(self, iterations: int) -> Compressed:
        return Compressed(self.baseline, self.automata, self.rows[:iterations])

    def at(self, which: np.ndarray) -> np.ndarray:
        """The sums of the automata ``which`` (an integer array), (iterations, len, ...)."""
        return rows_of(self.baseline, self.automata, self.rows, which)


def rows_of(baseline: np.ndarray, automata: np.ndarray, rows: np.ndarray, which: np.ndarray
            ) -> np.ndarray:
    """The rows (leading axis of ``rows``) of the automata ``which`` (an integer array) of a
    series held as ``rows[:, i]`` for automaton ``automata[i]`` (increasing) and ``baseline[a]``
    in every row for any other ``a``: (len(rows), *which.shape, ...)."""
    which = np.asarray(which, dtype=np.intp)
    out = np.empty((len(rows), *which.shape, *baseline.shape[1:]), dtype=baseline.dtype)
    out[...] = baseline[which]
    if len(automata):
        place = np.minimum(np.searchsorted(automata, which), len(automata) - 1)
        held = automata[place] == which
        out[:, held] = rows[:, place[held]]
    return out


def differing(rows: np.ndarray, baseline: np.ndarray) -> np.ndarray:
    """The automata (the second axis of ``rows`` (n, automata, ...)) whose values differ bit for
    bit from ``baseline`` (automata, ...) in some row, increasing (a -0.0 or a NaN differs as
    its bits do)."""
    bits = f"u{rows.dtype.itemsize}"
    held = np.ascontiguousarray(rows).view(bits)
    base = np.ascontiguousarray(baseline).view(bits)
    return np.flatnonzero((held != base).reshape(len(held), held.shape[1], -1).any(axis=(0, 2)))


class Compressor:
    """A series' sums (block rows, automata, ...), given block by block (:meth:`add`) or task
    run by task run as the changes of the C's totals (:meth:`given`), into :class:`Compressed`
    (the first row given is the baseline; the differing automata are kept, the others are the
    baseline at every row by construction)."""

    def __init__(self) -> None:
        self.baseline: np.ndarray | None = None
        self._blocks: list[tuple[int, np.ndarray, np.ndarray]] = []
        #: the task runs given one by one: their count, each change (task run, automata,
        #: their sums from then on) and every automaton's sums after the last one
        self._given = 0
        self._changes: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._current: np.ndarray | None = None

    def add(self, first: int, sums: np.ndarray) -> None:
        """Task runs ``first``, ``first + 1``, ... of the sums ``sums`` (rows, automata, ...)."""
        if not len(sums):
            return
        if self.baseline is None:
            self.baseline = sums[0].copy()
        automata = differing(sums, self.baseline)
        self._blocks.append((first, automata, sums[:, automata].copy()))

    def given(self, totals: np.ndarray, automata: np.ndarray | None) -> None:
        """The next task run's sums of every automaton (``totals`` (automata, ...), read now),
        of which only ``automata`` (an integer array) may differ from the previous task
        run's (None: any): only the changes are kept, so a task run costs what it updated."""
        row, self._given = self._given, self._given + 1
        if self._current is None:
            self.baseline, self._current = totals.copy(), totals.copy()
            return
        if automata is None:
            automata = np.arange(len(totals))
        sums = totals[automata]
        changed = (sums != self._current[automata]).reshape(len(automata), -1).any(axis=1)
        if changed.any():
            self._changes.append((row, automata[changed], sums[changed]))
            self._current[automata[changed]] = sums[changed]

    def compressed(self, iterations: int) -> Compressed | None:
        """The series of ``iterations`` task runs (None: no block given)."""
        if self.baseline is None:
            return None
        union = reduce(np.union1d, (a for _, a, _ in (*self._blocks, *self._changes)),
                       np.zeros(0, np.intp))
        union = union.astype(np.intp)
        held = Compressed(self.baseline, union, np.zeros((iterations, 0), dtype=np.int64))
        rows = np.empty((iterations, len(union), *self.baseline.shape[1:]), dtype=np.int64)
        rows[...] = self.baseline[union]
        for first, automata, values in self._blocks:
            rows[first:first + len(values), np.searchsorted(union, automata)] = values
        if self._changes:
            self._fill_changes(rows, union)
        held.rows = rows
        return held

    def _fill_changes(self, rows: np.ndarray, union: np.ndarray) -> None:
        """Write the changes given task run by task run into ``rows`` (the columns of
        ``union``): each written once at its own task run, then held until the next change of
        its automaton (a forward fill by the last changed task run, so the time is linear in
        the task runs however often an automaton changes); rows from the last task run given on
        keep the baseline."""
        given = min(self._given, len(rows))
        last = np.full((given, len(union)), -1, dtype=np.intp)
        for row, automata, values in self._changes:
            if row < given:
                columns = np.searchsorted(union, automata)
                rows[row, columns] = values
                last[row, columns] = row
        np.maximum.accumulate(last, axis=0, out=last)
        at, columns = np.nonzero(last >= 0)
        rows[at, columns] = rows[last[at, columns], columns]


@record
class SubsetSums:
    """The subset automata's recorded series of a group of runs in the sparse layout."""

    own: dict[str, Compressed]  # OWN name -> its sums
    events: dict[str, np.ndarray]  # EVENTS name -> (iterations, runs, event automata)
    runs: int  # the group's (its event estimates' second axis, even with none recorded)

    def truncate(self, iterations: int) -> SubsetSums:
        return SubsetSums({k: v.truncate(iterations) for k, v in self.own.items()},
                          {k: v[:iterations] for k, v in self.events.items()}, self.runs)


def merge(parts: list[SubsetSums]) -> SubsetSums:
    """Groups of runs (in run order, truncated to the same iterations) as one: the sums added
    (exact in any order), the runs' event estimates side by side."""
    own = {}
    for name in dict.fromkeys(k for p in parts for k in p.own):
        held = [p.own[name] for p in parts if name in p.own]
        union = reduce(np.union1d, (c.automata for c in held)).astype(np.intp)
        own[name] = Compressed(np.sum([c.baseline for c in held], axis=0), union,
                               np.sum([c.at(union) for c in held], axis=0))
    events = {}
    for name in dict.fromkeys(k for p in parts for k in p.events):
        # a group stopped before its first block has none (then no group has a task run)
        ref = next(p.events[name] for p in parts if name in p.events)
        events[name] = np.concatenate(
            [p.events[name] if name in p.events
             else np.zeros((0, p.runs, *ref.shape[2:]), dtype=ref.dtype) for p in parts], axis=1)
    return SubsetSums(own, events, sum(p.runs for p in parts))
