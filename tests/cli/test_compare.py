"""``hgdl compare`` and the optimality report of ``simulate``."""

import json
import subprocess
import sys
from pathlib import Path

import hgdl

ROOT = Path(__file__).resolve().parents[2]
HGDL = [sys.executable, "-m", "hgdl.cli.main"]
FOUR = ROOT / "examples" / "four_algorithms.hgd"
ROBOT_TABLES = ROOT / "bench" / "robot_tables.hgd"


def test_compare_two_designs_same_seeds(tmp_path):
    out = tmp_path / "cmp.json"
    r = subprocess.run(
        [*HGDL, "compare", f"{FOUR}:none", f"{FOUR}:both", "--runs", "6", "--iterations", "40",
         "--out", str(out), "--plot", str(tmp_path / "c.png"), "--quiet"],
        capture_output=True, text=True, cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr
    assert "cumulative success rate" in r.stdout and "iterations to converge" in r.stdout
    doc = json.loads(out.read_text())
    assert [d["scenario"] for d in doc["designs"]] == ["none", "both"]
    assert all(d["runs"] == 6 and d["iterations"] == 40 for d in doc["designs"])
    assert (tmp_path / "c.png").stat().st_size > 5000
    # the figures of merit are those of a plain simulation with the same seed
    res = hgdl.load(FOUR, scenario="none").simulate(runs=6, iterations=40, seed=doc["seed"])
    assert doc["designs"][0]["cumulative_success_rate"] == float(res.success_rate.mean())


def test_compare_needs_two_designs_and_valid_files():
    r = subprocess.run([*HGDL, "compare", str(FOUR)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "at least two" in r.stderr
    r = subprocess.run([*HGDL, "compare", str(FOUR), str(ROOT / "none.hgd")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_optimality_report_of_a_table_driven_machine():
    res = hgdl.load(ROBOT_TABLES).simulate(runs=20, iterations=150)
    report = res.extra["optimality"]
    assert report["available"]
    by = {(e["automaton"], e["state"]): e for e in report["automata"]}
    # J = 1 - R + C with Table 7.3 / Table 7.2 values: a12 (0.544 < 0.786), a32, a22 optimal
    assert by[("e1", None)]["optimal"] == ["a12"]
    assert by[("e3", "lights=on")]["optimal"] == ["a32"]
    assert by[("e2", None)]["optimal"] == ["a22"]
    assert by[("grab_strut/B", None)]["optimal"] == [3]
    for e in report["automata"]:
        assert 0.0 <= e["fraction_optimal_at_end"] <= 1.0
        first = e["first_iteration_at_threshold"]
        assert first is None or 1 <= first <= 150
    # a single-action automaton is optimal from the first update on
    assert by[("e4", None)]["first_iteration_at_threshold"] == 1
    assert "optimality" in res.summary()
