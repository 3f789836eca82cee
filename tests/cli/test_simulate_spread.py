"""``hgdl simulate`` keeps the spread over runs only when something it writes reads it; the
summary it prints is the same either way."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from hgdl.cli.main import main
from hgdl.machine import Machine

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "four_algorithms.hgd"


def test_spread_only_for_what_is_written(tmp_path, monkeypatch: pytest.MonkeyPatch, capsys):
    asked: list[bool] = []
    simulate = Machine.simulate

    def recording(self, *args, **kwargs):
        asked.append(kwargs.get("spread", True))
        return simulate(self, *args, **kwargs)

    monkeypatch.setattr(Machine, "simulate", recording)
    base = ["simulate", str(EXAMPLE), "--runs", "6", "--iterations", "30", "--quiet", "--jobs", "1"]
    assert main(base) == 0
    printed = capsys.readouterr().out
    out = tmp_path / "r.json"
    assert main([*base, "--out", str(out)]) == 0
    def timeless(text: str) -> str:
        return re.sub(r"\(\d+\.\d+ s\)", "", text)

    assert timeless(capsys.readouterr().out) == timeless(printed)
    assert asked == [False, True]
    assert json.loads(out.read_text())["spread"]  # written: kept
