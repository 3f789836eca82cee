"""The world models' batched hooks (hgdl.runtime.world_hooks): chosen by the rules of the module,
the same effect as the per-run hooks, and checked like them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.errors import HgdlRuntimeError
from hgdl.plants.furnace import FurnaceWorld
from hgdl.protocol import Batch
from hgdl.runtime import world_hooks
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.world_hooks import batched_form

ROOT = Path(__file__).resolve().parents[2]
FURNACE = ROOT / "examples" / "furnace.hgd"


class _PerRun:
    def begin_task(self, state, rng):
        self.drawn = rng.random()

    def features(self):
        return {"level": 1.0}


class _Both(_PerRun):
    @classmethod
    def begin_tasks(cls, batch):
        for w, rng in zip(batch.worlds, batch.rngs, strict=True):
            w.drawn = rng.random()

    @classmethod
    def features_of(cls, batch):
        return {"level": np.ones(len(batch))}


class _OverridesPerRun(_Both):
    def begin_task(self, state, rng):
        self.drawn = -1.0


def test_batched_form_rules():
    both = [_Both(), _Both()]
    assert batched_form(both, "begin_task") == _Both.begin_tasks
    assert batched_form(both, "features") == _Both.features_of
    assert batched_form([_PerRun()], "begin_task") is None  # none defined
    assert batched_form([_Both(), _PerRun()], "begin_task") is None  # two classes
    # a subclass overriding only the per-run hook keeps it; the other hook stays batched
    assert batched_form([_OverridesPerRun()], "begin_task") is None
    form = batched_form([_OverridesPerRun()], "features")
    assert form is not None and form.__func__ is _Both.features_of.__func__  # type: ignore
    assert batched_form([], "begin_task") is None


def _worlds_in_play(n: int) -> list[FurnaceWorld]:
    worlds = [FurnaceWorld() for _ in range(n)]
    for i, w in enumerate(worlds):  # aggregates, and set points applied: advance() runs
        w.non_melted.mass, w.non_melted.distance = 100.0 * i, 2.0
        w.applied_heat = 3.6e6 + 1e5 * i
    return worlds


def _state(w: FurnaceWorld) -> tuple:
    s = w.non_melted
    return (w.nitrogen, w.phase, w.demand, w.exchange, w.window, s.mass, s.distance, s.held)


def test_furnace_begin_tasks_is_begin_task_of_every_world():
    """Bit for bit: the same attributes and the same generator positions after 30 task runs."""
    n = 4
    per_run, batched = _worlds_in_play(n), _worlds_in_play(n)
    rngs_a = [np.random.default_rng(10 + i) for i in range(n)]
    rngs_b = [np.random.default_rng(10 + i) for i in range(n)]
    for it in range(30):
        states = tuple({"fuel": "methane" if (i + it) % 3 else "methane_n2"} for i in range(n))
        for w, st, g in zip(per_run, states, rngs_a, strict=True):
            w.begin_task(st, g)
        FurnaceWorld.begin_tasks(Batch(np.arange(n), it, tuple(batched), tuple(rngs_b), states))
        for a, b in zip(per_run, batched, strict=True):
            assert _state(a) == _state(b)
        features = FurnaceWorld.features_of(Batch(np.arange(n), it, tuple(batched), (), ()))
        for name in ("unmelted_area", "fining_distance"):
            assert features[name].tolist() == [w.features()[name] for w in per_run]
    assert [g.random() for g in rngs_a] == [g.random() for g in rngs_b]
    with pytest.raises(HgdlRuntimeError, match="unknown fuel state 'coal'"):
        FurnaceWorld.begin_tasks(Batch(np.arange(1), 0, (batched[0],), (rngs_b[0],),
                                       ({"fuel": "coal"},)))


def test_furnace_group_begins_task_runs_in_one_step_as_begin_task_of_every_world():
    """The same tuple of worlds, generators and states at every call (as the runtime passes
    them): while nothing moved, a task run is begun for the whole group in one step; the worlds
    then owe the draws and end in the state of per-run begin_task calls, bit for bit, also
    when a field is set between two calls, the states change or set points get applied."""
    n = 3
    methane = tuple({"fuel": "methane"} for _ in range(n))
    mixed = ({"fuel": "methane_n2"}, {"fuel": "methane"}, {"fuel": "methane_n2"})
    schedule = [methane] * 6 + [mixed] * 8

    def play(grouped: bool) -> tuple[list, list[float], list[int]]:
        worlds = tuple(FurnaceWorld() for _ in range(n))
        rngs = tuple(np.random.default_rng(20 + i) for i in range(n))
        seen, steps = [], []
        for it, states in enumerate(schedule):
            if it == 12:  # a field set between two task runs
                worlds[1].nitrogen = 0.5
            if it == 13:  # set points applied: the batch balance advances from now on
                for w in worlds:
                    w.applied_heat, w.non_melted.mass = 3.0e6, 50.0
            before = worlds[0]._group
            if grouped:
                FurnaceWorld.begin_tasks(Batch(np.arange(n), it, worlds, rngs, states))
            else:
                for w, st, g in zip(worlds, states, rngs, strict=True):
                    FurnaceWorld.begin_tasks(Batch(np.zeros(1, dtype=np.int64), it, (w,), (g,),
                                                   (st,)))
            steps.append(worlds[0]._group is before)
            seen.append([(w._undrawn, w.nitrogen, w.window) for w in worlds])
            if it == 10:  # the plant needs the draws: 11 task runs' of every world
                seen.append([(w.phase, w.demand, w.exchange, w._undrawn) for w in worlds])
        seen.append([_state(w) for w in worlds])
        return seen, [g.random() for g in rngs], steps

    grouped, per_run = play(True), play(False)
    assert grouped[:2] == per_run[:2]
    # one step while nothing moved: task runs 1-5 and 7-11 (the draws made after task run 10
    # leave the worlds owing none); not 0 (a new group), 6 (other states), 12 (nitrogen set),
    # 13 on (set points applied)
    assert [i for i, step in enumerate(grouped[2]) if step] == [1, 2, 3, 4, 5, 7, 8, 9, 10, 11]
    assert not any(per_run[2][1:])


@pytest.mark.parametrize("field", ["nitrogen", "nitrogen_fraction", "window", "applied_heat",
                                   "non_melted"])
def test_furnace_group_takes_the_full_pass_after_any_field_a_beginning_sets_or_reads(field):
    worlds = tuple(FurnaceWorld() for _ in range(2))
    rngs = tuple(np.random.default_rng(i) for i in range(2))
    states = ({"fuel": "methane_n2"},) * 2

    def begin() -> bool:
        before = worlds[0]._group
        FurnaceWorld.begin_tasks(Batch(np.arange(2), 0, worlds, rngs, states))
        return worlds[0]._group is before

    begin()
    assert begin()  # nothing moved: one step
    value = {"nitrogen": 0.9, "nitrogen_fraction": 0.3, "window": None, "applied_heat": None,
             "non_melted": worlds[1].non_melted}[field]
    setattr(worlds[1], field, value)  # even to the value it had
    assert not begin()
    assert [w.nitrogen for w in worlds] == [w.nitrogen_fraction for w in worlds]
    assert all(w.window is None for w in worlds) and begin()


def _run(monkeypatch: pytest.MonkeyPatch, batched: bool) -> tuple[list[np.ndarray], dict]:
    if not batched:
        monkeypatch.setattr(world_hooks, "batched_form", lambda worlds, hook: None)
    machine = hgdl.load(FURNACE)
    lock = Lockstep(machine.program, np.arange(2), None)
    assert (lock.hooks.forms["begin_task"] is not None) == batched
    issued = []
    for it in range(40):
        lock.step(it)
        issued.append(lock.issued.copy())
    raw = {k: v.copy() for k, v in lock.snapshot().items()}
    monkeypatch.undo()
    return issued, raw


def test_furnace_models_batched_hooks_change_nothing(monkeypatch: pytest.MonkeyPatch):
    """The furnace with its plant models (both commands issued in these 40 task runs): the
    batched hooks give the per-run hooks' commands and learning state, bit for bit."""
    issued_b, raw_b = _run(monkeypatch, True)
    issued_p, raw_p = _run(monkeypatch, False)
    assert {int(c) for row in issued_b for c in row} == {0, 1}
    assert all(np.array_equal(a, b) for a, b in zip(issued_b, issued_p, strict=True))
    assert raw_b.keys() == raw_p.keys()
    for key in raw_b:
        assert np.array_equal(raw_b[key], raw_p[key], equal_nan=True), key


class _BadFeatures(_Both):
    answer: object = None

    @classmethod
    def features_of(cls, batch):
        return cls.answer


@pytest.mark.parametrize(("answer", "message"), [
    ({"other": np.ones(2)}, "'level' is missing"),
    ([1.0, 2.0], "'level' is missing"),
    ({"level": np.ones(3)}, r"features_of returned 'level' of shape \(3,\); expected \(2,\)"),
    ({"level": ["a", "b"]}, "feature 'level' is not a number array"),
])
def test_batched_features_are_checked(answer, message):
    machine = hgdl.load(FURNACE, scenario="thesis")
    hooks = world_hooks.WorldHooks(machine.program, [_BadFeatures(), _BadFeatures()],
                                   [np.random.default_rng(0)] * 2, np.arange(2))
    _BadFeatures.answer = answer
    with pytest.raises(HgdlRuntimeError, match=message):
        hooks.features(0, ("level",))
    _BadFeatures.answer = {"level": [1, 2]}
    assert hooks.features(0, ("level",))["level"].tolist() == [1.0, 2.0]


def test_batched_hook_errors_name_the_hook():
    class Failing(_Both):
        @classmethod
        def begin_tasks(cls, batch):
            raise ValueError("no fuel line")

    machine = hgdl.load(FURNACE, scenario="thesis")
    hooks = world_hooks.WorldHooks(machine.program, [Failing()], [np.random.default_rng(0)],
                                   np.arange(1))
    with pytest.raises(HgdlRuntimeError, match="world model begin_task raised ValueError: no fuel"):
        hooks.begin_task(0, np.zeros((1, 1), dtype=np.int64), np.zeros(1, dtype=np.int64))


def test_furnace_draws_when_the_plant_needs_them_as_if_at_begin_task():
    """Task runs begun without the plant running (a table-driven scenario) draw nothing; the
    first use draws them all, in order: the values and the generator's position are those of
    drawing (phase, demand, ln kappa) at every begin_task."""
    w = FurnaceWorld()

    def begin(state: dict[str, str], rng: np.random.Generator) -> None:
        FurnaceWorld.begin_tasks(Batch(np.zeros(1, dtype=np.int64), 0, (w,), (rng,), (state,)))

    rng, twin = np.random.default_rng(5), np.random.default_rng(5)
    untouched = np.random.default_rng(5).random()
    for _ in range(7):
        begin({"fuel": "methane"}, rng)
    assert rng.random() == untouched  # nothing drawn yet (this draw is the stream's first)
    rng, twin = np.random.default_rng(6), np.random.default_rng(6)
    for _ in range(7):
        begin({"fuel": "methane_n2"}, rng)
    low, high = w.demand_range
    for _ in range(7):  # what begin_task drew before the draws were made on first use
        phase = twin.random()
        demand = float(twin.uniform(low, high))
        exchange = float(np.exp(w.exchange_noise * twin.standard_normal()))
    assert (w.exchange, w.phase, w.demand) == (exchange, phase, demand)
    assert w.nitrogen == w.nitrogen_fraction
    assert rng.random() == twin.random()
    w.begin_task({"fuel": "methane"}, rng)  # one run (the on-line learner): drawn at once
    twin.random(), twin.random(), twin.standard_normal()
    assert rng.random() == twin.random()


def test_furnace_features_reused_only_while_nothing_moved():
    """features_of hands back its last (read-only) arrays while no NonMelted field was set, and
    recomputes them - the values of features() - as soon as one is, or for other worlds."""
    worlds = _worlds_in_play(3)
    batch = Batch(np.arange(3), 0, tuple(worlds), (), ())
    first = FurnaceWorld.features_of(batch)
    assert FurnaceWorld.features_of(batch) is first
    with pytest.raises(ValueError, match="read-only"):
        first["unmelted_area"][0] = 0.0
    for field, value in (("mass", 7.0), ("distance", 0.5), ("density", 1000.0), ("layer", 0.1)):
        setattr(worlds[1].non_melted, field, value)
        now = FurnaceWorld.features_of(batch)
        assert now is not first
        for name in ("unmelted_area", "fining_distance"):
            assert now[name].tolist() == [w.features()[name] for w in worlds]
        first = now
    others = _worlds_in_play(3)  # equal values, other worlds: not the same answer object
    assert FurnaceWorld.features_of(Batch(np.arange(3), 0, tuple(others), (), ())) is not first
    fewer = FurnaceWorld.features_of(Batch(np.arange(2), 0, tuple(others[:2]), (), ()))
    assert fewer["unmelted_area"].shape == (2,)


def test_one_batch_per_task_run_holds_the_true_states_for_both_hooks():
    """A task run's features and beginning are passed one Batch, holding the runs' true states;
    the next task run, other states or renewed worlds get a new one."""
    seen: list[Batch] = []

    class Recording(_Both):
        @classmethod
        def begin_tasks(cls, batch):
            seen.append(batch)

        @classmethod
        def features_of(cls, batch):
            seen.append(batch)
            return {"level": np.ones(len(batch))}

    machine = hgdl.load(FURNACE, scenario="thesis")
    worlds = [Recording(), Recording()]
    hooks = world_hooks.WorldHooks(machine.program, worlds, [np.random.default_rng(0)] * 2,
                                   np.arange(2))
    values = np.array([[0], [1]])
    true_s = machine.program.state_index(values)
    for iteration in (0, 1):
        hooks.features(iteration, ("level",), values, true_s)
        hooks.begin_task(iteration, values, true_s)
    first, again, second, again_second = seen
    assert first is again and second is again_second and first is not second
    assert (first.iteration, second.iteration) == (0, 1)
    assert [dict(s) for s in first.states] == [machine.program.state_dict(v) for v in values]
    hooks.begin_task(1, values[::-1], true_s[::-1])  # other states: another batch
    assert seen[-1] is not second and seen[-1].states == second.states[::-1]
    hooks.features(1, ("level",))  # no states given: a batch without them
    assert seen[-1].states == ()
    worlds[:] = [Recording(), Recording()]
    hooks.renewed()
    hooks.begin_task(1, values, true_s)
    assert seen[-1].worlds == tuple(worlds) and seen[-1] is not second
