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


class _Outcomes:
    """Stands for the learner's choice stream where a step draws its outcome."""

    def __init__(self, queue: deque[float]) -> None:
        self.queue = queue

    def one(self) -> float:
        return self.queue.popleft()


def _feeder(u: np.ndarray, where: int | slice | None) -> object:
    return None if where is None else u[where]


@pytest.mark.parametrize("name", list(LEARNING))
def test_learner_makes_the_lockstep_runs_choices(name: str) -> None:
    text = ROBOT.replace('"case study 2, table-driven (for benchmarks)"',
                         '"case study 2, table-driven (for benchmarks)"\n' + LEARNING[name])
    text += "\nsimulation { runs 1  iterations 60  seed 7 }\n"
    machine = hgdl.loads(text)
    lock = Lockstep(machine.program, np.arange(1))
    learner = machine.learner(seed=7)
    assert isinstance(learner._core, SingleRun) == (name not in SLOW)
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
    fast = machine.learner(seed=3)
    monkeypatch.setattr(learner_module, "single_run", lambda hlsa: hlsa)
    slow = machine.learner(seed=3)
    assert isinstance(fast._core, SingleRun) and not isinstance(slow._core, SingleRun)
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
