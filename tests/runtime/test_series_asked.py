"""Simulations record the series asked for (hgdl.runtime.recorded): the believed-state entropy
terms (hgdl.runtime.entropies.TERMS) are computed only when one of them is asked for, by the C
series (D_TERMS) and by numpy alike; whatever is recorded is bit-identical to a simulation of
every series; a series not recorded is a usage error naming it; ``hgdl simulate`` without
--out, --csv or --plot does not compute the terms.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.cli.main import main
from hgdl.errors import HgdlUsageError
from hgdl.runtime import lockstep, series
from hgdl.runtime.entropies import DERIVED, TERMS
from hgdl.runtime.kernel import statistics
from tests.runtime.test_kernel import FEATURES

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.xdist_group("kernel")


def _features() -> hgdl.Machine:
    """The kernel tests' machine of every learning setting: two commands issued by Pr{c|x}
    (occupancy), regret, empty productions, recursion."""
    return hgdl.loads(FEATURES)


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    for name, value in a.items():
        assert np.array_equal(value, b[name], equal_nan=True), name


@pytest.fixture(params=["1", "0"], ids=["kernel", "numpy"])
def path(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setenv("HGDL_KERNEL", request.param)
    return request.param


@pytest.mark.parametrize("jobs", [1, 2])
def test_fewer_series_record_the_same_values(path: str, jobs: int) -> None:
    machine = _features()
    every = machine.simulate(runs=9, iterations=40, seed=5, jobs=1)
    fewer = machine.simulate(runs=9, iterations=40, seed=5, jobs=jobs, series=())
    assert set(TERMS) <= set(every.means) and set(TERMS) <= set(every.final)
    assert not set(fewer.means) & {*TERMS, *DERIVED}
    assert not set(fewer.final) & set(TERMS)
    assert set(fewer.means) == set(every.means) - {*TERMS, *DERIVED}
    _same(fewer.means, every.means)
    _same(fewer.final, every.final)
    assert fewer.summary().split("\n")[1:] == every.summary().split("\n")[1:]
    assert fewer.extra["regret"]["available"]
    assert fewer.extra["regret"] == every.extra["regret"]


def test_one_term_asked_records_them_all(path: str) -> None:
    machine = _features()
    every = machine.simulate(runs=5, iterations=20, seed=2)
    one = machine.simulate(runs=5, iterations=20, seed=2, series="command_entropy")
    assert set(one.means) == set(every.means)
    _same(one.means, every.means)


@pytest.mark.parametrize("name", [*TERMS, "machine_entropy"])
def test_a_series_not_recorded_is_a_usage_error_naming_it(name: str) -> None:
    results = _features().simulate(runs=3, iterations=5, seed=1, series=())
    with pytest.raises(HgdlUsageError, match=f"'{name}' was not recorded.*series=None"):
        results.means[name]
    if name in TERMS:
        with pytest.raises(HgdlUsageError, match=f"'{name}' was not recorded"):
            results.final[name]
    with pytest.raises(KeyError):  # a name no simulation records stays a KeyError
        results.means["no_such_series"]


def _observed(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, bool]]:
    """Whether the believed-state terms were computed: the D_TERMS of the C series of each
    lockstep group ("C"), and the ``terms`` numpy's entropy series are called with ("numpy")."""
    seen: list[tuple[str, bool]] = []
    made = statistics.block_series

    def block_series(*args, **kwargs):  # type: ignore[no-untyped-def]
        got = made(*args, **kwargs)
        if got is not None:
            seen.append(("C", bool(got.dims[statistics.DIMENSIONS["D_TERMS"]])))
        return got

    measures = series.entropy_measures

    def entropy_measures(*args, **kwargs):  # type: ignore[no-untyped-def]
        seen.append(("numpy", bool(args[5] if len(args) > 5 else kwargs.get("terms", True))))
        return measures(*args, **kwargs)

    monkeypatch.setattr(lockstep, "block_series", block_series)
    monkeypatch.setattr(series, "entropy_measures", entropy_measures)
    return seen


@pytest.mark.parametrize("out", [None, "--out", "--csv"])
def test_the_command_line_computes_the_terms_only_for_outputs(
        path: str, out: str | None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    seen = _observed(monkeypatch)
    target = {"--out": [str(tmp_path / "r.json")], "--csv": [str(tmp_path / "csv")]}
    argv = ["simulate", str(ROOT / "examples" / "four_algorithms.hgd"), "--runs", "6",
            "--iterations", "30", "--quiet", "--jobs", "1"]
    if out is not None:
        argv += [out, *target[out]]
    assert main(argv) == 0
    assert {flag for _, flag in seen} == {out is not None}
    # the C series computed the task runs' series (numpy only the final values), or numpy all
    assert {source for source, _ in seen} == ({"C", "numpy"} if path == "1" else {"numpy"})
    if out == "--out":
        import json

        doc = json.loads((tmp_path / "r.json").read_text())
        assert [e["event"] for e in doc["entropy"]["events"]] == ["e1"]
    capsys.readouterr()
