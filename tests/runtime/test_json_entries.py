"""The results JSON written entry by entry (json_entries, json_floats) is the text of
``json.dumps(results.to_dict(), indent=1)``, byte for byte."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.runtime import json_entries
from hgdl.runtime.json_floats import series_texts
from hgdl.runtime.json_series import rounded
from hgdl.runtime.json_text import Text, floats_text, object_text

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))

import generated  # noqa: E402

#: (example, scenario) with table-driven outcomes (quick), and their run sizes
_EXAMPLES = [("four_algorithms", None), ("inspection", None), ("furnace", "thesis"),
             ("furnace", "thesis_detected"), ("furnace", "thesis_tracked")]


def _written(results: hgdl.Results, path: Path) -> str:
    results.to_json(path)
    return path.read_text(encoding="utf-8")


def _expected(results: hgdl.Results) -> str:
    return json.dumps(results.to_dict(), indent=1) + "\n"


@pytest.mark.parametrize(("name", "scenario"), _EXAMPLES)
@pytest.mark.parametrize("samples", [0, 2])
def test_examples_written_as_json_dumps(name: str, scenario: str | None, samples: int,
                                        tmp_path: Path) -> None:
    machine = hgdl.load(ROOT / "examples" / f"{name}.hgd")
    results = machine.simulate(runs=4, iterations=30, seed=5, scenario=scenario,
                               samples=samples)
    assert _written(results, tmp_path / "r.json") == _expected(results)


@pytest.mark.parametrize("chunk", [1, 3, 2048])
def test_generated_machines_in_chunks(chunk: int, tmp_path: Path,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """Many automata never visited (identical series among them), written in chunks of
    entries of every size; samples, spread and the three kinds of entries."""
    monkeypatch.setattr(json_entries, "CHUNK", chunk)
    for text in (generated.state_variables(5, runs=3, iterations=12),
                 generated.many_events(20, runs=3, iterations=12)):
        path = tmp_path / "m.hgd"
        path.write_text(text)
        results = hgdl.load(path).simulate(samples=2)
        assert _written(results, tmp_path / "r.json") == _expected(results)


def test_without_spread_and_one_iteration(tmp_path: Path) -> None:
    machine = hgdl.load(ROOT / "examples" / "inspection.hgd")
    for iterations in (1, 2):
        results = machine.simulate(runs=2, iterations=iterations, seed=1, spread=False)
        assert _written(results, tmp_path / "r.json") == _expected(results)


def _grid() -> np.ndarray:
    """Rounded values of every range the writer meets, and its edges."""
    rng = np.random.default_rng(11)
    parts = [rng.random(20000), rng.random(20000) * 1000, -rng.random(20000) * 999.9999,
             10 ** rng.uniform(-16, 5, 20000), np.round(rng.random(5000), 3),
             np.arange(5000) / 8192, rng.integers(-999, 999, 5000) / 1.0,
             np.array([1e-4, -1e-4, 9.999e-5, 999.999999999999, 1000.0, -1000.0, 0.0, -0.0, 1.0,
                       100.0, 10.0, 0.5, 0.1, 1e-12, 0.000100000001] * 40),
             np.array([math.nan, math.inf, -math.inf, 1e-5, 1234.5, 5e-324] * 20)]
    values = rounded(np.concatenate(parts))
    rng.shuffle(values)
    return values


@pytest.mark.parametrize("length", [1, 2, 7, 50])
@pytest.mark.parametrize("level", [3, 4, 6])
def test_series_texts_are_the_floats_reprs(length: int, level: int) -> None:
    values = _grid()
    rows = values[: len(values) // length * length].reshape(-1, length)
    rows = np.concatenate([rows, np.tile(rows[:40].clip(0.25, 0.75), 1)])  # whole rows fast
    inner = "\n" + " " * (level + 1)
    expected = ["[" + inner + floats_text(r, "," + inner) + "\n" + " " * level + "]"
                for r in rows.tolist()]
    assert series_texts(rows, level) == expected
    assert series_texts(rows[:, :0], level) == ["[]"] * len(rows)


def test_object_text_is_json_dumps_of_the_dict() -> None:
    items = [("a", 1), ("b", None), ("c", "x\"y"), ("d", 2.5), ("e", True), ("f", [1.0, "t"]),
             ("g", {"h": []}), ("s", Text("[\n    1.0\n   ]"))]
    document = [{k: (json.loads(v) if isinstance(v, Text) else v) for k, v in items}]
    text = json.dumps({"x": document}, indent=1)
    assert object_text(items, 2) in text
    assert text == '{\n "x": [\n  ' + object_text(items, 2) + "\n ]\n}"
    assert object_text([], 2) == "{}"


@pytest.mark.parametrize("done", [0, 3])
def test_interrupted_results_written_as_json_dumps(done: int, tmp_path: Path) -> None:
    """Results of fewer task runs than asked for, none at all included (every series empty)."""
    from hgdl.runtime.lockstep import Lockstep
    from hgdl.runtime.results import Results
    from hgdl.runtime.spread import gathered_series

    prog = hgdl.load(ROOT / "examples" / "inspection.hgd").program
    part = Lockstep(prog, np.arange(3), gather=gathered_series(prog, 3, 6)).run(6)
    results = Results.from_partial(prog, part.truncate(done), 6, False, 0.0, samples=2)
    assert results.iterations == done
    assert _written(results, tmp_path / "r.json") == _expected(results)
