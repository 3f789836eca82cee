"""json_text.dumps writes exactly json.dumps(doc, indent=...)."""

from __future__ import annotations

import json
import math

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


def test_repeated_values_across_calls_keep_their_text() -> None:
    first = [0.1, -0.0, 0.0, 0.1]  # 0.0 and -0.0 are one dict key: not conflated
    assert json_text.dumps([[0.0, 0.1], first, [-0.0, 0.1], [0.0]]) == json.dumps(
        [[0.0, 0.1], first, [-0.0, 0.1], [0.0]], indent=1)


def test_cache_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(json_text, "_LIMIT", 10)
    values = [i / 7 for i in range(50)]
    assert json_text.dumps([values, values]) == json.dumps([values, values], indent=1)
    json_text.dumps([1.0])
    assert len(json_text._FLOAT_TEXT) <= 11


@pytest.mark.parametrize("bad", [{"x": np.int64(1)}, [object()], {(1, 2): 3}, {"s": {1, 2}}])
def test_what_json_refuses_is_refused(bad: object) -> None:
    with pytest.raises(TypeError) as expected:
        json.dumps(bad, indent=1)
    with pytest.raises(TypeError) as got:
        json_text.dumps(bad)
    assert str(got.value) == str(expected.value)


def test_dump_passes_the_same_text_in_pieces() -> None:
    document = {"a": [0.5] * 30, "b": [{"c": [1, 2]}, "d"]}
    pieces: list[str] = []
    json_text.dump(document, pieces.append, indent=1)
    assert len(pieces) > 1 and "".join(pieces) == json.dumps(document, indent=1)
