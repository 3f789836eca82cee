"""The spread across runs of the headline series: standard deviation, quantiles, sample functions.

Means over runs hide bimodal outcomes (the furnace's runs settle on one task or the other), so
the simulation also keeps, for a few headline series, every run's value at every iteration
(gathered in run order, whatever ``jobs`` is) and reduces them to

- the standard deviation over runs (population, ``ddof=0``; 0 for one run), and
- the quantiles :data:`QUANTILES` (numpy's default linear interpolation),

per iteration, plus the whole series of the first few runs (sample functions).  Because the
per-run values are the same numbers in the same order whatever the split into processes, these
are bit-identical across ``jobs`` like the means.

Headline series (:data:`SPREAD_SERIES`): the J of the task each run chose
(``task_cost_function``), each run's cumulative success rate (successes in task runs 1..n,
divided by n), and every automaton's action probabilities (``algorithm_probability``,
``production_probability``), the curves the plots draw.

Memory: while simulating, ``8 * iterations * runs * W`` bytes, where
W = 1 + (bottom automata x algorithms) + (top automata x productions), plus one byte per run and
iteration for success (:func:`gather_bytes`).  Above :data:`BUDGET` bytes only the task series are
gathered (the probabilities' spread is left out; ``spread.series`` in the JSON lists what is
there), and if even they exceed it, nothing.  What the results keep
is 6 x W x iterations floats (std and five quantiles) plus the sample functions.  The peak,
reduction and worker processes included, is :func:`hgdl.runtime.memory.spread_bytes`, part of
the memory check made before simulating.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hgdl.records import record
from hgdl.runtime.program import Program

#: the quantiles kept per iteration (fractions)
QUANTILES: tuple[float, ...] = (0.05, 0.25, 0.5, 0.75, 0.95)
#: series gathered per run (names of :meth:`Lockstep.statistics`) besides ``task_success``
TASK_SERIES: tuple[str, ...] = ("task_cost_function",)
PROBABILITY_SERIES: tuple[str, ...] = ("algorithm_probability", "production_probability")
SPREAD_SERIES: tuple[str, ...] = TASK_SERIES + PROBABILITY_SERIES
#: per-run success of each task run (bool), from which the cumulative success rate is derived
SUCCESS = "task_success"
#: the spread of each run's cumulative success rate
CUMULATIVE_SUCCESS = "cumulative_success"
#: largest gathering (bytes) for which the probabilities' spread is kept
BUDGET = 512 * 2**20
#: iterations reduced at once (bounds the temporary copies np.quantile makes)
_BLOCK = 64


def width(program: Program, name: str) -> int:
    """Values per run and iteration of series ``name``."""
    if name == "algorithm_probability":
        return int(program.bottom.mask.size)
    if name == "production_probability":
        return int(program.top.mask.size)
    return 1


def gather_bytes(program: Program, runs: int, iterations: int, names: tuple[str, ...]) -> int:
    """Bytes held while simulating to gather ``names`` (float64) and success (one byte)."""
    w = sum(width(program, n) for n in names)
    return runs * iterations * (8 * w + 1)


def gathered_series(program: Program, runs: int, iterations: int) -> tuple[str, ...]:
    """The series to gather: all of :data:`SPREAD_SERIES` within :data:`BUDGET`, else the task
    series only, and none if even they exceed it."""
    if gather_bytes(program, runs, iterations, SPREAD_SERIES) <= BUDGET:
        return SPREAD_SERIES
    if gather_bytes(program, runs, iterations, TASK_SERIES) <= BUDGET:
        return TASK_SERIES
    return ()


@record
class Spread:
    """The spread over runs of one series, per iteration.

    Attributes:
        std: (iterations, ...) standard deviation over runs (ddof=0).
        quantiles: (len(QUANTILES), iterations, ...) the quantiles :data:`QUANTILES`.
    """

    std: np.ndarray
    quantiles: np.ndarray

    def quantile(self, q: float) -> np.ndarray:
        """The series of quantile ``q`` (one of :data:`QUANTILES`)."""
        return self.quantiles[QUANTILES.index(q)]


def quantiles_of(values: np.ndarray) -> np.ndarray:
    """``np.quantile(values, QUANTILES, axis=1)`` (the default linear interpolation), the same
    bits: the order statistics from one sort (faster than numpy's partition over a middle axis),
    then numpy's interpolation ``a + (b - a) t``, or ``b - (b - a)(1 - t)`` where t >= 1/2, and
    NaN where a slice holds one.  A slice whose runs all hold the same finite value (the same
    bits: an automaton no run visited), -0.0 aside, has that value as every quantile (``a + 0
    t`` and ``a - 0 (1 - t)`` are ``a``), without a sort; the others are sorted and interpolated
    alone (each slice's figures are its own), but for a slice holding both -0.0 and +0.0: which
    of the two numpy's partition puts at an order statistic is numpy's own, so that slice's
    quantiles are np.quantile's."""
    its, n = values.shape[:2]
    flat = np.ascontiguousarray(values.reshape(its, n, -1), dtype=np.float64)
    first = flat[:, 0]
    constant = (flat.view(np.int64) == first.view(np.int64)[:, None]).all(axis=1)
    constant &= np.isfinite(first) & ~((first == 0.0) & np.signbit(first))  # -0.0 + 0.0 is 0.0
    out = np.empty((len(QUANTILES), *first.shape))
    out[:] = first
    varying = ~constant
    if varying.any():
        columns = flat.transpose(1, 0, 2)[:, varying]  # (runs, slices)
        out[:, varying] = _interpolated(np.sort(columns, axis=0))
        zero = columns == 0.0
        if zero.any():
            negative = np.signbit(columns)
            mixed = np.zeros_like(varying)
            mixed[varying] = (zero & negative).any(axis=0) & (zero & ~negative).any(axis=0)
            if mixed.any():
                _numpy_quantiles(flat, mixed, out)
    return out.reshape((len(QUANTILES), its, *values.shape[2:]))


def _numpy_quantiles(flat: np.ndarray, where: np.ndarray, out: np.ndarray) -> None:
    """out[:, i, w] = np.quantile(flat[i, :, w], QUANTILES) where ``where`` (its, W) holds."""
    at, slot = np.nonzero(where)
    out[:, at, slot] = np.quantile(flat[at, :, slot], QUANTILES, axis=1)


def _interpolated(ordered: np.ndarray) -> np.ndarray:
    """The quantiles :data:`QUANTILES` of each column of ``ordered`` (runs, slices), sorted."""
    n = len(ordered)
    virtual = (n - 1) * np.asarray(QUANTILES)
    previous = np.floor(virtual)
    following = previous + 1
    above = virtual >= n - 1  # the largest value
    previous[above] = -1
    following[above] = -1
    low, high = previous.astype(np.intp), following.astype(np.intp)
    gamma = np.asanyarray(virtual - previous, dtype=virtual.dtype)
    a, b = ordered[low], ordered[high]  # (quantiles, slices)
    t = gamma[:, None]
    diff = b - a
    out = np.add(a, diff * t)
    np.subtract(b, diff * (1 - t), out=out, where=t >= 0.5)
    nans = np.isnan(ordered[-1])
    if nans.any():
        out[:, nans] = np.nan
    return out


def spread_of(values: np.ndarray, build: bool | None = None) -> Spread:
    """The spread over axis 1 (runs) of ``values`` (iterations, runs, ...), block by block:
    ``values.std(axis=1)`` and ``np.quantile(values, QUANTILES, axis=1)`` bit for bit, in C
    (:mod:`hgdl.runtime.spread_native`) where it can be had, else numpy.

    ``build``: whether to compile the C on a cold cache (default: as the simulation kernel
    would for ``values``' runs x iterations, :func:`hgdl.runtime.kernel.build_for`)."""
    its, n = values.shape[:2]
    w = math.prod(values.shape[2:])
    std = np.empty((its, w))
    quantiles = np.empty((len(QUANTILES), its, w))
    native = values.dtype == np.float64 and values.flags.c_contiguous and n * w > 0
    function = None
    if native:
        from hgdl.runtime import spread_native
        from hgdl.runtime.kernel import build_for

        function = spread_native.load(build_for(n, its) if build is None else build)
    for start in range(0, its, _BLOCK):
        stop = start + _BLOCK
        block = values[start:stop]
        if not (function is not None and _reduce_natively(
                function, block, std[start:stop], quantiles[:, start:stop])):
            # numpy (overwrites what the C wrote)
            std[start:stop] = block.std(axis=1).reshape(len(block), w)
            quantiles[:, start:stop] = quantiles_of(block).reshape(len(QUANTILES), len(block), w)
    shape = values.shape[2:]
    return Spread(std.reshape(its, *shape), quantiles.reshape(len(QUANTILES), its, *shape))


#: doubles of the sorted copy of one group of iterations (bounds the C path's temporaries)
_ROWS = 2**19


def _reduce_natively(function: Any, block: np.ndarray, std: np.ndarray,
                     quantiles: np.ndarray) -> bool:
    """:func:`spread_of` of one block (its, runs, ...) in C, written into ``std`` (its, W) and
    ``quantiles`` (len(QUANTILES), its, W) (views of the whole series, W values per run and
    iteration); False where the C cannot be had, or some value of the block is not finite:
    the caller's numpy then gives the block (NaN payloads and infinities as numpy has them).

    The C's sums follow numpy's order for the block's shape: for W = 1 numpy reduces the
    contiguous run axis by its pairwise summation, for W > 1 it adds the runs' rows in run
    order (tests/runtime/test_spread_native.py checks both against numpy).  The slices that
    vary are sorted as contiguous rows by numpy's sort, :data:`_ROWS` doubles at a time, and
    interpolated as :func:`quantiles_of` does; a slice holding both -0.0 and +0.0 has
    np.quantile's quantiles (which zero numpy's partition puts at an order statistic)."""
    from hgdl.runtime import spread_native as c

    its, n = block.shape[:2]
    w = std.shape[1]
    flat = block.reshape(its, n, w)
    group = max(1, _ROWS // (n * w))  # iterations scanned at once
    rows = np.empty((min(its, group) * w, n))
    for start in range(0, its, group):
        stop = min(its, start + group)
        scanned = c.scan(function, flat[start:stop], std[start:stop], quantiles[:, start:stop],
                         rows)
        if scanned is None:
            return False
        kind, written = scanned
        if written:
            ordered = rows[:written]
            ordered.sort(axis=1)
            at, slot = np.nonzero(kind == c.KINDS["SORT"])
            quantiles[:, start + at, slot] = _interpolated(ordered.T)
        mixed = kind == c.KINDS["NUMPY_QUANTILE"]
        if mixed.any():
            _numpy_quantiles(flat[start:stop], mixed, quantiles[:, start:stop])
    return True


def cumulative_success(success: np.ndarray) -> np.ndarray:
    """(iterations, runs) each run's successes in task runs 1..n divided by n."""
    n = np.arange(1, success.shape[0] + 1, dtype=float)
    return np.cumsum(success, axis=0, dtype=np.int64) / n[:, None]


def reduce(
    per_run: dict[str, np.ndarray], samples: int
) -> tuple[dict[str, Spread], dict[str, np.ndarray]]:
    """Spreads and the first ``samples`` runs' series from the gathered per-run values.

    Returns (name -> Spread, name -> (iterations, samples, ...) sample functions); the success
    series appears as :data:`CUMULATIVE_SUCCESS`.
    """
    series = dict(per_run)
    if SUCCESS in series:
        series[CUMULATIVE_SUCCESS] = cumulative_success(series.pop(SUCCESS))
    spreads = {k: spread_of(v) for k, v in series.items()}
    kept = {k: v[:, :samples].copy() for k, v in series.items()} if samples > 0 else {}
    return spreads, kept
