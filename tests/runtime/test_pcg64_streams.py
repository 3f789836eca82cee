"""The choice streams in C (hgdl.runtime.streams.ChoiceStreams, the kernel's hlsa_pcg64_*): numpy's
PCG64 with numpy's bits, for many seeds, sets of runs and lengths of rows; handed over to numpy
generators at the state the C drew to; the plant generators made only when read.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.runtime import kernel
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.streams import ChoiceStreams, PlantStreams, choice_generator, plant_generators

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.xdist_group("kernel")

#: seeds of one to three 32-bit words, the largest 64-bit one, and a three-word one (2**64 + 3)
SEEDS = (0, 1, 7, 12345, 2**31 - 1, 2**32, 2**32 + 5, 2**63 + 11, 2**64 - 1, 2**64 + 3)
#: sets of run indices: the first few, sparse ones up to the last 32-bit index, many
RUNS = (np.arange(3), np.array([0, 5, 2**32 - 1]), np.arange(0, 1000, 37))


def _draw(library: kernel.Library, streams: ChoiceStreams, rows: int, size: int) -> np.ndarray:
    """(rows, runs, size) uniforms from the streams' C states, as Kernel.draw lays them out."""
    states = streams.states(library.pcg64_seed)
    assert states is not None
    n = len(streams)
    block = np.empty((rows, n, size))
    library.pcg64_uniforms(n, rows, size, size, n * size, states.ctypes.data, block.ctypes.data)
    return block


@pytest.mark.parametrize("seed", SEEDS)
def test_the_c_streams_are_numpys_for_every_seed_runs_and_row_length(
        library: kernel.Library, seed: int) -> None:
    for runs in RUNS:
        streams = ChoiceStreams(seed, runs)
        twins = [choice_generator(seed, int(r)) for r in runs]
        for rows, size in ((1, 1), (3, 7), (64, 5), (2, 129)):
            block = _draw(library, streams, rows, size)
            for r, twin in enumerate(twins):
                np.testing.assert_array_equal(block[:, r], twin.random((rows, size)),
                                              err_msg=f"seed {seed}, run {runs[r]}")


@pytest.mark.parametrize("drawn", [0, 1, 40])
def test_the_numpy_generators_continue_where_the_c_stopped(
        library: kernel.Library, drawn: int) -> None:
    runs = np.array([0, 3, 9, 2**32 - 1])
    streams = ChoiceStreams(17, runs)
    if drawn:
        _draw(library, streams, drawn, 3)
    made = streams.numpy_generators()
    assert streams.states(library.pcg64_seed) is None  # numpy's generators hold them now
    assert streams.numpy_generators() is made
    for r, g in zip(runs.tolist(), made, strict=True):
        twin = choice_generator(17, r)
        twin.random(3 * drawn)
        assert g.bit_generator.state == twin.bit_generator.state
        assert g.bit_generator.seed_seq.spawn_key == (r, 0)  # the seed sequence stands for it
        np.testing.assert_array_equal(g.random(11), twin.random(11))
        np.testing.assert_array_equal(g.integers(0, 10, 5), twin.integers(0, 10, 5))


def test_seeds_the_c_does_not_seed_are_numpys_generators(library: kernel.Library) -> None:
    for seed, runs in ((-1, np.arange(2)), (5, np.array([2**32]))):
        streams = ChoiceStreams(seed, runs)
        assert streams.states(library.pcg64_seed) is None
    streams = ChoiceStreams(5, np.array([2**32]))  # numpy's own seed sequence of the run
    assert (streams.numpy_generators()[0].bit_generator.state
            == choice_generator(5, 2**32).bit_generator.state)
    streams = ChoiceStreams(np.int64(4), np.arange(2))  # a numpy integer seed: seeded in C
    assert streams.states(library.pcg64_seed) is not None


def test_a_group_draws_in_c_until_its_generators_are_read(
        library: kernel.Library, monkeypatch: pytest.MonkeyPatch,
        tmp_path: Path) -> None:
    """The kernel's blocks come from the C states; ``numpy_generators()`` mid-simulation hands
    the streams to numpy's generators; the runs are the same as a group's that never drew in C
    (the numpy path's)."""
    program = hgdl.load(ROOT / "examples" / "inspection.hgd").program
    ids = np.arange(6)
    monkeypatch.setattr(kernel, "load", lambda build: library)
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    in_c, handed = Lockstep(program, ids, None), Lockstep(program, ids, None)
    monkeypatch.setenv(kernel.ENVIRONMENT, "0")
    numpy_path = Lockstep(program, ids, None)
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    for lock in (in_c, handed):
        lock.kernel = kernel.attach(lock, 1)
        assert lock.kernel is not None
    for it in range(150):
        if it == 70:
            assert in_c.choice.states(library.pcg64_seed) is not None
            handed.numpy_generators()  # made now, from where the C drew to
        expected = numpy_path.step(it)
        for lock in (in_c, handed):
            for got, want in zip(lock.step(it), expected, strict=True):
                np.testing.assert_array_equal(got, want, err_msg=f"task run {it}")
    assert in_c.choice._generators is None and handed.choice._generators is not None


def test_the_plant_generators_are_made_when_first_read() -> None:
    streams = PlantStreams(3, np.arange(4))
    assert len(streams) == 4 and streams._made is None
    first = streams[1]
    assert streams._made is not None and list(streams) == streams._made
    assert streams[1:3] == streams._made[1:3] and first is streams._made[1]
    for g, twin in zip(streams, plant_generators(3, np.arange(4)), strict=True):
        assert g.bit_generator.state == twin.bit_generator.state


def test_the_furnace_thesis_group_makes_no_plant_generator(monkeypatch: pytest.MonkeyPatch) -> None:
    """The table-driven scenario's world model only feeds the trigger: its task runs' draws are
    owed, never made, so no plant generator is made."""
    program = hgdl.load(ROOT / "examples" / "furnace.hgd", scenario="thesis").program
    monkeypatch.setenv(kernel.ENVIRONMENT, "0")
    lock = Lockstep(program, np.arange(5), None)
    lock.run(30)
    assert isinstance(lock.plant_rngs, PlantStreams) and lock.plant_rngs._made is None
    assert all(w._undrawn == 30 for w in lock.worlds)


def test_numpys_generators_are_imported_before_the_fork_only_where_the_runs_make_them() -> None:
    """:func:`hgdl.runtime.simulate.import_for_workers` imports numpy.random (with the seeded
    sequences' module) for workers that will make generators: the numpy path's choice streams,
    implementations' plant generators; not for a table-driven machine whose kernel draws in C."""
    script = (
        "import sys, hgdl\n"
        "from hgdl.runtime.simulate import import_for_workers\n"
        "program = hgdl.load(sys.argv[1], scenario=sys.argv[2] or None).program\n"
        "assert 'numpy.random' not in sys.modules\n"
        "import_for_workers(program, sys.argv[3] == 'c')\n"
        "print('numpy.random' in sys.modules, 'hgdl.runtime.seeded' in sys.modules)\n")
    for example, scenario, where, expected in (
            ("inspection.hgd", "", "c", "False False"),
            ("inspection.hgd", "", "numpy", "True True"),
            ("furnace.hgd", "thesis", "c", "False False"),  # a world that never draws
            ("furnace.hgd", "", "c", "True True")):  # implementations draw
        done = subprocess.run([sys.executable, "-c", script, str(ROOT / "examples" / example),
                               scenario, where], capture_output=True, text=True, timeout=120,
                              cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)))
        assert done.returncode == 0, done.stderr
        assert done.stdout.split("\n")[-2] == expected, (example, where, done.stdout)


@pytest.mark.parametrize("setting", ["1", "0"])
def test_the_workers_are_told_whether_the_kernel_draws_the_streams(
        setting: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """run_simulation passes ``streams_in_c`` True to import_for_workers exactly where the
    kernel is prepared (its library built), False on the numpy path."""
    from hgdl.runtime import simulate

    if setting == "1" and kernel.load(build=True) is None:
        pytest.skip("no C compiler")
    told: list[bool] = []
    monkeypatch.setenv(kernel.ENVIRONMENT, setting)
    monkeypatch.setattr(simulate, "import_for_workers",
                        lambda program, streams_in_c=False: told.append(streams_in_c))
    program = hgdl.load(ROOT / "examples" / "inspection.hgd").program
    simulate.run_simulation(program, runs=4, iterations=3, jobs=2)
    assert told == [setting == "1"]


class _PerRunWorld:
    def begin_task(self, state: object, rng: np.random.Generator) -> None:
        rng.random()


class _BatchedWorld(_PerRunWorld):
    @classmethod
    def begin_tasks(cls, batch: object) -> None:
        pass


class _OverridesPerRun(_BatchedWorld):
    def begin_task(self, state: object, rng: np.random.Generator) -> None:
        rng.random()


def test_a_world_model_handed_its_generators_per_run() -> None:
    from hgdl.runtime.world_hooks import hands_generators

    assert hands_generators(_PerRunWorld) and hands_generators(_OverridesPerRun)
    assert not hands_generators(_BatchedWorld) and not hands_generators(object)
    assert hands_generators(lambda: _BatchedWorld())  # not a class: its models' hooks unknown


def test_a_kernel_without_pcg64_draws_through_numpys_generators(
        library: kernel.Library, monkeypatch: pytest.MonkeyPatch) -> None:
    """Where the compiler has no 128-bit integer the library has no hlsa_pcg64_* (None): the
    kernel's blocks are the numpy generators' numbers, the same as the C PCG64's."""
    program = hgdl.load(ROOT / "examples" / "inspection.hgd").program
    ids = np.arange(4)
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    without = dataclasses.replace(library, pcg64_uniforms=None, pcg64_seed=None)
    blocks = []
    for found in (library, without):
        monkeypatch.setattr(kernel, "load", lambda build, found=found: found)
        lock = Lockstep(program, ids, None)
        lock.kernel = kernel.attach(lock, 1)
        assert lock.kernel is not None
        block = np.empty((5, 4, 3))
        lock.kernel.draw(block)
        blocks.append(block)
        assert (lock.choice._generators is None) == (found is library)
    np.testing.assert_array_equal(blocks[0], blocks[1])
