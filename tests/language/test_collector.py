"""Parsing and binding leave no reference cycle behind, so pausing the collector while they run
(:mod:`hgdl.language.collector`) keeps no memory from being freed."""

from __future__ import annotations

import gc
import sys
from pathlib import Path

import pytest

from hgdl.language import parse_document
from hgdl.language.collector import paused
from hgdl.model.bind import bind_text

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))

import generated  # noqa: E402

TEXTS = {p.name: p.read_text(encoding="utf-8") for p in sorted(ROOT.glob("examples/*.hgd"))}
TEXTS["generated"] = generated.state_variables(4) + "\n"
TEXTS["many"] = generated.many_events(50)


@pytest.mark.parametrize("name", sorted(TEXTS))
def test_no_cyclic_garbage(name: str) -> None:
    text = TEXTS[name]
    bind_text(text, name, read_sources=True)  # imports and caches first
    gc.collect()
    gc.freeze()  # what earlier tests left (caches they filled) is not counted: only what
    gc.disable()  # the parse and the bind make
    try:
        parse_document(text, name)
        bind_text(text, name, read_sources=True)
        assert gc.collect() == 0
    finally:
        gc.enable()
        gc.unfreeze()


def test_paused_restores_the_collector() -> None:
    assert gc.isenabled()
    with paused():
        assert not gc.isenabled()
        with paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    assert gc.isenabled()
    gc.disable()
    try:
        with paused():
            pass
        assert not gc.isenabled()  # the caller's choice is kept
    finally:
        gc.enable()
    with pytest.raises(ValueError), paused():
        raise ValueError
    assert gc.isenabled()
