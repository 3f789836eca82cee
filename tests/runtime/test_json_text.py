"""json_text.dumps writes exactly json.dumps(doc, indent=...)."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest

from hgdl.runtime import json_text


def _documents() -> list[object]:
    rng = np.random.default_rng(7)
    wide = rng.choice([0.0, 0.5, 1.0, 0.123456789012, 1e-300, 2.5e17], size=400).tolist()
    return [
        {},
        [],
        {"a": [], "b": {}, "c": [[]], "d": [{}]},
        [0.0, -0.0, 0.0],
        [-0.0],
        [1.0, 0.0, 2.0],  # a zero and no negative zero
        [math.nan, math.inf, -math.inf, 1.5, math.nan],
        [1, 2, 3, -4, 10**30],
        [True, False, None, 1, 1.0, "x"],
        [1.0, 2],
        (1.0, 2.0, (3.0, "t")),
        {"é": "ünïcode \u2603 \x00 \"quoted\" \\ \n\t", 1: "int key", 2.5: "float key",
         False: "bool", None: "none"},
        {"series": wide, "nested": [{"v": rng.random(5).tolist(), "n": 3}] * 3},
        [np.float64(0.1), np.float64(-0.0), np.float64(math.nan)],
        rng.standard_normal(1000).tolist(),
        "top", 3, 2.0, -0.0, None, True,
    ]


@pytest.mark.parametrize("indent", [0, 1, 2, 4])
@pytest.mark.parametrize("document", _documents())
def test_same_text_as_json(document: object, indent: int) -> None:
    assert json_text.dumps(document, indent=indent) == json.dumps(document, indent=indent)


@pytest.mark.parametrize("bad", [{"x": np.int64(1)}, [object()], {(1, 2): 3}, {"s": {1, 2}}])
def test_what_json_refuses_is_refused(bad: object) -> None:
    with pytest.raises(TypeError) as expected:
        json.dumps(bad, indent=1)
    with pytest.raises(TypeError) as got:
        json_text.dumps(bad)
    assert str(got.value) == str(expected.value)


def test_dump_passes_the_same_text_in_pieces() -> None:
    document = {"a": [0.5] * 30, "b": [{"c": [1, 2], "d": [{"e": None}]}] * 2000}
    pieces: list[str] = []
    json_text.dump(document, pieces.append, indent=1)
    assert len(pieces) > 1 and "".join(pieces) == json.dumps(document, indent=1)


def test_rounded_is_json_series_element_by_element() -> None:
    from hgdl.runtime.json_series import json_series, rounded

    rng = np.random.default_rng(3)
    values = np.concatenate([rng.random(499), rng.random(300) * 1e4, [0.0, -0.0, math.nan,
                             math.inf, -math.inf, 1e-13, -1e-13, 0.1 + 0.2, 5e-13]])
    values = np.repeat(values, 2)  # 1616 = 4 x 202 x 2
    rng.shuffle(values)
    grid = values.reshape(4, -1, 2)
    got = rounded(grid)
    assert got.shape == grid.shape and got.base is None
    bits = [struct.pack("d", x) for x in got.reshape(-1).tolist()]
    assert bits == [struct.pack("d", x) for x in json_series(grid)]
    assert rounded(np.zeros((0, 3))).shape == (0, 3)


def test_rounded_is_pythons_round_on_ties_and_every_range() -> None:
    from hgdl.runtime.json_series import rounded

    rng = np.random.default_rng(11)
    values = np.concatenate([
        rng.random(20000), rng.random(5000) * 4096, -rng.random(5000) * 100,
        rng.random(5000) * 1e-11, np.arange(1, 20001) / 8192.0,  # exact ties at 12 decimals
        np.arange(-2000, 2000) * 0.5e-12, rng.standard_normal(5000) * 1e-13,
        10 ** rng.uniform(-16, 6, 20000), [4095.9999999999995, 4096.0, 1e300, -1e300]])
    expected = np.array([round(v, 12) for v in values.tolist()])
    zero = values == 0.0
    expected[zero] = values[zero]
    assert rounded(values).view(np.int64).tolist() == expected.view(np.int64).tolist()


def test_distinct_series_are_json_series_of_the_slices() -> None:
    from hgdl.runtime.json_series import Distinct, json_series

    rng = np.random.default_rng(2)
    grid = rng.choice([0.0, -0.0, 0.1 + 0.2, math.nan, math.inf, -math.inf, 1 / 3, 7e-13],
                      size=(6, 5, 3))
    floats = Distinct()
    codes = floats.codes(grid)
    assert codes.shape == grid.shape and codes.base is None
    for a in range(5):
        for k in range(3):
            expected = json_series(grid[:, a, k])
            got = floats.series(codes[:, a, k])
            assert [struct.pack("d", x) for x in got] == [struct.pack("d", x) for x in expected]
    assert codes[:, 0, 0] in floats and grid[:, 0, 0] not in floats


def test_rounded_in_chunks_is_rounded_at_once(monkeypatch: pytest.MonkeyPatch) -> None:
    from hgdl.runtime import json_series

    scales = 10.0 ** np.array([-13, -7, 0, 3, 5])[:, None, None]  # every branch of rounded
    values = np.random.default_rng(4).random((5, 9, 2)) * scales
    whole = json_series.rounded(values)
    monkeypatch.setattr(json_series, "_CHUNK", 7)
    assert json_series.rounded(values).view(np.int64).tolist() == whole.view(np.int64).tolist()
