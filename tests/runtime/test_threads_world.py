"""Groups of runs on threads with a world model (hgdl.runtime.threads): a world model class
that declares itself thread-safe (``__hgdl_thread_safe__``, hgdl.protocol) may share the
process; the furnace's world keeps no state in its modules, so concurrent groups give what the
same groups give one after the other."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

import numpy as np

import hgdl
from hgdl.plants.furnace import FurnaceWorld
from hgdl.plants.furnace.batch import NonMelted
from hgdl.protocol import Batch, is_thread_safe
from hgdl.runtime import workers

ROOT = Path(__file__).resolve().parents[2]
FURNACE = ROOT / "examples" / "furnace.hgd"


def _switching_often():  # type: ignore[no-untyped-def]
    """Thread switches as often as Python allows, for the block's duration."""
    class Often:
        def __enter__(self) -> None:
            self.interval = sys.getswitchinterval()
            sys.setswitchinterval(1e-6)

        def __exit__(self, *exc: object) -> None:
            sys.setswitchinterval(self.interval)

    return Often()


def _worlds(n: int, mass: float) -> tuple[FurnaceWorld, ...]:
    worlds = tuple(FurnaceWorld() for _ in range(n))
    for i, w in enumerate(worlds):
        w.non_melted = NonMelted(mass=mass * (i + 1), distance=1.0 + 0.1 * i)
    return worlds


def test_furnace_worlds_of_concurrent_groups_read_their_own_features():
    """Two groups of furnace worlds (different sizes, different aggregates) begin task runs and
    read their features on two threads at once, switching every microsecond: each reads its
    own, and begins its task runs in one step after the first (with module-wide counters, each
    group's first beginning made the other's next one go world by world, and so on)."""
    groups = [_worlds(5, 400.0), _worlds(3, 900.0)]
    expected = [{"unmelted_area": np.array([w.non_melted.area for w in ws]),
                 "fining_distance": np.array([w.non_melted.distance for w in ws])}
                for ws in groups]
    wrong: list[str] = []
    start = threading.Barrier(len(groups))

    def group(k: int) -> None:
        worlds = groups[k]
        rngs = tuple(np.random.default_rng(i) for i in range(len(worlds)))
        states = tuple({"fuel": "methane"} for _ in worlds)
        start.wait()
        for it in range(3000):
            batch = Batch(np.arange(len(worlds)), it, worlds, rngs, states)
            got = FurnaceWorld.features_of(batch)
            FurnaceWorld.begin_tasks(batch)
            if it == 0:
                first = worlds[0]._group
            elif worlds[0]._group is not first:  # the other group's beginnings moved it
                wrong.append(f"group {k} task run {it}: begun world by world")
                return
            for name, values in expected[k].items():
                if not np.array_equal(got[name], values):
                    wrong.append(f"group {k} task run {it}: {name} {got[name]}")
                    return

    with _switching_often():
        running = [threading.Thread(target=group, args=(k,)) for k in range(len(groups))]
        for t in running:
            t.start()
        for t in running:
            t.join()
    assert wrong == []


def _batch(worlds: tuple[FurnaceWorld, ...], iteration: int = 0) -> Batch:
    rngs = tuple(np.random.default_rng(i) for i in range(len(worlds)))
    return Batch(np.arange(len(worlds)), iteration, worlds, rngs,
                 tuple({"fuel": "methane"} for _ in worlds))


def test_furnace_groups_of_worlds_share_no_state():
    """What one group of worlds does leaves another's state alone: its one-step beginning of a
    task run and its features' arrays are its own (with module-wide counters and caches, one
    group's change or look-up made the other begin its task runs world by world and look its
    features up again)."""
    a, b = _batch(_worlds(4, 300.0)), _batch(_worlds(2, 700.0))
    for batch in (a, b):
        FurnaceWorld.begin_tasks(batch)
        FurnaceWorld.begin_tasks(batch)
    group_a = a.worlds[0]._group
    features_a = FurnaceWorld.features_of(a)
    b.worlds[1].applied_heat = 4.0e6  # b's set points: b's next task run advances its balance
    b.worlds[0].non_melted = NonMelted(mass=50.0)
    FurnaceWorld.features_of(b)
    FurnaceWorld.begin_tasks(b)
    FurnaceWorld.begin_tasks(a)
    assert a.worlds[0]._group is group_a and group_a.begun == 2  # still in one step
    assert FurnaceWorld.features_of(a) is features_a  # the same arrays, not looked up again
    assert b.worlds[0]._group is not group_a
    # and a change of a's own is seen by a
    a.worlds[2].non_melted = NonMelted(mass=10.0)
    assert FurnaceWorld.features_of(a)["unmelted_area"][2] == NonMelted(mass=10.0).area
    FurnaceWorld.begin_tasks(a)
    assert a.worlds[0]._group is not group_a


class _Plain:
    """A world model that declares nothing."""


class _Declared:
    __hgdl_thread_safe__ = True


class _Inherits(_Declared):
    """Declares nothing itself: it may have added state of its own."""


class _Mistaken:
    __hgdl_thread_safe__ = "yes"  # only True declares


def test_only_a_world_model_class_that_declares_itself_thread_safe_shares_threads():
    assert is_thread_safe(FurnaceWorld)
    assert is_thread_safe(_Declared)
    assert not is_thread_safe(_Plain)
    assert not is_thread_safe(_Inherits)
    assert not is_thread_safe(_Mistaken)
    assert not is_thread_safe(lambda: None)
    import dataclasses

    thesis = hgdl.load(FURNACE, scenario="thesis").program
    assert workers.runs_on_threads(thesis)
    for factory, on_threads in [(_Plain, False), (_Declared, True), (_Inherits, False)]:
        world = dataclasses.replace(thesis.world, factory=factory)
        machine = dataclasses.replace(thesis.machine, world=world)
        program = dataclasses.replace(thesis, machine=machine)
        assert program.world.factory is factory
        assert workers.runs_on_threads(program) is on_threads
    # a machine that runs implementations never shares threads, whatever its world declares
    assert not workers.runs_on_threads(hgdl.load(FURNACE).program)
