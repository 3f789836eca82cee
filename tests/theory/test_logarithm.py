"""The entropies' logarithm is the C library's on every CPU (hgdl.theory.logarithm)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hgdl.theory import logarithm
from hgdl.theory.entropy import plogp


def _libm(x: np.ndarray) -> np.ndarray:
    return np.array([math.log2(v) for v in x.tolist()])


def _arguments() -> np.ndarray:
    rng = np.random.default_rng(7)  # not the probe's seed: other arguments than it saw
    return np.concatenate([np.exp2(rng.uniform(-1074.0, 1024.0, 20_000)),
                           rng.uniform(0.0, 1.0, 20_000), 1.0 + rng.normal(0.0, 1e-3, 5_000),
                           [5e-324, 1.0, 2.0, 0.5, np.finfo(float).max]])


@pytest.mark.parametrize("route", [True, False], ids=["numpy", "libm"])
def test_log2_is_the_c_librarys_on_either_route(route: bool, monkeypatch) -> None:
    monkeypatch.setattr(logarithm, "_ROUTE", [route])
    x = _arguments()
    expected = _libm(x)
    assert np.array_equal(logarithm.log2(x), expected)
    out = np.empty_like(x)
    assert logarithm.log2(x, out=out) is out and np.array_equal(out, expected)


def test_the_route_taken_here_gives_the_c_librarys_bits() -> None:
    logarithm._ROUTE.clear()
    x = _arguments()
    assert np.array_equal(logarithm.log2(x), _libm(x))
    if logarithm.numpy_is_libm():
        assert np.array_equal(np.log2(x), _libm(x))


@pytest.mark.parametrize("route", [True, False], ids=["numpy", "libm"])
def test_plogp_is_the_same_bits_on_either_route(route: bool, monkeypatch) -> None:
    monkeypatch.setattr(logarithm, "_ROUTE", [route])
    rng = np.random.default_rng(3)
    p = rng.uniform(0.0, 1.0, (40, 7))
    p[::3, 2] = 0.0
    p[1, 1] = -0.0
    p[2, 3] = np.nan
    expected = np.array([[v * math.log2(v) if v > 0 else 0.0 for v in row] for row in p.tolist()])
    got = plogp(p)
    assert np.array_equal(got, expected)
    assert not np.signbit(got[p == 0]).any()  # 0 log 0 = +0.0 on both routes


def test_a_numpy_log2_an_ulp_off_somewhere_is_not_taken(monkeypatch) -> None:
    real = np.log2

    def svml_like(x, out=None):  # one argument in 500 an ulp up, as a SIMD routine may be
        values = real(x)
        values.ravel()[::500] = np.nextafter(values.ravel()[::500], np.inf)
        if out is not None:
            out[...] = values
            return out
        return values

    monkeypatch.setattr(logarithm, "_ROUTE", [])
    monkeypatch.setattr(np, "log2", svml_like)
    assert not logarithm.numpy_is_libm()
    x = _arguments()
    assert np.array_equal(logarithm.log2(x), _libm(x))
