"""The command line's loading (``load_or_report``) with the cyclic collector paused, and what it
left moved out of the collector's reach (``gc.freeze``) when the process is the ``hgdl``
command."""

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


def test_load_or_report_freezes_what_it_loaded_and_resumes_the_collector(
        unfrozen, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("hgdl._startup.is_command_line", lambda: True)
    assert gc.isenabled() and gc.get_freeze_count() == 0
    machine = load_or_report(str(EXAMPLES / "furnace.hgd"), "thesis")
    assert machine is not None
    assert gc.isenabled()
    frozen = gc.get_freeze_count()
    assert frozen > 0
    # the program is among the frozen objects: no generation holds it
    assert not any(machine.program is o for o in gc.get_objects())


def test_outside_the_command_line_nothing_is_frozen(unfrozen) -> None:
    """A program calling the command's ``main`` in its own process (the tests, an embedder)
    keeps its heap under the collector."""
    from hgdl._startup import is_command_line

    assert not is_command_line()
    before = gc.get_freeze_count()
    assert load_or_report(str(EXAMPLES / "furnace.hgd"), "thesis") is not None
    assert gc.get_freeze_count() == before == 0
    assert gc.isenabled()


def test_no_collection_runs_while_loading(monkeypatch: pytest.MonkeyPatch) -> None:
    """With a collection due at every allocation (threshold 1), none starts from the parse to
    the compiled machine (a loading that did not pause the collector: hundreds)."""
    import hgdl.cli.common
    import hgdl.machine

    assert load_or_report(str(EXAMPLES / "furnace.hgd"), "thesis") is not None  # imports done
    calls: list[str] = []  # the loading's start and end, and the collections started
    load_model, made = hgdl.cli.common.load_model, hgdl.machine.Machine

    def loading(*args: object) -> object:
        calls.append("load")
        return load_model(*args)  # type: ignore[arg-type]

    def machine(*args: object) -> object:
        compiled = made(*args)  # type: ignore[arg-type]
        calls.append("made")
        return compiled

    def hook(phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            calls.append("start")

    monkeypatch.setattr(hgdl.cli.common, "load_model", loading)
    monkeypatch.setattr(hgdl.machine, "Machine", machine)
    threshold = gc.get_threshold()
    gc.callbacks.append(hook)
    gc.set_threshold(1)
    try:
        assert load_or_report(str(EXAMPLES / "furnace.hgd"), "thesis") is not None
    finally:
        gc.set_threshold(*threshold)
        gc.callbacks.remove(hook)
    assert calls.count("load") == calls.count("made") == 1
    assert "start" not in calls[calls.index("load"):calls.index("made")]
    assert "start" in calls  # outside the pause, a collection was due at every allocation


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


#: the command line's process, its collections recorded: [moment, generation, its objects]
_COMMAND = """
import gc, json, sys
sys.argv = ["hgdl", *sys.argv[1:]]  # this process is the command line (hgdl._startup)
seen = []
def hook(phase, info):
    started = hasattr(sys.modules.get("hgdl._startup"), "resume_collector")  # (hgdl's first)
    if phase == "start" and started:
        seen.append(["collection", info["generation"], len(gc.get_objects(info["generation"]))])
gc.callbacks.append(hook)
import hgdl._startup
resume = hgdl._startup.resume_collector
def resumed():
    seen.append(["resumed", None, None])
    resume()
hgdl._startup.resume_collector = resumed
hgdl._startup.end_command = lambda code: None
from hgdl.cli.main import main
code = main()
gc.callbacks.remove(hook)
print(json.dumps([code, gc.isenabled(), seen]))
"""


def test_the_command_starts_without_collections_and_never_traverses_what_it_loaded() -> None:
    """From hgdl's first module to the subcommand's run no collection runs (the start paused
    it: hgdl._startup), and no collection of the youngest generation after the load
    holds much more than the collector's threshold: the start's and the load's objects are
    frozen before the collector resumes (else the first collection traverses all of them)."""
    import json
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    done = subprocess.run(
        [sys.executable, "-c", _COMMAND, "simulate", str(EXAMPLES / "furnace.hgd"),
         "--scenario", "thesis", "--runs", "3", "--iterations", "20", "--quiet"],
        capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=str(root)), cwd=root,
        timeout=120)
    assert done.returncode == 0, done.stderr
    code, enabled, seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert code == 0 and enabled
    moments = [moment for moment, _, _ in seen]
    assert moments.count("resumed") == 1 and moments[0] == "resumed", moments[:5]
    youngest = [size for moment, generation, size in seen[1:] if generation == 0]
    assert youngest  # (the simulation and the reports allocate)
    assert max(youngest) < 10 * gc.get_threshold()[0], max(youngest)
