"""The native libraries' cache rule (:mod:`hgdl.native`): a source's local headers inlined, and
the cache folder as a name."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hgdl import native
from hgdl.files import cache_folder


def test_a_local_header_is_inlined_only_on_a_line_of_its_own(tmp_path: Path) -> None:
    (tmp_path / "steps.h").write_text("int step(void);\n")
    (tmp_path / "inner.h").write_text('#include "steps.h"\nint inner;\n')
    (tmp_path / "k.c").write_text(
        '#include "inner.h"\n'  # at the start of the text
        '#include <math.h>\n'  # a system header: kept
        'x; #include "steps.h"\n'  # not at a line's start: kept
        '#include "steps.h"  \n'  # trailing blanks
        'const char *s = "#include \\"steps.h\\"";\n')
    assert native.source(tmp_path / "k.c") == (
        "int step(void);\n\nint inner;\n\n"  # (an include's line keeps its end)
        "#include <math.h>\n"
        'x; #include "steps.h"\n'
        "int step(void);\n\n"
        'const char *s = "#include \\"steps.h\\"";\n')
    assert native.source(str(tmp_path / "k.c")) == native.source(tmp_path / "k.c")


def test_the_cache_folder_is_the_configured_one_else_under_the_home(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    assert cache_folder() == str(tmp_path) and native.cache_dir() == tmp_path
    monkeypatch.delenv("HGDL_CACHE_DIR")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_folder() == os.path.join(str(tmp_path / "home"), ".cache", "hgdl")
    assert native.cache_dir() == Path.home() / ".cache" / "hgdl"
