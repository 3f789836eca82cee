"""The recorded series of a block of task runs in C, summed exactly over the runs.

For the machines the lockstep kernel simulates (:func:`hgdl.runtime.kernel.unsupported`), every
series of :meth:`hgdl.runtime.series.Series.statistics` is computed from the block's raw arrays
by ``hlsa_block_series`` (``series_kernel.c``), operation for operation as numpy computes it, and
added straight into the exact integer sums of :func:`hgdl.runtime.accumulation.quantize_sum`
(values at multiples of 2^-40, counts as integers): no series array of the block is ever made,
and Python touches the block once.  numpy computes the base-2 logarithms the entropies need
(one ``np.log2`` call per block, on the values of the automata whose probabilities or
reliabilities changed since the previous task run: the logarithms are numpy's own, so
``p log2 p`` is :func:`hgdl.theory.entropy.plogp`'s bit for bit) and the binary entropy of the
issued command's reliability (``issued_command_entropy``) from the reliabilities the C returns.
The series of each bottom automaton alone are summed by moving their totals over the runs by
the change of its values, only where its row changed (``series_kernel.c``).

The step of the derivation's mass in :func:`hgdl.theory.entropy.derivation_terms` is a product
with a 0/1 matrix (``flow @ moves``) whose summation order is the linear-algebra library's; with at
most two productions leading to any nonterminal the order cannot matter, so the C applies to those
grammars only (:func:`unsupported`); the others keep numpy's series (same results, slower).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hgdl.runtime.accumulation import quantize_sum
from hgdl.theory.entropy import binary_entropy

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


def _enums() -> tuple[dict[str, int], dict[str, int], dict[str, int]]:
    from hgdl.runtime.kernel import _C_SOURCE, _enum

    return (_enum(_C_SOURCE, "block_dimension"), _enum(_C_SOURCE, "block_pointer"),
            _enum(_C_SOURCE, "statistic"))


DIMENSIONS, POINTERS, STATISTICS = _enums()


def unsupported(series: Series) -> str | None:
    """Why the C does not compute ``series``' statistics (None: it does); the machine must be
    one the kernel simulates."""
    following = series.program.production_next
    incoming = np.bincount(following[following >= 0], minlength=1)
    if incoming.max(initial=0) > _MOST_INCOMING:
        return (f"more than {_MOST_INCOMING} productions lead to one nonterminal (the order "
                "of their sum is the linear-algebra library's)")
    return None


def _sequential(program: Program, lay: EntropyLayout) -> int:
    """Which of numpy's sums are made in order rather than pairwise (bits of ``D_SEQUENTIAL``).

    ``np.sum`` over the last axis is pairwise when that axis is innermost in the array's memory
    layout, in order otherwise, and the layout of a product of fancy-indexed arrays is numpy's
    choice: asked of numpy here, with the expressions of
    :func:`hgdl.theory.entropy.derivation_terms` (bits 0-2: ``mass[..., premise] * choice``,
    ``flow * h``, ``np.where(ends, good, 0.0)``), of :func:`hgdl.runtime.entropies.
    entropy_measures` (bit 3: the events of each production) and of
    :func:`hgdl.runtime.hlsa.production_estimates_of` (bit 4: the production's event costs) on
    a small block of the same shapes.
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
    idx = program.top_event_automata
    c_e = np.ones(lead + (program.bottom.mask.shape[0],))
    terms = (
        mass[..., lay.premise] * -p, flow * p, np.where(lay.following < 0, good, 0.0),
        np.where(valid, h_pick[..., ev], 0.0),
        np.where(idx >= 0, np.take(c_e, np.where(idx >= 0, idx, 0), axis=-1), 0.0),
    )
    return sum(1 << bit for bit, term in enumerate(terms)
               if term.shape[-1] > 1 and not term.flags.c_contiguous)


class BlockSeries:
    """``hlsa_block_series`` bound to one lockstep group's series (:class:`Series`)."""

    def __init__(self, library: Library, series: Series, runs: int) -> None:
        self.function, self.changes = library.block_series, library.block_changes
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
            "TASK_COST_FUNCTION": (), "TASK_ENTROPY": (), "EVENT_ENTROPY_BELIEVED": (events,),
            "COMMAND_TASK_EQUIVOCATION": (commands,), "COMMAND_MEAN_TASK_ENTROPY": (commands,),
            "COMMAND_RELIABILITY": (commands,),
        }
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
            "D_SEQUENTIAL": _sequential(prog, lay),
        }.items():
            self.dims[DIMENSIONS[key]] = value
        #: kept from block to block (hlsa_block_changes): the last task run's p, R and counts,
        #: and the event estimates, top p log2 p and production estimates that follow from them
        self._kept = {key: np.zeros((runs, width)) for key, width in (
            ("K_LAST_BP", ab * kb), ("K_LAST_BR", ab * kb), ("K_LAST_TP", at * kt),
            ("K_EVENT_R", ab), ("K_EVENT_C", ab), ("K_EVENT_H", ab), ("K_TOP_PLOGP", at * kt),
            ("K_LAST_BN", ab * kb), ("K_LAST_BU", ab), ("K_LAST_TR", at * kt),
            ("K_LAST_TU", at), ("K_PRODUCTION_R", at * kt), ("K_PRODUCTION_C", at * kt))}
        #: each run's quantized values of the automata's own series (bottom: p, R, J, n of the
        #: algorithms, R(e|x), C(e|x), H(e|x), updates; top: p, R, C, J of the productions,
        #: updates) and their totals over the runs
        local = 4 * ab * kb + 4 * ab + 4 * at * kt + at
        self._kept["K_LAST_Q"] = np.zeros((runs, local), dtype=np.int64)
        self._kept["K_TOTALS"] = np.zeros(local, dtype=np.int64)
        self._cached = False  # whether _kept holds a previous block's last task run
        i64, f64 = np.int64, np.float64
        table = series.regret_table if self.regret else np.zeros(1)
        state_key = lay.state_key if lay.state_key is not None else np.zeros(1, dtype=i64)
        self._constants = {
            "K_EVENT_AUTOMATON": np.ascontiguousarray(prog.event_automaton, dtype=i64),
            "K_COST": np.ascontiguousarray(prog.bottom.cost, dtype=f64),
            "K_TOP_EVENT_AUTOMATA": np.ascontiguousarray(prog.top_event_automata, dtype=i64),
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

    def _work(self, key: str, shape: tuple[int, ...], dtype: type = np.float64) -> np.ndarray:
        """A work array of ``shape`` (rows first), reused from block to block (no new pages to
        clear at every block)."""
        held = self._held.get(key)
        if held is None or held.shape[1:] != shape[1:] or len(held) < shape[0]:
            held = self._held[key] = np.empty(shape, dtype=dtype)
        return held[: shape[0]]

    def __call__(
        self, raw: dict[str, np.ndarray], gather: tuple[str, ...] = ()
    ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The sums over runs of every series of a block (``raw``: the snapshots' arrays, shape
        (rows, runs, ...)) as :func:`quantize_sum` gives them, (rows, ...) int64 each, and the
        per-run values (rows, runs, ...) of the series named in ``gather`` (valid until the next
        call: their arrays are reused)."""
        rows = len(raw["bp"])
        i64, f64 = np.int64, np.float64
        arrays: dict[str, np.ndarray] = dict(self._constants)
        for key, name, dtype in (
            ("K_BP", "bp", f64), ("K_BR", "br", f64), ("K_BN", "bn", f64), ("K_BU", "bu", f64),
            ("K_TP", "tp", f64), ("K_TR", "tr", f64), ("K_TU", "tu", f64),
            ("K_TASKS", "tasks", i64), ("K_SPENT", "spent", f64), ("K_TRUE", "true", i64),
            ("K_COMMAND", "command", i64),
        ):
            arrays[key] = np.ascontiguousarray(raw[name], dtype=dtype)
        arrays["K_BELIEVED"] = np.ascontiguousarray(raw["believed"][..., 0], dtype=i64)
        arrays["K_APPLIED"] = (np.ascontiguousarray(raw["applied"], dtype=i64) if self.regret
                               else arrays["K_TASKS"])
        ab, at = self.dims[DIMENSIONS["D_AB"]], self.dims[DIMENSIONS["D_AT"]]
        wb, wt = arrays["K_BP"][0, 0].size, arrays["K_TP"][0, 0].size
        arrays["K_CHANGED_BOTTOM"] = self._work("K_CHANGED_BOTTOM", (rows, self.runs, ab), i64)
        arrays["K_CHANGED_TOP"] = self._work("K_CHANGED_TOP", (rows, self.runs, at), i64)
        compact = arrays["K_COMPACT"] = self._work("K_COMPACT", (rows, self.runs, 3 * wb + wt))
        arrays.update(self._kept)
        issued = arrays["K_ISSUED_RELIABILITY"] = self._work("K_ISSUED_RELIABILITY",
                                                             (rows, self.runs))
        pointers = np.zeros(len(POINTERS), dtype=np.uintp)
        for key, array in arrays.items():
            pointers[POINTERS[key]] = array.ctypes.data
        sums_at = np.zeros(len(STATISTICS), dtype=np.uintp)
        values_at = np.zeros(len(STATISTICS), dtype=np.uintp)
        sums: dict[str, np.ndarray] = {}
        values: dict[str, np.ndarray] = {}
        for name, (index, shape) in self.shapes.items():
            if index < 0:
                continue
            sums[name] = np.zeros((rows, *shape), dtype=i64)
            sums_at[index] = sums[name].ctypes.data
            if name in gather:
                values[name] = self._work(name, (rows, self.runs, *shape))
                values_at[index] = values[name].ctypes.data
        dims = self.dims.copy()
        dims[DIMENSIONS["D_ROWS"]] = rows
        dims[DIMENSIONS["D_L"]] = arrays["K_TASKS"].shape[-1]
        dims[DIMENSIONS["D_CACHED"]] = int(self._cached)
        count = self.changes(dims.ctypes.data, pointers.ctypes.data)
        logs = compact.reshape(-1)[:count]  # numpy's logarithms (entropy.plogp)
        with np.errstate(divide="ignore", invalid="ignore"):
            np.log2(logs, out=logs)
        failed = self.function(dims.ctypes.data, pointers.ctypes.data, sums_at.ctypes.data,
                               values_at.ctypes.data)
        if failed:
            raise MemoryError("simulation kernel: no memory for the block series' scratch")
        for key, name in (("K_LAST_BP", "K_BP"), ("K_LAST_BR", "K_BR"), ("K_LAST_TP", "K_TP"),
                          ("K_LAST_BN", "K_BN"), ("K_LAST_BU", "K_BU"), ("K_LAST_TR", "K_TR"),
                          ("K_LAST_TU", "K_TU")):
            self._kept[key][...] = arrays[name][-1].reshape(self.runs, -1)
        self._cached = True
        entropy = binary_entropy(issued)
        ordered = {}
        for name in self.shapes:
            ordered[name] = quantize_sum(entropy, name, axis=1) if name == _ISSUED else sums[name]
        if _ISSUED in gather:
            values[_ISSUED] = entropy
        return ordered, values


def block_series(kernel: Kernel | None, series: Series, runs: int) -> BlockSeries | None:
    """The C series for a lockstep group simulated by ``kernel`` (None: numpy's)."""
    if kernel is None or unsupported(series) is not None:
        return None
    return BlockSeries(kernel.library, series, runs)
