"""The recorded series of the task runs in C, summed exactly over the runs.

For the machines the lockstep kernel simulates (:func:`hgdl.runtime.kernel.unsupported`), every
series of :meth:`hgdl.runtime.series.Series.statistics` is computed by ``hlsa_block_series``
(``series_kernel.c``), operation for operation as numpy computes it, and added straight into the
exact integer sums of :func:`hgdl.runtime.accumulation.quantize_sum` (values at multiples of
2^-40, counts as integers): no series array is ever made.  A simulation calls it once per task
run, on the live learning arrays (:meth:`BlockSeries.row`; no copy of them is buffered), and
only the automata the table kernel says it updated (``Kernel.touched``: the event automata of
the positions it executed, the subset automata of the derivation) are recomputed: the series of
each automaton alone move their totals over the runs by the exact integer change of its values,
and the estimates the other series read are kept from the previous task run.  After a task run
left to numpy, and for a block of snapshots given whole (:meth:`BlockSeries.__call__`), every
automaton is recomputed.  Python computes the base-2 logarithms the entropies need (one
:func:`hgdl.theory.logarithm.log2` call per task run, on the values of the recomputed automata,
1 in place of a value that is not > 0, whose logarithm is never read: the logarithms of
:func:`hgdl.theory.entropy.plogp`, so ``p log2 p`` is its bit for bit) and the binary
entropy of the issued command's reliability (``issued_command_entropy``, once per block) from
the reliabilities the C returns.  The entropies in the believed state and the command terms
(:data:`hgdl.runtime.entropies.TERMS`) are computed only when the series asks for them
(``Series.terms``, the dimension ``D_TERMS``).

The step of the derivation's mass in :func:`hgdl.theory.entropy.derivation_terms` is a product
with a 0/1 matrix (``flow @ moves``) whose summation order is the linear-algebra library's; with at
most two productions leading to any nonterminal the order cannot matter, so the C applies to those
grammars only (:func:`unsupported`); the others keep numpy's series (same results, slower).
"""

from __future__ import annotations

import operator
from typing import TYPE_CHECKING

import numpy as np

from hgdl.runtime.accumulation import quantize_sum
from hgdl.runtime.subset_series import DERIVED, Compressor
from hgdl.theory.entropy import binary_entropy
from hgdl.theory.logarithm import log2

if TYPE_CHECKING:
    from hgdl.runtime.entropies import EntropyLayout
    from hgdl.runtime.kernel import Kernel, Library
    from hgdl.runtime.program import Program
    from hgdl.runtime.series import Series

__all__ = ["BlockSeries", "block_series", "unsupported"]

#: the series numpy computes from what the C returns
_ISSUED = "issued_command_entropy"
#: the largest number of productions leading to one nonterminal the C sums in any order
_MOST_INCOMING = 2


def _enums() -> tuple[dict[str, int], ...]:
    from hgdl.runtime.kernel import _C_SOURCE, _enum
    from hgdl.runtime.kernel import POINTERS as KERNEL

    return (_enum(_C_SOURCE, "block_dimension"), _enum(_C_SOURCE, "block_pointer"),
            _enum(_C_SOURCE, "statistic"), KERNEL, _enum(_C_SOURCE, "block_outcome"))


DIMENSIONS, POINTERS, STATISTICS, KERNEL_POINTERS, OUTCOMES = _enums()
#: the series' pointers to the task run's arrays and the table kernel's pointers to the same
#: arrays (Kernel.task_run), when the kernel ran the task run
_FROM_KERNEL = (("K_TASKS", "TASKS"), ("K_SPENT", "SPENT"), ("K_TRUE", "TRUE_STATE"),
                ("K_COMMAND", "ISSUED"), ("K_BELIEVED", "BELIEVED"),
                ("K_TOUCHED_APPLIED", "APPLIED"), ("K_TOUCHED_AUTOMATA", "AUTOMATA"))
#: the snapshot's learning arrays (Lockstep.snapshot, float64 each) and their pointers
_LEARNING_NAMES = ("bp", "br", "bn", "bu", "tp", "tr", "tu")
_LEARNING_KEYS = tuple("K_" + name.upper() for name in _LEARNING_NAMES)


def unsupported(series: Series) -> str | None:
    """Why the C does not compute ``series``' statistics (None: it does); the machine must be
    one the kernel simulates."""
    following = series.program.production_next
    incoming = np.bincount(following[following >= 0], minlength=1)
    if incoming.max(initial=0) > _MOST_INCOMING:
        return (f"more than {_MOST_INCOMING} productions lead to one nonterminal (the order "
                "of their sum is the linear-algebra library's)")
    return None


def _sequential(program: Program, lay: EntropyLayout, derived: bool = True) -> int:
    """Which of numpy's sums are made in order rather than pairwise (bits of ``D_SEQUENTIAL``).

    ``np.sum`` over the last axis is pairwise when that axis is innermost in the array's memory
    layout, in order otherwise, and the layout of a product of fancy-indexed arrays is numpy's
    choice: asked of numpy here, with the expressions of
    :func:`hgdl.theory.entropy.derivation_terms` (bits 0-2: ``mass[..., premise] * choice``,
    ``flow * h``, ``np.where(ends, good, 0.0)``), of :func:`hgdl.runtime.entropies.
    entropy_measures` (bit 3: the events of each production) and of
    :func:`hgdl.runtime.hlsa.production_estimates_of` (bit 4: the production's event costs) on
    a small block of the same shapes (bit 4 only where the C computes the productions' C:
    ``derived``, not in the sparse layout of the subset automata).
    """
    lead = (2, 3)
    n_nt, n_p = lay.start.shape[-1], len(lay.premise)
    mass = np.ones(lead + lay.start.shape) @ np.eye(n_nt)
    p = np.ones(lead + (1, n_p))
    flow = mass[..., lay.premise] * p
    good = mass[..., lay.premise] * p * p
    valid = lay.events >= 0
    h_pick = np.ones(lead + (max(len(program.machine.events), 1),))
    ev = np.where(valid, lay.events, 0)
    c_e = np.ones(lead + (program.bottom.mask.shape[0],))
    if derived:
        idx = program.top_event_automata
        gathered = np.where(idx >= 0, np.take(c_e, np.where(idx >= 0, idx, 0), axis=-1), 0.0)
    else:
        gathered = np.zeros(1)
    terms = (
        mass[..., lay.premise] * -p, flow * p, np.where(lay.following < 0, good, 0.0),
        np.where(valid, h_pick[..., ev], 0.0), gathered,
    )
    return sum(1 << bit for bit, term in enumerate(terms)
               if term.shape[-1] > 1 and not term.flags.c_contiguous)


class BlockSeries:
    """``hlsa_block_series`` bound to one lockstep group's series (:class:`Series`)."""

    def __init__(self, library: Library, series: Series, runs: int,
                 kernel: Kernel | None = None) -> None:
        """``kernel``: the table kernel simulating the group (its ``touched`` says what each
        task run updated), or None (every automaton is computed at every task run)."""
        self.function, self.changes = library.block_series, library.block_changes
        self.kernel = kernel
        self._held: dict[str, np.ndarray] = {}
        prog, lay = series.program, series.entropy_layout
        self.runs = runs
        ab, kb = prog.bottom.mask.shape
        at, kt = prog.top.mask.shape
        events, commands = len(prog.machine.events), len(prog.machine.commands)
        keys = lay.keys if lay.state_key is not None else 0
        self.regret = series.regret_table is not None
        shapes: dict[str, tuple[int, ...]] = {
            "ALGORITHM_PROBABILITY": (ab, kb), "ALGORITHM_RELIABILITY": (ab, kb),
            "ALGORITHM_COST_FUNCTION": (ab, kb), "EVENT_RELIABILITY": (ab,),
            "EVENT_COST": (ab,), "EVENT_ENTROPY": (ab,), "PRODUCTION_PROBABILITY": (at, kt),
            "PRODUCTION_RELIABILITY": (at, kt), "PRODUCTION_COST": (at, kt),
            "PRODUCTION_COST_FUNCTION": (at, kt), "ALGORITHM_OBSERVATIONS": (ab, kb),
            "EVENT_UPDATES": (ab,), "SUBSET_UPDATES": (at,), "TASK_COST": (),
            "TASK_COST_FUNCTION": (), "TASK_ENTROPY": (),
        }
        #: the entropies in the believed state and the command terms (entropies.TERMS)
        self.terms = series.terms
        if self.terms:
            shapes.update({
                "EVENT_ENTROPY_BELIEVED": (events,), "COMMAND_TASK_EQUIVOCATION": (commands,),
                "COMMAND_MEAN_TASK_ENTROPY": (commands,), "COMMAND_RELIABILITY": (commands,),
            })
        if series.sparse:  # derived from the event estimates when read (subset_series)
            for name in DERIVED:
                del shapes[name.upper()]
        if keys:
            shapes["STATE_COMMAND_OCCUPANCY"] = (keys, commands)
        if self.regret:
            shapes["TASK_TRUE_COST_FUNCTION"] = ()
            shapes["TRUE_STATE_OCCUPANCY"] = (prog.n_states,)
        assert set(shapes) <= set(STATISTICS), set(shapes) - set(STATISTICS)
        #: name -> (C index or -1 for numpy's, shape per run), in Series.statistics' order
        self.shapes: dict[str, tuple[int, tuple[int, ...]]] = {}
        for key in sorted(shapes, key=STATISTICS.__getitem__):
            self.shapes[key.lower()] = (STATISTICS[key], shapes[key])
            if key == "COMMAND_RELIABILITY":
                self.shapes[_ISSUED] = (-1, ())
        self.dims = np.zeros(len(DIMENSIONS), dtype=np.int64)
        for key, value in {
            "D_RUNS": runs, "D_AB": ab, "D_KB": kb, "D_AT": at, "D_KT": kt,
            "D_LP": prog.production_events.shape[1], "D_E": events, "D_S": prog.n_states,
            "D_NC": commands, "D_NN": len(prog.nonterminals), "D_P": len(prog.production_slot),
            "D_STEPS": lay.steps, "D_KEYS": keys, "D_REGRET": int(self.regret),
            "D_ALL_DIRECT": int(prog.direct.all()),
            "D_SEQUENTIAL": _sequential(prog, lay, not series.sparse),
            "D_TERMS": int(self.terms), "D_DERIVED": int(not series.sparse),
        }.items():
            self.dims[DIMENSIONS[key]] = value
        #: kept from task run to task run: the event estimates, top p log2 p and production
        #: estimates that follow from the automata's rows
        #: (the production estimates only where the C computes them: not in the sparse layout)
        production = 1 if series.sparse else at * kt
        self._kept = {key: np.zeros((runs, width)) for key, width in (
            ("K_EVENT_R", ab), ("K_EVENT_C", ab), ("K_EVENT_H", ab), ("K_TOP_PLOGP", at * kt),
            ("K_BINARY_H", ab * kb), ("K_PRODUCTION_R", production),
            ("K_PRODUCTION_C", production))}
        #: each run's quantized values of the automata's own series (bottom: p, R, J, n of the
        #: algorithms, R(e|x), C(e|x), H(e|x), updates; top: p, R, C, J of the productions,
        #: updates; only p and the updates in the sparse layout) and their totals over the runs
        local = 4 * ab * kb + 4 * ab + (1 if series.sparse else 4) * at * kt + at
        self._kept["K_LAST_Q"] = np.zeros((runs, local), dtype=np.int64)
        self._kept["K_TOTALS"] = np.zeros(local, dtype=np.int64)
        #: the sparse layout's own series of the subset automata on the row API: not summed
        #: into every row, but given to their compressors (:meth:`track`) from the C's totals
        #: (automaton a's p and updates after the bottom automata's values: the C's top_at),
        #: listing the automata the task run recomputed
        top = self._kept["K_TOTALS"][4 * ab * kb + 4 * ab:]
        self._totals_of = ({"production_probability": top.reshape(at, kt + 1)[:, :kt],
                            "subset_updates": top.reshape(at, kt + 1)[:, kt]}
                           if series.sparse else {})
        self._tracked: dict[str, Compressor] = {}
        #: the automata the last task run of the row API recomputed (None: every one)
        self._listed: np.ndarray | None = None
        #: whether _kept follows from a previous task run (else every automaton is computed)
        self._cached = False
        i64, f64 = np.int64, np.float64
        table = series.regret_table if self.regret else np.zeros(1)
        state_key = lay.state_key if lay.state_key is not None else np.zeros(1, dtype=i64)
        constants = {
            "K_EVENT_AUTOMATON": np.ascontiguousarray(prog.event_automaton, dtype=i64),
            "K_COST": np.ascontiguousarray(prog.bottom.cost, dtype=f64),
            # (read only where the C computes the productions' R, C, J: the dense layout)
            "K_TOP_EVENT_AUTOMATA": np.ascontiguousarray(
                np.full(1, -1) if series.sparse else prog.top_event_automata, dtype=i64),
            "K_EMPTY": np.ascontiguousarray(prog.empty_reliability, dtype=f64),
            "K_DIRECT": np.ascontiguousarray(prog.direct, dtype=np.bool_),
            "K_PRODUCTION_EVENTS": np.ascontiguousarray(lay.events, dtype=i64),
            "K_PREMISE": np.ascontiguousarray(lay.premise, dtype=i64),
            "K_SLOT": np.ascontiguousarray(lay.slot, dtype=i64),
            "K_FOLLOWING": np.ascontiguousarray(lay.following, dtype=i64),
            "K_SUBSET_AUTOMATON": np.ascontiguousarray(prog.subset_automaton, dtype=i64),
            "K_START": np.ascontiguousarray(prog.start, dtype=i64),
            "K_STATE_KEY": np.ascontiguousarray(state_key, dtype=i64),
            "K_TABLE": np.ascontiguousarray(table, dtype=f64),
        }
        self._fixed = {**constants, **self._kept}  # referenced here: their pointers stay valid
        self._pointers = np.zeros(len(POINTERS), dtype=np.uintp)
        for key, array in self._fixed.items():
            self._pointers[POINTERS[key]] = array.ctypes.data
        self._block: dict[str, np.ndarray] = {}  # the open block's sums and values (row API)
        #: the dimensions' and pointers' own addresses (the arrays stay)
        self._dims_at, self._pointers_at = self.dims.ctypes.data, self._pointers.ctypes.data
        self._issued_at = self._issued_step = 0
        self._work_rows = 0  # the rows the work arrays are set for (_rows)
        self._compact = np.zeros(0)
        self._gathering: tuple[str, ...] = ()
        #: the learning arrays of a snapshot the pointers address (read once while they are
        #: the same objects), their pointer indices, and the D_ROWS, D_L, D_TOUCHED set
        self._learning_of = operator.itemgetter(*_LEARNING_NAMES)
        self._learning: tuple[np.ndarray, ...] = ()
        self._learning_at = tuple(POINTERS[key] for key in _LEARNING_KEYS)
        self._shape_set = (-1, -1, -1)
        #: the series' pointers to the table kernel's arrays, and the kernel's (_FROM_KERNEL)
        pairs = (*_FROM_KERNEL, ("K_APPLIED", "APPLIED" if self.regret else "TASKS"))
        self._from_kernel = (np.array([POINTERS[key] for key, _ in pairs], dtype=np.intp),
                             np.array([KERNEL_POINTERS[name] for _, name in pairs],
                                      dtype=np.intp))
        #: per row of the open block: the addresses of its sums and values by statistic
        self._row_table = np.zeros((0, 2, len(STATISTICS)), dtype=np.uintp)
        self._row_table_at = 0

    def _work(self, key: str, shape: tuple[int, ...], dtype: type = np.float64) -> np.ndarray:
        """A work array of ``shape`` (rows first), reused from block to block (no new pages to
        clear at every block)."""
        held = self._held.get(key)
        if held is None or held.shape[1:] != shape[1:] or len(held) < shape[0]:
            held = self._held[key] = np.empty(shape, dtype=dtype)
        return held[: shape[0]]

    def _rows(self, raw: dict[str, np.ndarray], rows: int, touched: int | None,
              sums_at: int, values_at: int, issued_at: int) -> None:
        """The series of ``rows`` task runs of ``raw`` (rows, runs, ...) into the sums and the
        values whose C addresses per statistic (0: not asked) are at ``sums_at`` and
        ``values_at``, R(c|x) of the issued command at ``issued_at`` (rows, runs).
        ``touched``: the table kernel ran the one task run of ``raw`` and updated the applied
        algorithms and the subset automata of derivations of this length (read from its own
        arrays), or None: every automaton is computed."""
        i64, f64 = np.int64, np.float64
        pointers = self._pointers
        held: list[np.ndarray] = []  # the arrays the pointers address, alive until the calls
        # return
        learning = self._learning_of(raw)
        if len(learning) != len(self._learning) or not all(
                map(operator.is_, learning, self._learning)):
            self._learning = ()
            addressed = []
            for index, array in zip(self._learning_at, learning, strict=True):
                array = np.ascontiguousarray(array, dtype=f64)
                addressed.append(array)
                pointers[index] = array.ctypes.data
            held += addressed
            if all(map(operator.is_, addressed, learning)):  # the live arrays: addressed once
                self._learning = learning
        kernel = self.kernel
        if touched is not None and self._cached and kernel is not None:
            # the task run's arrays are the table kernel's own (Kernel.task_run): its addresses
            pointers[self._from_kernel[0]] = kernel.pointers[self._from_kernel[1]]
            width = raw["tasks"].shape[-1]
            depth = touched
            listed = kernel.automata
            self._listed = np.unique(listed[listed >= 0])
        else:
            tasks = np.ascontiguousarray(raw["tasks"], dtype=i64)
            held.append(tasks)
            pointers[POINTERS["K_TASKS"]] = tasks.ctypes.data
            for key, name, dtype in (("K_SPENT", "spent", f64), ("K_TRUE", "true", i64),
                                     ("K_COMMAND", "command", i64)):
                array = np.ascontiguousarray(raw[name], dtype=dtype)
                held.append(array)
                pointers[POINTERS[key]] = array.ctypes.data
            believed = np.ascontiguousarray(raw["believed"][..., 0], dtype=i64)
            applied = (np.ascontiguousarray(raw["applied"], dtype=i64) if self.regret
                       else tasks)
            held += [believed, applied]
            pointers[POINTERS["K_BELIEVED"]] = believed.ctypes.data
            pointers[POINTERS["K_APPLIED"]] = applied.ctypes.data
            width, depth = tasks.shape[-1], 0
            self._listed = None
        if rows != self._work_rows:  # the work arrays for this many rows (reused)
            ab, kb, at, kt = (int(self.dims[DIMENSIONS[key]])
                              for key in ("D_AB", "D_KB", "D_AT", "D_KT"))
            wb, wt = ab * kb, at * kt
            self._compact = self._work("K_COMPACT", (rows * self.runs * (3 * wb + wt),))
            self._work("K_CHANGED_BOTTOM", (rows, self.runs, ab), i64)
            self._work("K_CHANGED_TOP", (rows, self.runs, at), i64)
            self._work("K_CHANGED_ALGORITHMS", (rows, self.runs, wb), i64)
            for key in ("K_CHANGED_BOTTOM", "K_CHANGED_TOP", "K_CHANGED_ALGORITHMS",
                        "K_COMPACT"):
                pointers[POINTERS[key]] = self._held[key].ctypes.data  # where its views start
            self._work_rows = rows
        compact = self._compact
        pointers[POINTERS["K_ISSUED_RELIABILITY"]] = issued_at
        if (rows, width, depth) != self._shape_set:
            dims = self.dims
            dims[DIMENSIONS["D_ROWS"]] = rows
            dims[DIMENSIONS["D_L"]] = width
            dims[DIMENSIONS["D_TOUCHED"]] = depth
            self._shape_set = (rows, width, depth)
        count = self.changes(self._dims_at, self._pointers_at)
        logs = compact[:count]  # the logarithms of entropy.plogp, of positive values only
        log2(logs, out=logs)
        outcome = self.function(self._dims_at, self._pointers_at, sums_at, values_at)
        if outcome == OUTCOMES["NO_MEMORY"]:
            raise MemoryError("simulation kernel: no memory for the block series' scratch")
        if outcome != OUTCOMES["DONE"]:  # NOT_DERIVED: a layout's series it does not compute
            raise RuntimeError("simulation kernel: the productions' R, C and J were asked of "
                               "the block series of the sparse layout, which does not compute "
                               "them (hgdl.runtime.subset_means derives them)")
        self._cached = True

    def track(self, compressors: dict[str, Compressor]) -> None:
        """Give the sparse layout's own series of the subset automata to ``compressors`` (by
        name) task run by task run on the row API (:meth:`row`), instead of their sums in the
        blocks: a task run then costs what it recomputed, not every automaton."""
        self._tracked = {name: compressors[name] for name in self._totals_of}

    def _open(self, rows: int, gather: tuple[str, ...], tracked: bool = False
              ) -> dict[str, np.ndarray]:
        """Zeroed sums (rows, ...) of every C series (``tracked``: but those given to their
        compressors, :meth:`track`) and work arrays (rows, runs, ...) for the values of those
        in ``gather``, by name (values under ``name + "/values"``)."""
        arrays: dict[str, np.ndarray] = {}
        for name, (index, shape) in self.shapes.items():
            if index < 0:
                continue
            if not (tracked and name in self._tracked):
                arrays[name] = np.zeros((rows, *shape), dtype=np.int64)
            if name in gather:
                arrays[name + "/values"] = self._work(name, (rows, self.runs, *shape))
        arrays["/issued"] = self._work("K_ISSUED_RELIABILITY", (rows, self.runs))
        return arrays

    def _addresses(self, arrays: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
        """The C addresses of the sums and values in ``arrays`` (0: not asked), by statistic,
        and the bytes from one row to the next of each."""
        sums_at, values_at, sums_step, values_step = (
            np.zeros(len(STATISTICS), dtype=np.uintp) for _ in range(4))
        for name, (index, _) in self.shapes.items():
            if index < 0:
                continue
            total, values = arrays.get(name), arrays.get(name + "/values")
            if total is not None:  # (else not summed: the C skips a null address)
                sums_at[index], sums_step[index] = total.ctypes.data, total.strides[0]
            if values is not None:
                values_at[index], values_step[index] = values.ctypes.data, values.strides[0]
        return sums_at, values_at, sums_step, values_step

    def _close(self, arrays: dict[str, np.ndarray], rows: int, gather: tuple[str, ...]
               ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The sums of the first ``rows`` rows in Series.statistics' order (the issued
        command's entropy numpy's, from the C's R(c|x)), and the values of ``gather``."""
        ordered, values = {}, {}
        for name, (index, _) in self.shapes.items():
            if index < 0:  # the issued command's entropy (recorded with the terms only)
                entropy = binary_entropy(arrays["/issued"][:rows])
                ordered[name] = quantize_sum(entropy, name, axis=1)
                if name in gather:
                    values[name] = entropy
                continue
            if name in arrays:
                ordered[name] = arrays[name][:rows]
            if name in gather:
                values[name] = arrays[name + "/values"][:rows]
        return ordered, values

    def __call__(
        self, raw: dict[str, np.ndarray], gather: tuple[str, ...] = ()
    ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The sums over runs of every series of a block given whole (``raw``: the snapshots'
        arrays, shape (rows, runs, ...)) as :func:`quantize_sum` gives them, (rows, ...) int64
        each, and the per-run values (rows, runs, ...) of the series named in ``gather`` (valid
        until the next call: their arrays are reused).  Every automaton is computed."""
        rows = len(raw["bp"])
        arrays = self._open(rows, gather)
        sums_at, values_at, _, _ = self._addresses(arrays)
        self._rows(raw, rows, None, sums_at.ctypes.data, values_at.ctypes.data,
                   arrays["/issued"].ctypes.data)
        return self._close(arrays, rows, gather)

    # the row API (hgdl.runtime.accumulation.RowSums): one call per task run, on the live arrays
    def row_bytes(self, gather: tuple[str, ...]) -> int:
        """The bytes one task run of a block holds: the values of ``gather``, R(c|x), and the
        sums of every series."""
        widths = [int(np.prod(shape)) for name, (index, shape) in self.shapes.items()
                  if index >= 0 and name in gather]
        sums = sum(int(np.prod(shape)) for name, (index, shape) in self.shapes.items()
                   if index >= 0 and name not in self._tracked)
        return 8 * self.runs * (1 + sum(widths)) + 8 * sums

    def begin(self, rows: int, gather: tuple[str, ...]) -> None:
        """Open a block of at most ``rows`` task runs."""
        self._block = self._open(rows, gather, tracked=True)
        self._gathering = gather
        sums_at, values_at, sums_step, values_step = self._addresses(self._block)
        steps = np.arange(rows, dtype=np.uintp)[:, None]
        table = np.empty((rows, 2, len(STATISTICS)), dtype=np.uintp)
        np.add(sums_at, sums_step * steps, out=table[:, 0])  # 0 stays 0 (step 0)
        np.add(values_at, values_step * steps, out=table[:, 1])
        self._row_table, self._row_table_at = table, table.ctypes.data
        issued = self._block["/issued"]
        self._issued_at, self._issued_step = issued.ctypes.data, issued.strides[0]

    def row(self, row: int, raw: dict[str, np.ndarray]) -> None:
        """Add task run ``row`` of the open block: ``raw`` is the lockstep's snapshot of it (the
        live arrays); what the table kernel updated is the kernel's (``Kernel.touched``)."""
        at = self._row_table_at + row * self._row_table.strides[0]
        touched = self.kernel.touched if self.kernel is not None else None
        self._rows(raw, 1, touched, at, at + self._row_table.strides[1],
                   self._issued_at + self._issued_step * row)
        for name, compressor in self._tracked.items():
            compressor.given(self._totals_of[name], self._listed)
        # (the C reads one row of the live arrays: they need no leading axis)

    def end(self, rows: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Close the block after ``rows`` task runs: its sums and gathered values."""
        return self._close(self._block, rows, self._gathering)


def block_series(kernel: Kernel | None, series: Series, runs: int) -> BlockSeries | None:
    """The C series for a lockstep group simulated by ``kernel`` (None: numpy's)."""
    if kernel is None or unsupported(series) is not None:
        return None
    return BlockSeries(kernel.library, series, runs, kernel)
