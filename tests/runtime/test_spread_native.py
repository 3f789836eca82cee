"""The spread over runs in C (hgdl.runtime.spread_native) and its numpy path against numpy's own
``values.std(axis=1)`` and ``np.quantile(values, QUANTILES, axis=1)``, bit for bit (compared as
int64), on every shape the simulation gathers: task series (iterations, runs), probability
series (iterations, runs, A, K) with one value per run (W = 1) or several."""

from __future__ import annotations

import shutil
import warnings

import numpy as np
import pytest

from hgdl import native
from hgdl.runtime import spread as spr
from hgdl.runtime import spread_native

HAS_COMPILER = shutil.which(native.compiler()) is not None


def _expected(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    with np.errstate(invalid="ignore", over="ignore"):
        return values.std(axis=1), np.quantile(values, spr.QUANTILES, axis=1)


def _same(got: np.ndarray, expected: np.ndarray) -> bool:
    return got.shape == expected.shape and np.array_equal(got.view(np.int64),
                                                          expected.view(np.int64))


@pytest.fixture(params=["c", "numpy"])
def path(request, monkeypatch):
    """The C path (its library built, else the test is skipped) or the numpy path."""
    if request.param == "c":
        if not HAS_COMPILER:
            pytest.skip("no C compiler")
        monkeypatch.delenv("HGDL_KERNEL", raising=False)
        assert spread_native.load(True) is not None
    else:
        monkeypatch.setenv("HGDL_KERNEL", "0")
        assert spread_native.load(True) is None
    return request.param


def _spread(values: np.ndarray) -> spr.Spread:
    with np.errstate(invalid="ignore", over="ignore"):
        return spr.spread_of(values, build=True)


def _check(values: np.ndarray, label: object) -> None:
    std, quantiles = _expected(values)
    got = _spread(values)
    assert _same(got.std, std), ("std", label, values.shape)
    assert _same(got.quantiles, quantiles), ("quantiles", label, values.shape)


def _random_values(rng: np.random.Generator, trial: int) -> np.ndarray:
    its = int(rng.integers(1, 5))
    runs = int(rng.choice([1, 2, 7, 8, 9, 16, 127, 128, 129, 200, 257]))
    shape = [its, runs] + [int(rng.integers(1, 4)) for _ in range(int(rng.integers(0, 3)))]
    values = rng.random(shape) * 10.0 ** rng.integers(-3, 4, shape)
    if trial % 3 == 0:
        values = np.round(values, 1)  # ties
    if trial % 4 == 0:  # constant slices (an automaton no run visited) beside varying ones
        values[...] = values[:, :1]
        if len(shape) > 2:
            varying = rng.random(shape[2:]) < 0.5
            values[:, :, varying] = rng.random((its, runs, int(varying.sum())))
    if trial % 5 == 0:  # zeros of both signs
        zeros = rng.random(shape) < 0.4
        values[zeros] = np.where(rng.random(shape) < 0.5, -0.0, 0.0)[zeros]
    if trial % 6 == 0:  # all -0.0 in a slice
        values[0] = -0.0
    if trial % 7 == 0:
        values[tuple(int(rng.integers(0, s)) for s in shape)] = np.nan
    if trial % 11 == 0:
        values[-1] = np.inf
    if trial % 13 == 0:
        values[tuple(int(rng.integers(0, s)) for s in shape)] = -np.inf
    return values


def test_random_shapes_are_numpys_bit_for_bit(path):
    rng = np.random.default_rng(12)
    for trial in range(400):
        _check(_random_values(rng, trial), trial)


def _pairwise(a: list[float]) -> float:
    """numpy's pairwise summation (loops_utils.h.src), in Python."""
    n = len(a)
    if n < 8:
        res = -0.0
        for x in a:
            res += x
        return res
    if n <= 128:
        r = list(a[:8])
        i = 8
        while i < n - n % 8:
            for k in range(8):
                r[k] += a[i + k]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for x in a[i:]:
            res += x
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise(a[:n2]) + _pairwise(a[n2:])


def _in_order(a: list[float]) -> float:
    total = 0.0
    for x in a:
        total += x
    return total


def _std(a: list[float], add) -> float:
    n = len(a)
    mean = (0.0 + add(a)) / n
    return float(np.sqrt((0.0 + add([(x - mean) * (x - mean) for x in a])) / n))


@pytest.mark.parametrize("runs", [9, 130, 1000])
def test_the_summation_order_is_numpys_for_each_shape(path, runs):
    """Values whose pairwise and in-order sums differ: W = 1 must be numpy's pairwise sum over
    the runs, W > 1 the in-order sum of the rows (what numpy gives for each shape, checked
    here against both emulations, so that a C path with the other order fails)."""
    for seed in range(200):  # the first values (fixed seeds) whose two orders differ
        rng = np.random.default_rng(seed)
        column = (rng.random(runs) * 10.0 ** rng.integers(-6, 7, runs)).tolist()
        pairwise, in_order = _std(column, _pairwise), _std(column, _in_order)
        if pairwise != in_order:
            break
    assert pairwise != in_order  # the values tell the two orders apart
    task = np.array(column)[None, :]  # (1, runs): W = 1
    assert task.std(axis=1)[0] == pairwise
    assert _spread(task).std[0] == pairwise
    assert _spread(task[:, :, None, None]).std[0, 0, 0] == pairwise
    probability = np.stack([column, column[::-1]], axis=1)[None]  # (1, runs, 2): W = 2
    assert probability.std(axis=1)[0, 0] == in_order
    assert _spread(probability).std[0, 0] == in_order
    assert _spread(probability[:, :, :, None]).std[0, 0, 0] == in_order
    _check(task, runs)
    _check(probability, runs)


def test_blocks_and_groups_of_iterations(path, monkeypatch):
    """More iterations than a block, and the C's groups of iterations (rows of the sort) of
    one iteration: the same bits."""
    rng = np.random.default_rng(3)
    values = rng.random((spr._BLOCK * 2 + 5, 50, 3, 2))
    values[:, :, 1] = 0.25  # constant slices between varying ones
    values[::3, :, 2, 1] = -0.0
    values[1::3, :7, 2, 1] = 0.0  # both zeros in some slices
    _check(values, "blocks")
    monkeypatch.setattr(spr, "_ROWS", 1)
    _check(values, "groups")
    _check(values[:, :, 0, 0].copy(), "task")


def test_one_run(path):
    values = np.array([[[0.5, -0.0, np.inf]], [[1e300, 0.0, -1.0]]])  # (2, 1, 3)
    _check(values, "one run")
    _check(values[:, :, 0].copy(), "one run, W = 1")
    assert np.all(_spread(values[1:]).std == 0)


def test_layouts_the_c_does_not_take_are_numpys(path):
    """A non-contiguous array goes to numpy whole (numpy's order for that layout)."""
    rng = np.random.default_rng(4)
    transposed = rng.random((3, 6, 40)).transpose(0, 2, 1)  # (3, 40, 6), not C-contiguous
    _check(transposed, "transposed")
    _check(transposed[:, :, :1], "transposed, W = 1")


def test_no_compiler_warns_once_and_gives_the_same_bits(monkeypatch, tmp_path):
    rng = np.random.default_rng(5)
    values = rng.random((4, 30, 2, 3))
    expected = _spread(values)
    monkeypatch.delenv("HGDL_KERNEL", raising=False)
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setattr(spread_native, "_LOADED", {})
    monkeypatch.setattr(native, "_WARNED", set())
    with pytest.warns(RuntimeWarning, match="cannot compile the spread reduction"):
        first = _spread(values)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        second = _spread(values)
    for got in (first, second):
        assert _same(got.std, expected.std) and _same(got.quantiles, expected.quantiles)


def test_a_small_job_on_a_cold_cache_does_not_compile(monkeypatch, tmp_path):
    monkeypatch.delenv("HGDL_KERNEL", raising=False)
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(spread_native, "_LOADED", {})
    values = np.random.default_rng(6).random((10, 20, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = spr.spread_of(values)  # 200 runs x iterations: below BUILD_AT
    assert not list(tmp_path.iterdir())
    std, quantiles = _expected(values)
    assert _same(got.std, std) and _same(got.quantiles, quantiles)
