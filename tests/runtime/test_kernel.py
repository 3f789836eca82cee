"""The compiled lockstep kernel (hgdl.runtime.kernel) against the numpy path it replaces.

The kernel must give bit-identical results: every output of every table-driven example and
scenario, every step's tasks, choices and outcomes and the learning state after every step of
machines that use each learning setting; whatever the number of jobs; with the prefix property.
Without a compiler the numpy path runs after one warning; a small job never pays the compiler.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl import native
from hgdl.runtime import kernel
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.program import compile_machine

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

pytestmark = pytest.mark.xdist_group("kernel")

#: every learning setting the kernel implements, in one machine: two state variables (a schedule
#: and a Markov chain), observed; an event of ten algorithms with ties and priors (pairwise sums
#: over more than 8 slots), one of a single algorithm, one that aborts; a production of ten
#: events (a production-cost sum over more than 8 events); empty productions; recursion with a
#: bound; a directly reinforced subset; forgetting of all three kinds, Fu's acceleration; a
#: second command issued by Pr{c|x}.
FEATURES = """
machine features "every learning setting of the thesis's scheme"
environment {
    light in {on, off} = on
    fuel in {gas, oil} = gas
    schedule { at 7: fuel = oil  at 15: fuel = gas }
    chain light { on: [0.8, 0.2], off: [0.3, 0.7] }
    observed yes
}
simulation { runs 7  iterations 40  seed 3 }
learning {
    forgetting { reliability 0.97  algorithm 0.98  production 0.95 }
    acceleration fu
    priors yes
    empty_reliability 0.4
}
event wide {
    sees light
    algorithm w0 { cost 0.1  reliability { on: 0.6, off: 0.3 }  prior 0.5 confidence 3 }
    algorithm w1 { cost 0.1  reliability { on: 0.6, off: 0.3 } }
    algorithm w2 { cost 0.2  reliability { on: 0.7, off: 0.5 }  prior 0.9 confidence 1 }
    algorithm w3 { cost 0.3  reliability { on: 0.8, off: 0.2 } }
    algorithm w4 { cost 0.0  reliability { on: 0.3, off: 0.9 } }
    algorithm w5 { cost 0.1  reliability { on: 0.9, off: 0.1 } }
    algorithm w6 { cost 0.1  reliability { on: 0.5, off: 0.5 } }
    algorithm w7 { cost 0.2  reliability { on: 0.4, off: 0.6 } }
    algorithm w8 { cost 0.4  reliability { on: 0.95, off: 0.05 } }
    algorithm w9 { cost 0.0  reliability { on: 0.2, off: 0.8 } }
}
event one {
    sees fuel
    algorithm only { cost 0.2  reliability { gas: 0.9, oil: 0.4 } }
}
event gate {
    sees fuel
    on failure abort
    learning { acceleration none  forgetting { reliability 1 } }
    algorithm g0 { cost 0  reliability { gas: 0.7, oil: 0.9 } }
    algorithm g1 { cost 0.05  reliability { gas: 0.85, oil: 0.6 } }
}
event tail {
    algorithm t0 { cost 0  reliability 0.6 }
    algorithm t1 { cost 0.1  reliability 0.75 }
    algorithm t2 { cost 0.1  reliability 0.75 }
}
command main {
    S -> gate A      [0.4]
    S -> A           [0.3]
    S -> tail tail tail tail tail tail tail tail tail tail  [0.3]
    A -> wide one R
    A -> one
    A ->
    R -> tail R
    R -> wide
    bound 6
    learning A { reinforcement direct }
}
command other {
    T -> one T2
    T2 -> tail
    T2 -> gate wide
}
commands {
    issue { main: 0.7, other: 0.3 }
    issue { main: 0.2, other: 0.8 } when light = off
}
"""


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh cache directory and a fresh process state of the loader."""
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(native, "_WARNED", set())
    monkeypatch.setattr(kernel, "_LOADED", {})
    return tmp_path / "cache"


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache directory holding the kernel (built once for the module)."""
    where = tmp_path_factory.mktemp("kernel-cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("HGDL_CACHE_DIR", str(where))
    mp.setattr(kernel, "_LOADED", {})
    assert kernel.load(build=True) is not None, "the C compiler must work for these tests"
    mp.undo()
    return where


@pytest.fixture
def compiled(built: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HGDL_CACHE_DIR", str(built))
    monkeypatch.setattr(kernel, "_LOADED", {})


def _table_driven_cases() -> list[tuple[str, str | None]]:
    cases = []
    for path in sorted(EXAMPLES.glob("*.hgd")):
        model = hgdl.load(path).model
        for scenario in [None, *(s.name for s in model.scenarios)]:
            if kernel.unsupported(compile_machine(model, scenario)) is None:
                cases.append((path.name, scenario))
    return cases


CASES = _table_driven_cases()


def _document(results: hgdl.Results) -> str:
    doc = results.to_dict()
    doc.pop("elapsed_seconds", None)
    return json.dumps(doc, sort_keys=True)  # floats by repr: equal strings are equal bits


def _simulate(monkeypatch: pytest.MonkeyPatch, use: str, machine: hgdl.Machine,
              **options: int) -> hgdl.Results:
    """Simulate with ``HGDL_KERNEL=use``, checking in process which path ran."""
    monkeypatch.setenv(kernel.ENVIRONMENT, use)
    calls = [0]
    task_run = kernel.Kernel.task_run

    def counted(self: kernel.Kernel, *args: np.ndarray) -> tuple[np.ndarray, ...]:
        calls[0] += 1
        return task_run(self, *args)

    monkeypatch.setattr(kernel.Kernel, "task_run", counted)
    results = machine.simulate(**options)
    monkeypatch.setattr(kernel.Kernel, "task_run", task_run)
    if options.get("jobs", 1) == 1:  # workers count in their own processes
        expected = options["iterations"] if use == "1" and kernel.load(False) else 0
        assert calls[0] == expected, (use, calls[0])
    return results


def test_the_examples_have_table_driven_cases() -> None:
    names = {name for name, _ in CASES}
    assert {"four_algorithms.hgd", "inspection.hgd", "furnace.hgd"} <= names
    assert ("furnace.hgd", "thesis") in CASES


@pytest.mark.parametrize(("name", "scenario"), CASES)
def test_every_table_driven_example_is_bit_identical(
    name: str, scenario: str | None, compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    machine = hgdl.load(EXAMPLES / name, scenario=scenario)
    numpy_path = _simulate(monkeypatch, "0", machine, runs=12, iterations=120)
    kernel_path = _simulate(monkeypatch, "1", machine, runs=12, iterations=120)
    assert _document(kernel_path) == _document(numpy_path)
    for key, series in numpy_path.means.items():
        np.testing.assert_array_equal(kernel_path.means[key], series, err_msg=key)


def _locksteps(text: str, runs: int, monkeypatch: pytest.MonkeyPatch) -> tuple[Lockstep, ...]:
    program = compile_machine(hgdl.loads(text).model, None)
    ids = np.arange(runs)
    numpy_lock, kernel_lock = Lockstep(program, ids, None), Lockstep(program, ids, None)
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    kernel_lock.kernel = kernel.attach(kernel_lock, 1)
    assert kernel_lock.kernel is not None and numpy_lock.kernel is None
    return numpy_lock, kernel_lock


def _state(lock: Lockstep) -> dict[str, np.ndarray]:
    out = {f"bottom.{k}": v for k, v in lock.hlsa.bottom.state.items()}
    out.update({f"top.{k}": v for k, v in lock.hlsa.top.state.items()})
    out["executions"] = lock.executor.executions
    return out


def test_every_step_and_the_state_are_bit_identical(
    compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    numpy_lock, kernel_lock = _locksteps(FEATURES, 25, monkeypatch)
    kernel_state = _state(kernel_lock)
    arrays = {k: id(v) for k, v in kernel_state.items()}
    seen = {"abort": False, "empty": False, "ten events": False}
    for it in range(60):
        tasks, met = numpy_lock.step(it)
        k_tasks, k_met = kernel_lock.step(it)
        np.testing.assert_array_equal(k_tasks, tasks)
        np.testing.assert_array_equal(k_met, met)
        np.testing.assert_array_equal(kernel_lock.last_algorithms, numpy_lock.last_algorithms)
        a, b = numpy_lock.snapshot(), kernel_lock.snapshot()
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(b[key], a[key], err_msg=f"{key} at {it}")
        for key, value in _state(numpy_lock).items():
            np.testing.assert_array_equal(kernel_state[key], value, err_msg=f"{key} at {it}")
        seen["abort"] |= bool(((numpy_lock.last_algorithms < 0) & (tasks >= 0)).any())
        seen["empty"] |= bool((tasks < 0).all(axis=1).any())
        seen["ten events"] |= bool((tasks >= 0).sum(axis=1).max() == 10)
    # the state was updated in place: the stages still hold the arrays the kernel wrote
    assert {k: id(v) for k, v in _state(kernel_lock).items()} == arrays
    assert (kernel_lock.hlsa.top.state["observations"] > 0).any()  # direct reinforcement
    assert all(seen.values()), seen


def _renew(lock: Lockstep) -> None:
    """Give both stages new learning arrays (copies), as a stage that replaces its state does."""
    for stage in (lock.hlsa.bottom, lock.hlsa.top):
        for key in ("p", "reliability", "observations"):
            stage.state[key] = stage.state[key].copy()


def test_new_learning_arrays_are_pointed_again(
    compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The kernel reads the stages' arrays' addresses once; when a stage holds new arrays the
    kernel writes those (not the old ones): the state stays the numpy path's."""
    numpy_lock, kernel_lock = _locksteps(FEATURES, 9, monkeypatch)
    for it in range(30):
        if it in (10, 11, 20):
            _renew(kernel_lock)
        tasks, met = numpy_lock.step(it)
        k_tasks, k_met = kernel_lock.step(it)
        np.testing.assert_array_equal(k_tasks, tasks)
        np.testing.assert_array_equal(k_met, met)
        for key, value in _state(numpy_lock).items():
            np.testing.assert_array_equal(_state(kernel_lock)[key], value,
                                          err_msg=f"{key} at {it}")


def test_a_task_run_returns_arrays_of_its_own(
    compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """What a task run returns is not overwritten by the next (the kernel's own arrays are)."""
    _, lock = _locksteps(FEATURES, 9, monkeypatch)
    kept = []
    for it in range(12):
        tasks, met = lock.step(it)
        applied = lock.last_algorithms
        kept.append(((tasks, met, applied), tuple(a.copy() for a in (tasks, met, applied))))
    for held, copies in kept:
        for array, copy in zip(held, copies, strict=True):
            np.testing.assert_array_equal(array, copy)
    assert len({id(held[0]) for held, _ in kept}) == len(kept)
    assert not np.shares_memory(kept[-1][0][0], kept[-2][0][0])


def test_jobs_and_prefix(compiled: None, monkeypatch: pytest.MonkeyPatch) -> None:
    machine = hgdl.loads(FEATURES)
    one = _simulate(monkeypatch, "1", machine, runs=9, iterations=50)
    two = _simulate(monkeypatch, "1", machine, runs=9, iterations=50, jobs=2)
    assert _document(two) == _document(one)
    assert _document(one) == _document(_simulate(monkeypatch, "0", machine, runs=9,
                                                 iterations=50))
    shorter = _simulate(monkeypatch, "1", machine, runs=9, iterations=30)
    for key, series in shorter.means.items():
        np.testing.assert_array_equal(one.means[key][:30], series, err_msg=key)


def test_numpy_path_when_forced_or_not_applicable(
    compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    program = compile_machine(hgdl.loads(FEATURES).model, None)
    lock = Lockstep(program, np.arange(3))
    monkeypatch.setenv(kernel.ENVIRONMENT, "0")
    assert kernel.attach(lock, 10**6) is None
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    assert kernel.attach(lock, 1) is not None
    estimating = Lockstep(program, np.arange(3), learn=False)
    assert kernel.attach(estimating, 1) is None
    assert kernel.unsupported(program, learn=False) == "no learning (Monte Carlo estimation)"
    ucb1 = compile_machine(hgdl.loads(FEATURES.replace(
        "    priors yes\n", "    priors yes\n    bottom_scheme ucb1\n")).model)
    assert kernel.unsupported(ucb1) == (
        "the bottom stage's scheme is not the thesis's")
    furnace = hgdl.load(EXAMPLES / "furnace.hgd").model
    assert kernel.unsupported(compile_machine(furnace, None)) == (
        "an algorithm runs its implementation")
    detected = compile_machine(furnace, "thesis_detected")
    assert kernel.unsupported(detected) == "change detection"
    tracked = compile_machine(furnace, "thesis_tracked")
    assert kernel.unsupported(tracked) == "estimators"


def test_without_a_compiler_the_numpy_path_runs_after_one_warning(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CC", "/nonexistent")
    machine = hgdl.loads(FEATURES)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = _simulate(monkeypatch, "1", machine, runs=5, iterations=30)
        second = _simulate(monkeypatch, "1", machine, runs=5, iterations=30)
    messages = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert len(messages) == 1 and "simulating with numpy" in messages[0], messages
    assert "/nonexistent" in messages[0]
    assert not list(cache.glob("*.so"))
    reference = _simulate(monkeypatch, "0", machine, runs=5, iterations=30)
    assert _document(first) == _document(reference) == _document(second)


def test_a_failing_build_falls_back(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CC", "false")  # exists, always fails
    with pytest.warns(RuntimeWarning, match="false failed"):
        assert kernel.load(build=True) is None
    assert not list(cache.glob("*.so"))


def test_a_small_job_does_not_build_and_a_large_one_does(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(kernel.ENVIRONMENT, raising=False)
    program = compile_machine(hgdl.loads(FEATURES).model, None)
    lock = Lockstep(program, np.arange(10))
    assert kernel.attach(lock, 50) is None  # 10 x 50: the numpy path, nothing compiled
    assert not cache.exists() or not list(cache.glob("*.so"))
    assert kernel.attach(lock, kernel.BUILD_AT // 10) is not None
    assert len(list(cache.glob("hlsa_kernel-*.so"))) == 1
    monkeypatch.setattr(kernel, "_LOADED", {})
    monkeypatch.setattr(native, "build", lambda *a: pytest.fail("rebuilt a cached kernel"))
    assert kernel.attach(lock, 50) is not None  # cached: even a small job uses it


def test_a_broken_entry_is_rebuilt(cache: Path) -> None:
    path = native.entry("hlsa_kernel", kernel._C_SOURCE, kernel._FLAGS)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"not a shared library")
    assert kernel.load(build=True) is not None
    assert path.stat().st_size > 1000


def test_the_command_line_without_a_compiler(tmp_path: Path) -> None:
    """``hgdl simulate`` with CC=/nonexistent and a fresh cache, over two processes: the same
    output as the numpy path, and one warning."""
    source = tmp_path / "features.hgd"
    source.write_text(FEATURES.replace("runs 7  iterations 40", "runs 30  iterations 700"))
    outputs = []
    for cc, use in (("/nonexistent", ""), ("/nonexistent", "0")):
        env = {"PATH": "/usr/bin:/bin", "HGDL_CACHE_DIR": str(tmp_path / f"cache{use}"),
               "CC": cc, "HGDL_KERNEL": use, "PYTHONPATH": str(ROOT)}
        out = tmp_path / f"out{use}.json"
        done = subprocess.run(
            [sys.executable, "-m", "hgdl.cli.main", "simulate", str(source), "--quiet",
             "--jobs", "2", "--out", str(out)],
            env=env, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        outputs.append((json.loads(out.read_text()), done.stderr))
    (auto, warned), (forced, quiet) = outputs
    auto.pop("elapsed_seconds")
    forced.pop("elapsed_seconds")
    assert auto == forced
    assert warned.count("cannot compile the simulation kernel") == 1, warned
    assert "cannot compile" not in quiet


def test_the_kernels_uniforms_are_the_generators_numbers(
    compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``Kernel.draw`` fills a block (task runs, runs, size) with what each run's generator's
    ``random`` gives into its rows (runs, task runs, size), and leaves the generators where
    ``random`` leaves them."""
    _, lock = _locksteps(FEATURES, 5, monkeypatch)
    assert lock.kernel is not None
    twins = [np.random.Generator(np.random.PCG64()) for _ in lock.numpy_generators()]
    for twin, g in zip(twins, lock.numpy_generators(), strict=True):
        twin.bit_generator.state = g.bit_generator.state
    for rows in (3, 1, 64):
        block = np.empty((rows, 5, 7))
        lock.kernel.draw(block)
        for r, twin in enumerate(twins):
            np.testing.assert_array_equal(block[:, r], twin.random((rows, 7)))
    for twin, g in zip(twins, lock.numpy_generators(), strict=True):
        assert g.random() == twin.random()
    with pytest.raises(ValueError, match="uniforms' block"):
        lock.kernel.draw(np.empty((5, 3, 7)))  # runs not second


def test_a_kernel_attached_within_a_block_of_uniforms(
    compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A block the numpy path drew (runs first) is read in its own layout, copied into the
    kernel, until the next block, which the kernel draws (task runs first): the same steps."""
    numpy_lock, kernel_lock = _locksteps(FEATURES, 6, monkeypatch)
    attached, kernel_lock.kernel = kernel_lock.kernel, None
    for it in range(80):
        if it == 5:
            kernel_lock.kernel = attached
        tasks, met = numpy_lock.step(it)
        k_tasks, k_met = kernel_lock.step(it)
        np.testing.assert_array_equal(k_tasks, tasks)
        np.testing.assert_array_equal(k_met, met)
        assert (kernel_lock._block_by_kernel is None) == (it < 64), it  # the second: the kernel's
    for key, value in _state(numpy_lock).items():
        np.testing.assert_array_equal(_state(kernel_lock)[key], value, err_msg=key)


def _many_events(events: int, per_task: int) -> str:
    lines = ['machine wide "many events, long tasks"', "simulation { runs 4 iterations 5 seed 2 }"]
    for e in range(events):
        lines.append(f"event e{e} {{ algorithm a {{ cost 0.1 reliability 0.{5 + e % 4} }}"
                     f" algorithm b {{ cost 0.2 reliability 0.7 }} }}")
    first = " ".join(f"e{e}" for e in range(per_task))
    second = " ".join(f"e{events - 1 - e}" for e in range(per_task - 1))
    lines.append(f"command c {{\n    S -> {first}\n    S -> {second}\n}}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(("text", "coded"), [(FEATURES, True), (_many_events(120, 10), False)])
def test_the_kernels_task_codes_are_the_accumulators(
    compiled: None, monkeypatch: pytest.MonkeyPatch, text: str, coded: bool
) -> None:
    """The kernel numbers each task run's tasks as ``TaskCodes.encode`` does where the numbering
    is arithmetic (the FEATURES machine, ten-event tasks of 7 events), and leaves them to it
    where it is not (121^10 >= 2^62); the numpy path never gives codes."""
    from hgdl.runtime.task_codes import TaskCodes

    numpy_lock, kernel_lock = _locksteps(text, 8, monkeypatch)
    codes = TaskCodes(len(kernel_lock.program.machine.events))
    for it in range(30):
        numpy_lock.step(it)
        tasks, _ = kernel_lock.step(it)
        assert numpy_lock.last_codes is None
        assert codes.arithmetic(tasks.shape[1]) is coded
        if coded:
            assert kernel_lock.last_codes is not None
            np.testing.assert_array_equal(kernel_lock.last_codes, codes.encode(tasks))
        else:
            assert kernel_lock.last_codes is None
    one = hgdl.loads(text)
    with_kernel = _simulate(monkeypatch, "1", one, runs=8, iterations=30)
    assert _document(with_kernel) == _document(_simulate(monkeypatch, "0", one, runs=8,
                                                         iterations=30))


def test_a_machine_of_permuted_seen_variables_is_bit_identical(
    compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The table kernel makes each updated top automaton's event automata (T_READS) from its
    subset and first full state: on events seeing their variables out of order, every step and
    the learning state are numpy's."""
    from tests.runtime.test_program import PERMUTED  # (it imports this module's neighbours)

    numpy_lock, kernel_lock = _locksteps(PERMUTED, 9, monkeypatch)
    for it in range(40):
        tasks, met = numpy_lock.step(it)
        k_tasks, k_met = kernel_lock.step(it)
        np.testing.assert_array_equal(k_tasks, tasks)
        np.testing.assert_array_equal(k_met, met)
        for key, value in _state(numpy_lock).items():
            np.testing.assert_array_equal(_state(kernel_lock)[key], value, err_msg=f"{key} {it}")
    assert (tasks >= 0).sum(axis=1).max() >= 2  # productions of several events ran
