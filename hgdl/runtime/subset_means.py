"""The mean series of the subset automata in the sparse layout, made for the automata read.

:class:`SubsetMeans` stands for one mean series (iterations, top automata, actions) or
(iterations, top automata) of :class:`hgdl.runtime.results.Results` (``means``): indexed with
the automata second (``m[:, a, k]``, ``m[:, automata, slots]``, ``m[-1]``), it makes only the
automata asked for; ``np.asarray`` (or any other ndarray attribute or method: ``max``, ``sum``,
``copy``, ``T``, ``size``, ...) makes every one, and ``np.array`` copies as numpy's protocol says.
It behaves as the dense layout's arrays, whose values are its values bit for bit:

* an own series (p, updates): the sums of :class:`hgdl.runtime.subset_series.Compressed`;
* R, C, J of the productions (5.3)/(5.5)/(5.23): each run's event estimates of each task run
  through :func:`hgdl.runtime.hlsa.production_estimates_for` (the numpy path's product in
  position order and numpy's sum over the positions), J = 1 - R + C
  (:func:`hgdl.theory.estimators.cost_function`), quantized and summed over the runs
  (:func:`hgdl.runtime.accumulation.quantize_sum`: exact integers, so in any order);

then divided by the runs as :meth:`Results.from_partial` divides every sum
(:func:`hgdl.runtime.accumulation.mean_of_sums`).
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import reduce
from typing import Any

import numpy as np

from hgdl.runtime.accumulation import mean_of_sums, quantize_sum
from hgdl.runtime.hlsa import production_chunk, production_estimates_for
from hgdl.runtime.program import Program
from hgdl.runtime.subset_series import DERIVED, OWN, SubsetSums, differing, rows_of
from hgdl.theory import estimators as est

__all__ = [
    "ByAutomata", "CompressedFinal", "FinalEstimates", "SubsetMeans", "final_estimates",
    "subset_means",
]


class _Derivation:
    """R, C and J (:data:`DERIVED`) of some automata, made together from the runs' event
    estimates (``events``' R(e|x), C(e|x), (..., runs, A_bottom)): with ``summed``, their
    sums over the runs (each task run's); the last automata asked for are kept, since the
    three series of an entry are read one after the other (``json_entries.Column``)."""

    def __init__(self, program: Program, events: Mapping[str, np.ndarray],
                 summed: bool = True) -> None:
        self.program, self.events, self.summed = program, events, summed
        self._kept: tuple[bytes, dict[str, np.ndarray]] | None = None

    def __call__(self, automata: np.ndarray, name: str) -> np.ndarray:
        key = automata.tobytes()
        if self._kept is None or self._kept[0] != key:
            self._kept = key, self._made(automata)
        return self._kept[1][name]

    def _made(self, automata: np.ndarray) -> dict[str, np.ndarray]:
        r_e, c_e = self.events["event_reliability"], self.events["event_cost"]
        lead = r_e.shape[:-1]
        kt = self.program.top.width
        step = production_chunk(self.program, lead)
        shape = (len(r_e), len(automata), kt) if self.summed else (*lead, len(automata), kt)
        out = {name: np.empty(shape, dtype=np.int64 if self.summed else np.float64)
               for name in DERIVED}
        own = np.zeros((*lead, 1, kt))  # no production is direct (subset_series.sparse)
        for first in range(0, len(automata), step):
            rows = automata[first:first + step]
            r, c = production_estimates_for(self.program, rows, r_e, c_e, own)
            for name, value in zip(DERIVED, (r, c, est.cost_function(r, c)), strict=True):
                out[name][:, first:first + step] = (
                    quantize_sum(value, name, axis=1) if self.summed else value)
        return out


class ByAutomata(np.lib.mixins.NDArrayOperatorsMixin):
    """An array whose second axis is the top automata, made for the automata read: indexed
    with the automata second (``m[:, a, k]``, ``m[:, automata, slots]``, ``m[-1]``) it makes
    only those (:meth:`_values`); ``np.asarray`` (or any other ndarray attribute or method)
    makes every one, and ``np.array`` copies as numpy's protocol says.  Arithmetic and
    comparisons (numpy's ufuncs) act on the whole array."""

    shape: tuple[int, ...]
    dtype = np.dtype(np.float64)
    _whole: np.ndarray | None = None

    @property
    def ndim(self) -> int:
        return len(self.shape)

    def __len__(self) -> int:
        return self.shape[0]

    def _values(self, automata: np.ndarray) -> np.ndarray:
        """The values of ``automata`` (an increasing integer array), on the second axis."""
        raise NotImplementedError

    def _array(self) -> np.ndarray:
        """Every automaton's values, made once and kept (what ``np.asarray`` gives)."""
        if self._whole is None:
            self._whole = self._values(np.arange(self.shape[1], dtype=np.intp))
        return self._whole

    def __array__(self, dtype: Any = None, copy: bool | None = None) -> np.ndarray:
        """numpy's array protocol, as an ndarray's: ``copy`` True a new array (``np.array``),
        None the kept one unless ``dtype`` converts it (``np.asarray``), False never a copy (an
        error where ``dtype`` needs one)."""
        whole = self._array()
        same = dtype is None or np.dtype(dtype) == whole.dtype
        if copy is False and not same:
            raise ValueError(f"the values cannot be converted to {np.dtype(dtype)} without a copy")
        return whole.astype(whole.dtype if same else dtype, copy=bool(copy) or not same)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def __getattr__(self, name: str) -> Any:
        """Every other ndarray attribute or method (``max``, ``sum``, ``copy``, ``astype``,
        ``T``, ...) as the whole array's: they behave as the dense layout's arrays."""
        if name.startswith("__") or not hasattr(np.ndarray, name):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(self._array(), name)

    def __iter__(self) -> Any:
        return iter(self._array())

    def __repr__(self) -> str:
        return repr(self._array())

    def __array_ufunc__(self, ufunc: np.ufunc, method: str, *inputs: Any, **kwargs: Any) -> Any:
        inputs = tuple(x._array() if isinstance(x, ByAutomata) else x for x in inputs)
        return getattr(ufunc, method)(*inputs, **kwargs)

    def __getitem__(self, key: Any) -> np.ndarray:
        key = key if isinstance(key, tuple) else (key,)
        if self._whole is not None or not _by_automata(key):
            return self._array()[key]  # type: ignore[no-any-return]
        which = np.arange(self.shape[1], dtype=np.intp)[key[1]]
        automata, inverse = np.unique(np.ravel(which), return_inverse=True)
        where = inverse.reshape(np.shape(which)) if np.ndim(which) else int(inverse[0])
        return self._values(automata)[(key[0], where, *key[2:])]  # type: ignore[no-any-return]


class SubsetMeans(ByAutomata):
    """One mean series of the subset automata, made when read (see the module docstring);
    ``derivation``: the one R, C and J share (None: its own)."""

    def __init__(self, program: Program, sums: SubsetSums, name: str, runs: int,
                 derivation: _Derivation | None = None) -> None:
        self.program, self.sums, self.name, self.runs = program, sums, name, runs
        self._derivation = (derivation if derivation is not None
                            else _Derivation(program, sums.events))
        at, kt = program.top.mask.shape
        # (none recorded: no task run completed)
        held = (sums.own[name].rows if name in sums.own
                else None if name in OWN else sums.events.get("event_reliability"))
        iterations = len(held) if held is not None else 0
        self.shape = ((iterations, at) if name == "subset_updates" else (iterations, at, kt))

    def _sums(self, automata: np.ndarray) -> np.ndarray:
        """The sums over the runs of ``automata`` (an increasing integer array)."""
        if not self.shape[0]:
            return np.zeros((0, len(automata), *self.shape[2:]), dtype=np.int64)
        if self.name in OWN:
            return self.sums.own[self.name].at(automata)
        return self._derivation(automata, self.name)

    def _values(self, automata: np.ndarray) -> np.ndarray:
        return mean_of_sums(self._sums(automata), self.name, self.runs)


class FinalEstimates(ByAutomata):
    """Each run's final R, C or J of the productions (5.3)/(5.5)/(5.23), (runs, A_top, K),
    made when read from the runs' final event estimates: what :meth:`Series.statistics` makes
    of every automaton in the dense layout (:func:`hgdl.runtime.hlsa.production_estimates_for`,
    the same bits whatever the automata taken), for the sparse layout's final values."""

    def __init__(self, program: Program, name: str, derivation: _Derivation) -> None:
        self.name, self._derivation = name, derivation
        self.shape = (*derivation.events["event_reliability"].shape[:-1],
                      *program.top.mask.shape)

    def _values(self, automata: np.ndarray) -> np.ndarray:
        return self._derivation(automata, self.name)


def final_estimates(program: Program, final: dict[str, np.ndarray]) -> dict[str, ByAutomata]:
    """The final values of R, C and J of every top automaton (:data:`DERIVED`) made when
    read, from ``final``'s event estimates (the sparse layout's final values hold none)."""
    derivation = _Derivation(program, final, summed=False)
    return {name: FinalEstimates(program, name, derivation) for name in DERIVED}


class CompressedFinal(ByAutomata):
    """Each run's final values of an own series of the subset automata (p, updates), (runs,
    A_top, ...), held as one row for every automaton (``baseline``, run 0's) and every run's
    rows of the automata some run's values differ from it in, bit for bit (``automata``,
    increasing; ``rows`` (runs, n, ...)): an automaton no run updated keeps its initial
    values, the same in every run, so a wide machine holds a row per automaton and the runs'
    rows of the visited ones."""

    def __init__(self, baseline: np.ndarray, automata: np.ndarray, rows: np.ndarray) -> None:
        self.baseline, self.automata, self.rows = baseline, automata, rows
        self.dtype = baseline.dtype
        self.shape = (len(rows), *baseline.shape)

    @classmethod
    def of(cls, values: np.ndarray) -> CompressedFinal:
        """``values`` (runs, A_top, ...) held so (copied: the live arrays change)."""
        automata = differing(values, values[0])
        return cls(values[0].copy(), automata, values[:, automata])

    def _values(self, automata: np.ndarray) -> np.ndarray:
        return rows_of(self.baseline, self.automata, self.rows, automata)

    def max(self, axis: Any = None, **kwargs: Any) -> Any:
        """Over the runs (``axis=0``, as ``Results.visited`` asks) from the held rows alone
        (the same bits: an automaton not held has the baseline in every run); else the whole
        array's."""
        if axis != 0 or kwargs or self._whole is not None:
            return self._array().max(axis=axis, **kwargs)
        out = self.baseline.copy()
        if len(self.automata) and len(self.rows):
            out[self.automata] = self.rows.max(axis=0)
        return out

    @staticmethod
    def joined(parts: list[CompressedFinal]) -> CompressedFinal:
        """Groups of runs (in run order) as one: the automata held by any group, or whose
        baseline differs from the first group's."""
        first = parts[0].baseline
        held = [p.automata for p in parts]
        held += [differing(p.baseline[None], first) for p in parts[1:]]
        automata = reduce(np.union1d, held, np.zeros(0, np.intp)).astype(np.intp)
        return CompressedFinal(first, automata,
                         np.concatenate([p._values(automata) for p in parts]))


def _by_automata(key: tuple[Any, ...]) -> bool:
    """Whether ``key`` picks automata by an integer, a slice or an integer array on the second
    axis (else every automaton is made and indexed as numpy does)."""
    if len(key) < 2 or any(k is Ellipsis or k is None for k in key):
        return False
    which = key[1]
    return isinstance(which, int | np.integer | slice) or (
        isinstance(which, np.ndarray) and which.dtype.kind in "iu")


def subset_means(program: Program, sums: SubsetSums, runs: int) -> dict[str, SubsetMeans]:
    """The mean series of the subset automata by name (every one of OWN and DERIVED)."""
    derivation = _Derivation(program, sums.events)
    return {name: SubsetMeans(program, sums, name, runs, derivation)
            for name in (*OWN, *DERIVED)}
