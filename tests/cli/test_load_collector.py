"""The command line's loading (``load_or_report``) with the cyclic collector paused, and what it
left moved out of the collector's reach (``gc.freeze``)."""

from __future__ import annotations

import gc
from pathlib import Path

import pytest

from hgdl.cli.common import load_or_report

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture()
def unfrozen():
    gc.unfreeze()
    yield
    gc.unfreeze()  # the test process's objects back under the collector


def test_load_or_report_freezes_what_it_loaded_and_resumes_the_collector(unfrozen) -> None:
    assert gc.isenabled() and gc.get_freeze_count() == 0
    machine = load_or_report(str(EXAMPLES / "furnace.hgd"), "thesis")
    assert machine is not None
    assert gc.isenabled()
    frozen = gc.get_freeze_count()
    assert frozen > 0
    # the program is among the frozen objects: no generation holds it
    assert not any(machine.program is o for o in gc.get_objects())


def test_a_collector_the_caller_disabled_stays_disabled(unfrozen) -> None:
    gc.disable()
    try:
        assert load_or_report(str(EXAMPLES / "furnace.hgd")) is not None
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_an_invalid_description_resumes_the_collector(tmp_path: Path, unfrozen) -> None:
    bad = tmp_path / "bad.hgd"
    bad.write_text("machine m\nevent e1 {\n")
    assert load_or_report(str(bad)) is None
    assert gc.isenabled()
