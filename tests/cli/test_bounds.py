"""``hgdl bounds`` on the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hgdl.cli.main import main


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "bounds", "--plb", "0.9", "0.6", "0.8", "--thesis-rounding")
    assert code == 0
    assert "eps = 0.0513 (thesis rounding)" in out
    assert out.strip().endswith("n_min = 780")


def test_json_output_and_curve(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "bounds", "0.7", "0.9", "--json", "--curve", "1200")
    assert code == 0
    data = json.loads(out)
    assert set(data) >= {"epsilon", "delta", "n_min", "per_action", "curve"}
    assert data["epsilon"] == pytest.approx(1 - 0.9**0.5)
    assert data["delta"] == pytest.approx(0.2)
    assert data["n_min"] == pytest.approx(sum(data["per_action"]))
    assert len(data["curve"]) == 1200
    assert round(data["curve"][199], 3) == 0.395


def test_json_thesis_rounding_gives_an_integer(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "bounds", "0.75", "0.8", "--json", "--thesis-rounding")
    assert code == 0
    assert json.loads(out)["n_min"] == 10838


def test_text_curve_lines(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "bounds", "0.7", "0.9", "--curve", "5")
    assert code == 0
    lines = out.strip().splitlines()
    assert lines[-5].split() == ["1", "0.250000"]
    assert len([ln for ln in lines if ln.strip()[:1].isdigit()]) >= 5


def test_plot_is_written(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    target = tmp_path / "lb.png"
    code, _, _ = run(capsys, "bounds", "0.7", "0.9", "--plot", str(target))
    assert code == 0
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["lb.png"]  # no temp file left


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--plb", "1.5", "0.7", "0.9"], "P_LB must lie strictly between 0 and 1"),
        (["--plb", "0", "0.7", "0.9"], "P_LB must lie strictly between 0 and 1"),
        (["0.7"], "need at least 2 reliabilities"),
        (["0.8", "0.8"], "delta = 0"),
        (["0.8", "1.3"], "reliabilities must lie in [0, 1]"),
        (["0.8", "x"], "expected reliabilities (numbers) or one FILE"),
        (["0.7", "0.9", "--curve", "0"], "--curve needs N >= 1"),
        (["missing.hgd"], "missing.hgd: no such file"),
    ],
)
def test_bad_options_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    code, out, err = run(capsys, "bounds", *argv)
    assert code == 2
    assert out == ""
    assert message in err
    assert len(err.strip().splitlines()) == 1


ROOT = Path(__file__).resolve().parents[2]
ROBOT = ROOT / "tests" / "models" / "good" / "robot.hgd"
FURNACE = ROOT / "tests" / "analysis" / "models" / "furnace_table.hgd"


@pytest.mark.skipif(not ROBOT.exists(), reason="robot description not present")
def test_machine_file_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "bounds", str(ROBOT))
    assert code == 0
    assert "event e3" in out and "subset grab_strut/S" in out
    code, out, _ = run(capsys, "bounds", str(ROBOT), "--json", "--curve", "10")
    data = json.loads(out)
    e3 = next(e for e in data["events"] if e["event"] == "e3" and e["state"] == "lights=on")
    assert e3["best"] == "a32" and len(e3["curve"]) == 10
    assert e3["n_min"] == pytest.approx(sum(e3["per_action"]))
    assert any(s["subset"] == "grab_strut/B" for s in data["subsets"])


@pytest.mark.skipif(not FURNACE.exists(), reason="furnace fixture not present")
def test_machine_file_plot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    target = tmp_path / "furnace.png"
    code, _, err = run(capsys, "bounds", str(FURNACE), "--plot", str(target))
    assert code == 0, err
    assert target.read_bytes()[:4] == b"\x89PNG"


FOUR = ROOT / "examples" / "four_algorithms.hgd"


@pytest.mark.skipif(not FOUR.exists(), reason="four-algorithm example not present")
def test_four_algorithm_priors(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "bounds", str(FOUR), "--json")
    assert code == 0
    priors = {p["algorithm"]: p for p in json.loads(out)["priors"]}
    assert priors["a1"]["w2_inf"] == pytest.approx(32.0)
    assert priors["a4"]["w2_inf"] == pytest.approx(38.0)
