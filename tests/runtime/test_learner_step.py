"""The learner's compiled step: when it is used, its fallback without a compiler, save/restore.

Its bits against the lockstep simulation and the Python path:
tests/runtime/test_learner_lockstep.py; the learner's equations by hand and its misuse messages
on both paths: tests/runtime/test_learner.py.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from compiled_step import compiled_learner_step

import hgdl
from hgdl import native
from hgdl.runtime.kernel import learner_step
from hgdl.runtime.single_run import SingleRun

ROBOT = (Path(__file__).resolve().parents[2] / "bench" / "robot_tables.hgd").read_text()
TITLE = '"case study 2, table-driven (for benchmarks)"'


def _machine(learning: str = "") -> hgdl.Machine:
    return hgdl.loads(ROBOT.replace(TITLE, f"{TITLE}\n{learning}"))


def _compiled(learner: hgdl.Learner) -> bool:
    return type(learner._core).__name__ == "OneRun"


def _drive(learner: hgdl.Learner, episodes: int, first: int = 0) -> list[tuple[object, ...]]:
    """``episodes`` episodes with verdicts and states fixed by the episode number: the trail of
    tasks and algorithms."""
    trail = []
    for it in range(first, first + episodes):
        rng = np.random.default_rng(it)
        episode = learner.start(state={"lights": "on" if it % 3 else "off"})
        for step in episode:
            step.report(success=bool(rng.random() < 0.7))
        episode.finish()
        trail.append((episode.task, tuple(s.algorithm for s in episode.steps)))
    return trail


def _arrays(learner: hgdl.Learner) -> dict[str, np.ndarray]:
    return {f"{stage}.{key}": value.copy()
            for stage in ("bottom", "top")
            for key, value in getattr(learner._hlsa, stage).state.items()}


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key]), key


@pytest.fixture
def cold(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh cache directory and a process that has neither loaded nor warned yet."""
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(learner_step, "_LOADED", {})
    monkeypatch.setattr(native, "_WARNED", set())
    return tmp_path


def _reference(episodes: int, monkeypatch: pytest.MonkeyPatch) -> tuple[list[object], dict]:
    """The trail and arrays of the learner's Python path."""
    monkeypatch.setenv("HGDL_KERNEL", "0")
    learner = _machine().learner(seed=4)
    assert isinstance(learner._core, SingleRun)
    return _drive(learner, episodes), _arrays(learner)  # type: ignore[return-value]


def test_without_a_compiler_the_python_path_runs_after_one_warning(
    cold: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    trail, arrays = _reference(120, monkeypatch)
    monkeypatch.setenv("HGDL_KERNEL", "1")
    monkeypatch.setenv("CC", "/nonexistent")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        learners = [_machine().learner(seed=4) for _ in range(2)]
        got = [_drive(learner, 120) for learner in learners]
    messages = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert len(messages) == 1 and "cannot compile the learner's step" in messages[0], messages
    for learner, trail_got in zip(learners, got, strict=True):
        assert not _compiled(learner) and isinstance(learner._core, SingleRun)
        assert trail_got == trail
        _same(_arrays(learner), arrays)
    assert not list(cold.glob("learner_kernel-*.so"))


def test_a_failing_build_warns_and_falls_back(cold: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HGDL_KERNEL", "1")
    monkeypatch.setenv("CC", "false")  # exists, always fails
    with pytest.warns(RuntimeWarning, match="false failed"):
        learner = _machine().learner(seed=4)
    assert isinstance(learner._core, SingleRun)


@pytest.mark.slow
def test_a_cold_cache_compiles_only_at_the_build_episode(
    cold: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Unset HGDL_KERNEL, nothing cached: the Python path until episode BUILD_AT (nothing
    compiled before), the compiled step from there, and the results of the Python path
    throughout; a learner made afterwards in this process, or with the library cached, is
    compiled from its first episode."""
    trail, arrays = _reference(40, monkeypatch)
    monkeypatch.delenv("HGDL_KERNEL")
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(learner_step, "BUILD_AT", 25)
    learner = _machine().learner(seed=4)
    assert isinstance(learner._core, SingleRun)
    got = _drive(learner, 25)
    assert isinstance(learner._core, SingleRun) and not list(cold.glob("learner_kernel-*.so"))
    got += _drive(learner, 15, first=25)
    assert _compiled(learner) and len(list(cold.glob("learner_kernel-*.so"))) == 1
    assert got == trail
    _same(_arrays(learner), arrays)
    assert _compiled(_machine().learner(seed=4))
    monkeypatch.setattr(learner_step, "_LOADED", {})  # a new process: the cached library
    assert _compiled(_machine().learner(seed=4))


def test_save_restore_on_the_compiled_step(tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """Saved after 60 episodes and restored, the compiled learner continues as the Python path
    does uninterrupted (the restore writes the arrays the step points into)."""
    trail, arrays = _reference(120, monkeypatch)
    compiled_learner_step()
    monkeypatch.setenv("HGDL_KERNEL", "1")
    machine = _machine()
    first = machine.learner(seed=4)
    assert _compiled(first)
    got = _drive(first, 60)
    first.save(tmp_path / "state.json")
    again = machine.restore(tmp_path / "state.json")
    assert _compiled(again)
    got += _drive(again, 60, first=60)
    assert got == trail
    _same(_arrays(again), arrays)


def test_other_schemes_keep_their_paths(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HGDL_KERNEL", "1")
    for scheme in ("pursuit", "lri", "ucb1"):
        learner = _machine(f"learning {{ scheme {scheme} }}").learner(seed=1)
        assert isinstance(learner._core, SingleRun), scheme
    assert learner_step.unsupported(_machine("learning { scheme lri }").learner()._hlsa) == (
        "the bottom stage's scheme is not the thesis's")


def test_the_step_refuses_indices_out_of_range(monkeypatch: pytest.MonkeyPatch) -> None:
    """The extension checks every index before it reads or writes the arrays."""
    compiled_learner_step()
    monkeypatch.setenv("HGDL_KERNEL", "1")
    learner = _machine().learner(seed=1)
    core, program = learner._core, learner.machine.program
    before = _arrays(learner)
    bottom, top = program.bottom, program.top
    for call in (
        lambda: core.choose_algorithm(0, bottom.size, 0.5),
        lambda: core.choose_algorithm(0, -1, 0.5),
        lambda: core.update_event(0, 0, bottom.width, 1.0),
        lambda: core.update_subset(0, top.size, 0, 1.0),
        lambda: core.derive_production(0, program.subset_automaton.shape[0], 0, 0.5),
        lambda: core.derive_production(0, 0, program.n_states, 0.5),
    ):
        with pytest.raises(IndexError, match="out of range"):
            call()
    with pytest.raises(TypeError):
        core.update_event(0, 0, 0)
    _same(_arrays(learner), before)
