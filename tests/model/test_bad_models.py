"""Every bad model in tests/models/bad produces the located message its first line states."""

from __future__ import annotations

from pathlib import Path

import pytest

from hgdl.errors import HgdlError, HgdlSemanticError, HgdlSyntaxError
from hgdl.model import analyze_file
from tests.conftest import MODELS

BAD = sorted((MODELS / "bad").glob("*.hgd"))
GOOD = sorted((MODELS / "good").glob("*.hgd"))


def expected_message(path: Path) -> str:
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# "), f"{path.name}: first line must be '# LINE:COL: message'"
    return first[2:]


def test_there_are_at_least_thirty_distinct_mistakes() -> None:
    messages = {expected_message(p).split(": ", 1)[1] for p in BAD}
    assert len(messages) >= 30


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.stem)
def test_bad_model(path: Path) -> None:
    with pytest.raises(HgdlError) as info:
        analyze_file(path)
    err = info.value
    assert isinstance(err, HgdlSyntaxError | HgdlSemanticError)
    produced = [f"{d.span.line}:{d.span.column}: {d.message}" for d in err.diagnostics if d.span]
    assert expected_message(path) in produced
    assert all(d.span is not None and d.span.file == str(path) for d in err.diagnostics)


@pytest.mark.parametrize("path", GOOD, ids=lambda p: p.stem)
def test_good_model(path: Path) -> None:
    machine = analyze_file(path)
    assert machine.productions and machine.events
