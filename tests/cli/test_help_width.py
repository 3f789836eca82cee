"""The command line's help is as wide as argparse makes it, without argparse's import of shutil."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from hgdl.cli import main as cli

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("columns", ["50", "132", "0", "-3", "wide", None])
def test_the_help_formatter_is_as_wide_as_argparse_s(monkeypatch, columns):
    if columns is None:
        monkeypatch.delenv("COLUMNS", raising=False)
    else:
        monkeypatch.setenv("COLUMNS", columns)
    ours, theirs = cli._Formatter("hgdl"), argparse.HelpFormatter("hgdl")
    assert (ours._width, ours._max_help_position) == (theirs._width, theirs._max_help_position)
    assert cli._Formatter("hgdl", width=40)._width == 40


def test_every_parser_formats_with_it_and_building_them_imports_no_shutil():
    script = ("import sys\nfrom hgdl.cli.main import build_parser, _Formatter\n"
              "parser = build_parser('simulate')\n"
              "subs = parser._subparsers._group_actions[0].choices\n"
              "assert parser.formatter_class is _Formatter\n"
              "assert all(p.formatter_class is _Formatter for p in subs.values())\n"
              "print('shutil' in sys.modules)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=REPO, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False"]
