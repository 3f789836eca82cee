"""One warning per reason for hgdl's native libraries (:mod:`hgdl.native`): the first library's
line, and one more naming the others the same reason left without C."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from hgdl import native
from hgdl.errors import HgdlWarning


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
