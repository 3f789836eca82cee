"""hgdl's own warnings (:class:`hgdl.errors.HgdlWarning`) print as their one line while a
command runs, and only then: ``warnings.formatwarning`` is the caller's again afterwards."""

from __future__ import annotations

import warnings

import pytest

from hgdl.cli import main as cli
from hgdl.errors import HgdlWarning


def test_hgdl_warnings_are_one_line_inside_and_the_format_is_restored_after() -> None:
    before = warnings.formatwarning
    for _ in range(2):  # a program calling main() twice: no wrapper on a wrapper
        with cli._hgdl_warnings_on_one_line():
            inside = warnings.formatwarning
            assert inside("hgdl: cannot compile x", HgdlWarning, "f.py", 1) == (
                "hgdl: cannot compile x\n")
            other = inside("hgdl: not ours", RuntimeWarning, "f.py", 1, "")
            assert other == before("hgdl: not ours", RuntimeWarning, "f.py", 1, "")
        assert warnings.formatwarning is before


def test_main_restores_the_format(capsys: pytest.CaptureFixture[str]) -> None:
    before = warnings.formatwarning
    assert cli.main(["check", "--help"]) == 0
    assert warnings.formatwarning is before
