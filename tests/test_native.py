"""The native libraries' cache rule (:mod:`hgdl.native`): a source's local headers inlined, the
cache folder as a name, one warning per reason."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

from hgdl import native
from hgdl.errors import HgdlWarning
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


def test_a_reason_warns_once_and_names_the_other_libraries_it_affected(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """No compiler: the first library's warning is the reason's one line; the libraries after it
    are named in one further line (:func:`native.others`), said once."""
    import warnings

    monkeypatch.setattr(native, "_WARNED", set())
    monkeypatch.setattr(native, "_OTHERS", {})
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-cc"))
    def warn(name: str) -> Callable[[str], bool]:
        return lambda why: native.warn_once(name, f"hgdl: no {name} ({why})")

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for name in ("first", "second", "third", "second"):
            assert native.library(name, f"int {name};\n", lambda n, p: p, (OSError,),
                                  warn(name)) is None
        said = [str(w.message) for w in caught]
        native.warn_others()
        native.warn_others()
    reason = f"no C compiler {str(tmp_path / 'no-cc')!r}"
    assert said == [f"hgdl: no first ({reason})"]
    assert [str(w.message) for w in caught][1:] == [
        f"hgdl: also without C for the same reason ({reason}): second, third "
        "(same results, slower)"]
    assert all(issubclass(w.category, HgdlWarning) for w in caught)
    assert native.warn_once("first", "again") is False
