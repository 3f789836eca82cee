"""The JSON series are rounded as Python's ``round(float(x), 12)``, bit for bit."""

import math
import struct

import numpy as np

from hgdl.runtime import json_series as js


def _bits(values):
    return [struct.pack("<d", v) for v in values]


def test_every_value_rounds_as_python_round_does():
    rng = np.random.default_rng(7)
    values = np.concatenate([
        rng.random(500), -rng.random(200), rng.random(100) * 1e-11, -rng.random(100) * 1e-13,
        np.repeat(rng.random(5), 50),  # repeated values: looked up after the first
        np.array([0.0, -0.0, math.inf, -math.inf, 0.1 + 0.2, 1 / 3, 5e-13, -5e-13, 1e300]),
    ])
    expected = [round(float(x), 12) for x in values]
    for _ in range(2):  # the second pass reads every value from the memo
        got = js.json_series(values)
        assert all(type(v) is float for v in got)
        assert _bits(got) == _bits(expected)  # signed zeros included


def test_nan_integers_and_booleans():
    got = js.json_series(np.array([math.nan, 1.0, math.nan]))
    assert math.isnan(got[0]) and got[1] == 1.0 and math.isnan(got[2])
    assert js.json_series(np.array([3, 0, -2])) == [3.0, 0.0, -2.0]
    assert all(type(v) is float for v in js.json_series(np.array([True, False])))


def test_the_memo_stays_bounded(monkeypatch):
    monkeypatch.setattr(js, "_LIMIT", 10)
    js._ROUNDED.clear()
    for k in range(5):
        js.json_series(np.arange(k * 20, k * 20 + 20) / 7)
        assert len(js._ROUNDED) <= 10 + 20
    values = np.arange(100) / 7
    assert js.json_series(values) == [round(float(x), 12) for x in values]
