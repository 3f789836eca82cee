"""The learner and the lockstep simulation make the same choices and reach the same learning
state, bit for bit, when the learner is handed the uniforms one lockstep run draws.

The lockstep simulation lays each task run's uniforms out in a block (derivation choices, event
choices, outcomes); the learner draws one uniform at a time.  Feeding the learner the lockstep
run's uniforms in the order it asks for them (production choices, then each step's algorithm
choice and outcome) must give the same tasks, the same algorithms and identical arrays after
every task run: for the schemes with the learner's one-run path on Python numbers and for those
it runs on arrays, with the thesis's acceleration, priors, forgetting and direct reinforcement.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import pytest
from compiled_step import compiled_learner_step

import hgdl
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.single_run import SingleRun

ROBOT = (Path(__file__).resolve().parents[2] / "bench" / "robot_tables.hgd").read_text()
LEARNING = {
    "thesis": "learning { scheme thesis }",
    "thesis, priors and Fu's acceleration": "learning { priors yes  acceleration fu }",
    "thesis, forgetting": "learning { forgetting { reliability 0.97  algorithm 0.98  "
                          "production 0.98 } }",
    "thesis, direct reinforcement": "learning { reinforcement direct }",
    "pursuit": "learning { scheme pursuit { lambda 0.2 } }",
    "lri": "learning { scheme lri }",
    "lri, direct reinforcement": "learning { scheme lri  reinforcement direct }",
    "lrp": "learning { scheme lrp { reward 0.1  penalty 0.02 } }",
    "ucb1": "learning { scheme ucb1 }",
    "ucb1, discounted": "learning { scheme ucb1 { c 0.5 }  forgetting { algorithm 0.9  "
                        "production 0.95 } }",
    "thompson": "learning { scheme thompson }",
}
SLOW = {"thompson"}  # the schemes the learner runs on arrays of one run
#: the learner's paths: compiled (HGDL_KERNEL=1: the thesis's scheme) or not (HGDL_KERNEL=0)
PATHS = {"compiled": "1", "python": "0"}


def _path(learner: hgdl.Learner) -> str:
    """The path the learner's episodes take."""
    if isinstance(learner._core, SingleRun):
        return "python"
    return "arrays" if learner._core is learner._hlsa else "compiled"


def _expected(name: str, path: str) -> str:
    if name in SLOW:
        return "arrays"
    return "compiled" if path == "compiled" and name.startswith("thesis") else "python"


@pytest.fixture
def compiled() -> None:
    """The compiled step can be had (else the test is skipped: no compiler here)."""
    compiled_learner_step()


class _Outcomes:
    """Stands for the learner's choice stream where a step draws its outcome."""

    def __init__(self, queue: deque[float]) -> None:
        self.queue = queue

    def one(self) -> float:
        return self.queue.popleft()


def _feeder(u: np.ndarray, where: int | slice | None) -> object:
    return None if where is None else u[where]


@pytest.mark.parametrize("path", list(PATHS))
@pytest.mark.parametrize("name", list(LEARNING))
def test_learner_makes_the_lockstep_runs_choices(name: str, path: str,
                                                 monkeypatch: pytest.MonkeyPatch,
                                                 request: pytest.FixtureRequest) -> None:
    if path == "compiled":
        request.getfixturevalue("compiled")
    monkeypatch.setenv("HGDL_KERNEL", PATHS[path])
    text = ROBOT.replace('"case study 2, table-driven (for benchmarks)"',
                         '"case study 2, table-driven (for benchmarks)"\n' + LEARNING[name])
    text += "\nsimulation { runs 1  iterations 60  seed 7 }\n"
    machine = hgdl.loads(text)
    lock = Lockstep(machine.program, np.arange(1))
    learner = machine.learner(seed=7)
    assert _path(learner) == _expected(name, path)
    lay = lock.layout
    for it in range(60):
        tasks, _ = lock.step(it)
        u = lock.uniforms(it)[0]
        top = deque(_feeder(u, lay.production_choice(d)) for d in range(lay.derivation))
        bottom = deque(_feeder(u, lay.choice(l)) for l in range(lay.positions))
        learner._draw_top = top.popleft  # type: ignore[assignment]
        learner._draw_bottom = bottom.popleft  # type: ignore[assignment]
        learner._stream = _Outcomes(deque(u[lay.outcome(l)] for l in range(lay.positions)))  # type: ignore[assignment]
        episode = learner.start()
        chosen = []
        for step in episode:
            chosen.append(step._slot)
            step.execute()
        episode.finish()
        n = len(episode.task)
        assert list(tasks[0, :n]) == episode._events and (n == lay.positions or tasks[0, n] < 0)
        assert list(lock.last_algorithms[0, :n]) == chosen, (it, name)
        for stage in ("bottom", "top"):
            simulated = getattr(lock.hlsa, stage).state
            learned = getattr(learner._hlsa, stage).state
            assert simulated.keys() == learned.keys()
            for key in simulated:
                assert np.array_equal(simulated[key], learned[key]), (name, it, stage, key)
    # the runs learned something: several algorithms of e2 were tried
    tried = learner._hlsa.bottom.state["observations"][0].sum(axis=0)
    assert (tried > 0).sum() >= 3


def test_ordered_sum_gives_numpys_sum() -> None:
    """The one-run path's sums: numpy's bits for every length (pairwise from eight terms)."""
    from hgdl.runtime.single_run import ordered_sum

    rng = np.random.default_rng(3)
    for n in range(0, 40):
        for _ in range(20):
            x = rng.random((2, n)) * rng.random()
            assert ordered_sum(x[1].tolist()) == np.sum(x, axis=-1)[1], n


@pytest.mark.parametrize("name", sorted(set(LEARNING) - SLOW))
def test_one_run_path_matches_the_array_path(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The learner on Python numbers and the same learner on arrays of one run (the HLSA's
    plain-integer path), driven alike for 300 episodes in both environment states: the same
    choices and identical arrays."""
    import hgdl.runtime.learner as learner_module

    text = ROBOT.replace('"case study 2, table-driven (for benchmarks)"',
                         '"case study 2, table-driven (for benchmarks)"\n' + LEARNING[name])
    machine = hgdl.loads(text)
    monkeypatch.setenv("HGDL_KERNEL", "0")
    fast = machine.learner(seed=3)
    monkeypatch.setattr(learner_module, "single_run", lambda hlsa: hlsa)
    slow = machine.learner(seed=3)
    assert _path(fast) == "python" and _path(slow) == "arrays"
    _same_learning(name, fast, slow)


@pytest.mark.usefixtures("compiled")
@pytest.mark.parametrize("name", [n for n in LEARNING if n.startswith("thesis")])
def test_compiled_step_matches_the_python_path(name: str,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled step and the one-run path on Python numbers, driven alike for 300 episodes
    in both environment states: the same choices and identical arrays."""
    text = ROBOT.replace('"case study 2, table-driven (for benchmarks)"',
                         '"case study 2, table-driven (for benchmarks)"\n' + LEARNING[name])
    machine = hgdl.loads(text)
    monkeypatch.setenv("HGDL_KERNEL", "1")
    fast = machine.learner(seed=3)
    monkeypatch.setenv("HGDL_KERNEL", "0")
    slow = machine.learner(seed=3)
    assert _path(fast) == "compiled" and _path(slow) == "python"
    _same_learning(name, fast, slow)


def _same_learning(name: str, fast: hgdl.Learner, slow: hgdl.Learner) -> None:
    """Both learners driven alike for 300 episodes: the same tasks and algorithms, identical
    arrays."""
    verdicts = (np.random.default_rng(11).random(300 * 8) < 0.7).tolist()
    k = 0
    for it in range(300):
        state = {"lights": "on" if it % 3 else "off"}
        trails = []
        for learner in (fast, slow):
            j = k
            episode = learner.start(state=state)
            for step in episode:
                step.report(success=verdicts[j])
                j += 1
            episode.finish()
            trails.append((episode.task, [s.algorithm for s in episode.steps]))
        k = j
        assert trails[0] == trails[1], (name, it)
    for stage in ("bottom", "top"):
        a, b = getattr(fast._hlsa, stage).state, getattr(slow._hlsa, stage).state
        for key in a:
            assert np.array_equal(a[key], b[key]), (name, stage, key)


def test_one_call_step_only_where_the_scheme_defines_it() -> None:
    """Observation and reinforcement fused (``learn_one``) only where the classes defining the
    scheme's observe and reinforce define it: never another scheme's reinforcement."""
    from hgdl.runtime.single_run import _learn_one
    from hgdl.schemes.linear import LinearRewardInaction, LinearRewardPenalty
    from hgdl.schemes.pursuit import Pursuit
    from hgdl.schemes.thesis import Thesis
    from hgdl.schemes.ucb import UCB1

    for cls, fused in ((Thesis, True), (Pursuit, True), (LinearRewardInaction, False),
                       (LinearRewardPenalty, False), (UCB1, False)):
        scheme = cls.__new__(cls)
        got = _learn_one(scheme)
        assert (got is not None) == fused, cls
        if fused:
            assert got.__func__ is cls.learn_one
