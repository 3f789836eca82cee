"""Groups of runs on threads of the caller's process (hgdl.runtime.threads): the same results as
one group and as forked groups, no shared mutable state, Ctrl-C and errors as for one group, and
the default number of groups."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.errors import HgdlRuntimeError
from hgdl.runtime import simulate, threads, workers
from hgdl.runtime.accumulation import merge
from hgdl.runtime.lockstep import Lockstep

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
INSPECTION = EXAMPLES / "inspection.hgd"
sys.path.insert(0, str(ROOT / "bench"))


def table_driven() -> list[tuple[str, str | None]]:
    """Every example and scenario that runs no foreign code."""
    cases = []
    for path in sorted(EXAMPLES.glob("*.hgd")):
        model = hgdl.load(path).model
        for scenario in [None, *(s.name for s in model.scenarios)]:
            if not workers.runs_foreign_code(hgdl.load(path, scenario=scenario).program):
                cases.append((path.name, scenario))
    return cases


def document(results) -> str:  # type: ignore[no-untyped-def]
    doc = results.to_dict()
    doc.pop("elapsed_seconds")
    return json.dumps(doc, sort_keys=True)


@pytest.mark.parametrize("name, scenario", table_driven())
def test_every_table_driven_example_gives_the_same_results_in_any_number_of_groups(
    name, scenario, monkeypatch
):
    machine = hgdl.load(EXAMPLES / name, scenario=scenario)
    on_threads = workers.runs_on_threads(machine.program)
    used = []
    real = threads.run_threads
    monkeypatch.setattr(threads, "run_threads",
                        lambda groups, *a: used.append(len(groups)) or real(groups, *a))
    # 7 runs: groups of unequal sizes; two sample runs: the per-run series merged too
    one = document(machine.simulate(runs=7, iterations=40, jobs=1, samples=2))
    for jobs in (2, 3):
        assert document(machine.simulate(runs=7, iterations=40, jobs=jobs, samples=2)) == one
        forked = machine.simulate(runs=7, iterations=40, jobs=jobs, samples=2, isolated=True)
        assert document(forked) == one
    assert used == ([2, 3] if on_threads else [])


def test_every_table_driven_example_runs_on_threads():
    """Those without a world model, and the furnace's table-driven scenarios, whose trigger
    reads its world model, a class declared thread-safe (tests/runtime/test_threads_world.py)."""
    cases = table_driven()
    assert all(workers.runs_on_threads(hgdl.load(EXAMPLES / name, scenario=scenario).program)
               for name, scenario in cases)
    assert {name for name, _ in cases} == {"four_algorithms.hgd", "inspection.hgd", "furnace.hgd"}
    assert not workers.runs_on_threads(hgdl.load(EXAMPLES / "furnace.hgd").program)  # models


def _arrays(program) -> dict[str, str]:  # type: ignore[no-untyped-def]
    """A digest of every array the program holds (its stages' too)."""
    found = {}
    for owner, obj in (("program", program), ("bottom", program.bottom), ("top", program.top)):
        for key, value in vars(obj).items():
            if isinstance(value, np.ndarray):
                found[f"{owner}.{key}"] = hashlib.sha256(value.tobytes()).hexdigest()
    return found


def _sequential(program, runs: int, iterations: int, jobs: int):  # type: ignore[no-untyped-def]
    groups = np.array_split(np.arange(runs), jobs)
    return merge([Lockstep(program, g).run(iterations) for g in groups])


@pytest.mark.parametrize("name, scenario", [
    ("inspection.hgd", None), ("four_algorithms.hgd", None),
    ("furnace.hgd", "thesis"), ("furnace.hgd", "thesis_tracked"),  # a world model's features
])
def test_groups_share_no_mutable_state(name, scenario):
    """Concurrent groups, switching threads as often as Python allows, give what the same
    groups give one after the other, and the shared program is left as it was."""
    program = hgdl.load(EXAMPLES / name, scenario=scenario).program
    expected = _sequential(program, 60, 120, 3)
    before = _arrays(program)  # (after the cached properties the runs read were computed)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        got = simulate.run_simulation(program, 60, 120, jobs=3)
    finally:
        sys.setswitchinterval(interval)
    assert got.completed
    for key in expected.sums:
        assert np.array_equal(expected.sums[key], got.partial.sums[key]), key
    assert expected.tasks.keys() == got.partial.tasks.keys()
    for key in expected.tasks:
        assert np.array_equal(expected.tasks[key], got.partial.tasks[key])
    for key in expected.final:
        assert np.array_equal(expected.final[key], got.partial.final[key], equal_nan=True), key
    assert np.array_equal(expected.success, got.partial.success)
    after = _arrays(program)
    assert {k: after[k] for k in before} == before


def test_each_group_has_its_own_learning_and_kernel_arrays():
    program = hgdl.load(INSPECTION).program
    a, b = (Lockstep(program, g) for g in np.array_split(np.arange(10), 2))
    a.run(3), b.run(3)
    for stage in ("bottom", "top"):
        for key, array in getattr(a.hlsa, stage).state.items():
            assert not np.shares_memory(array, getattr(b.hlsa, stage).state[key]), key
    if a.kernel is not None:  # the compiled kernel's own inputs, outputs and scratch
        for x in (*a.kernel._inputs, *a.kernel._outputs, a.kernel._scratch):
            for y in (*b.kernel._inputs, *b.kernel._outputs, b.kernel._scratch):
                assert not np.shares_memory(x, y)
    assert not set(map(id, a.numpy_generators())) & set(map(id, b.numpy_generators()))


def _stepping(monkeypatch, fail_at: int | None, error: BaseException):  # type: ignore[no-untyped-def]
    """Lockstep.step recording each group's last task run; the group of run 0 raises ``error``
    at task run ``fail_at``."""
    reached: dict[int, int] = {}
    real = Lockstep.step

    def step(self, iteration):  # type: ignore[no-untyped-def]
        first = int(self.run_ids[0])
        reached[first] = iteration
        if first == 0 and iteration == fail_at:
            raise error
        if first != 0:
            time.sleep(0.001)  # the others are still running when it fails
        return real(self, iteration)

    monkeypatch.setattr(Lockstep, "step", step)
    return reached


def test_an_error_in_one_group_stops_the_others_and_is_raised_once(monkeypatch):
    program = hgdl.load(INSPECTION).program
    reached = _stepping(monkeypatch, 5, ValueError("broken"))
    with pytest.raises(ValueError, match="broken"):
        simulate.run_simulation(program, 30, 20_000, jobs=3)
    assert reached[0] == 5  # (a group may not have started its first task run)
    assert max(reached.values()) < 2_000  # the others stopped after their current task run
    assert _group_threads() == []  # (threads of other tests may still be alive)


def test_a_system_exit_in_a_group_is_an_error_naming_it(monkeypatch):
    program = hgdl.load(INSPECTION).program
    _stepping(monkeypatch, 2, SystemExit("bye"))
    with pytest.raises(HgdlRuntimeError, match="raised SystemExit: bye"):
        simulate.run_simulation(program, 30, 200, jobs=2)


def test_ctrl_c_in_this_process_returns_what_was_completed(monkeypatch):
    machine = hgdl.load(INSPECTION)
    sent: list[float] = []
    completed: dict[int, int] = {}  # each group (by its first run): the task runs it completed
    real = Lockstep.step

    def step(self, iteration):  # type: ignore[no-untyped-def]
        out = real(self, iteration)
        completed[int(self.run_ids[0])] = iteration + 1
        return out

    monkeypatch.setattr(Lockstep, "step", step)

    def progress(done: float, total: int) -> None:
        # once every group completed 5 task runs: progress, their mean, reached 5 on a loaded
        # machine with one group still at 0 (nothing completed by all: a KeyboardInterrupt)
        if len(completed) == 2 and min(completed.values()) >= 5 and not sent:
            sent.append(time.monotonic())
            os.kill(os.getpid(), signal.SIGINT)

    results = machine.simulate(runs=40, iterations=200_000, jobs=2, progress=progress)
    stopped = time.monotonic() - sent[0]
    assert results.completed is False
    # progress is the groups' mean, the results the task runs every group completed: on a
    # loaded machine one group may lag the other's 5 + 5 by a few
    assert 1 <= results.iterations < 200_000
    assert stopped < 10.0  # hang guard: the groups stop after their current task run
    assert _group_threads() == []  # (threads of other tests may still be alive)


def test_ctrl_c_before_any_task_run_is_a_keyboard_interrupt():
    def work(tick, stop):  # type: ignore[no-untyped-def]
        deadline = time.monotonic() + 60  # a hang guard: the Ctrl-C never arrived
        while not stop():
            assert time.monotonic() < deadline, "not stopped"
            time.sleep(0.001)
        return Lockstep(hgdl.load(INSPECTION).program, np.arange(2)).run(1, stop=lambda: True)

    def meanwhile() -> None:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1.0)  # the KeyboardInterrupt lands here

    with pytest.raises(KeyboardInterrupt):
        threads.run_threads([np.arange(2)] * 2, lambda g: work, merge, None, meanwhile)


def test_default_number_of_groups(monkeypatch):
    """As many groups as CPUs, each keeping RUNS_PER_THREAD runs and GROUP_WORK of the C
    kernels' work per task run (the runs times kernel_work, from the learning arrays' sizes)."""
    import generated

    inspection = hgdl.load(INSPECTION).program
    markov = hgdl.loads(generated.markov_machine(1000, 600)).program
    thesis = hgdl.load(EXAMPLES / "furnace.hgd", scenario="thesis").program
    robot = hgdl.load(EXAMPLES / "robot.hgd").program
    # the kernels' work per run and task run: KERNEL_BASE and every entry of both stages' arrays
    base = workers.KERNEL_BASE
    assert workers.kernel_work(inspection) == base + 4 * 2 + 2 * 2  # 3 events, 1 seeing light
    assert workers.kernel_work(markov) == base + 14 * 3 + 6 * 2  # 7 events seeing s, 2-3 algs
    assert workers.kernel_work(thesis) == base + 9 * 1 + 3 * 2
    monkeypatch.setattr(workers, "cpus", lambda: 2)
    per, work = workers.RUNS_PER_THREAD, workers.GROUP_WORK
    with monkeypatch.context() as compiled:  # the rule where the C kernels run (any machine)
        compiled.setattr(workers, "_compiled", lambda program, runs, iterations: True)
        # inspection 1000 x 500 (20 entries): two groups, 500 runs of it one; markov7's: two
        assert workers.thread_jobs(inspection, 1000, 500) == 2
        assert workers.thread_jobs(inspection, 500, 500) == 1
        assert workers.thread_jobs(markov, 1000, 600) == 2
        assert workers.thread_jobs(markov, 1000, 600, workers.THREAD_SPREAD_BYTES + 1) == 1
        for program in (inspection, markov, thesis):  # the least runs that make two groups
            least = max(2 * per, -(-2 * work // workers.kernel_work(program)))
            assert workers.thread_jobs(program, least - 1, 500) == 1
            assert workers.thread_jobs(program, least, 500) == 2
        assert workers.thread_jobs(thesis, 800, 500) == 1  # 23 entries: 18,400 < 2 x 10,000
        assert workers.thread_jobs(thesis, 1000, 500) == 2
        compiled.setattr(workers, "cpus", lambda: 4)
        assert workers.thread_jobs(inspection, 1000, 500) == 2  # 2 x 10,000 of work
        assert workers.thread_jobs(markov, 700, 600) == 3  # 4 CPUs, 3 x 200 runs, 4 x the work
        assert workers.thread_jobs(markov, 500, 600) == 2  # 2 x 200 runs, 3 x the work
        assert workers.thread_jobs(markov, 1000, 600) == 4
        assert workers.thread_jobs(markov, 2000, 600) == 4
        wide = hgdl.loads(generated.state_variables(8)).program  # 296 entries: work to spare
        assert workers.kernel_work(wide) == base + 8 * 2 * 2 + 2**8  # 8 events, 2 states, 2 algs
        for runs, groups in [(2 * per - 1, 1), (2 * per, 2), (3 * per - 1, 2), (3 * per, 3),
                             (4 * per - 1, 3), (4 * per, 4), (50 * per, 4)]:
            assert workers.thread_jobs(wide, runs, 500) == groups, runs  # RUNS_PER_THREAD each
    monkeypatch.setenv("HGDL_KERNEL", "0")  # numpy's task runs hold the GIL nearly throughout
    assert workers.thread_jobs(markov, 1000, 600) == 1
    monkeypatch.delenv("HGDL_KERNEL")
    from hgdl.runtime.override import scheme_choice, with_scheme

    ucb = with_scheme(markov, scheme_choice("ucb1"))  # a scheme the kernel does not run
    assert workers.thread_jobs(ucb, 1000, 600) == 1
    assert workers.default_jobs(robot) == 2 and workers.default_jobs(inspection) is None
    monkeypatch.setattr(workers, "cpus", lambda: 1)
    assert workers.thread_jobs(inspection, 10_000, 500) == 1

    # Machine.simulate's default: the rule with the spread's per-run values it would hold
    monkeypatch.setattr(workers, "cpus", lambda: 2)
    asked: list[int] = []

    class Asked(Exception):
        pass

    def run_simulation(program, runs, iterations, jobs, **options):  # type: ignore[no-untyped-def]
        asked.append(jobs)
        raise Asked

    monkeypatch.setattr(simulate, "run_simulation", run_simulation)
    monkeypatch.setattr(workers, "_compiled", lambda program, runs, iterations: True)
    markov = hgdl.loads(generated.markov_machine(1000, 600))
    for machine, runs, spread, isolated, jobs in [
        (hgdl.load(INSPECTION), 2000, True, False, 2),  # 200 iterations: 58 MB more for the spread
        (hgdl.load(INSPECTION), 1000, True, False, 2),
        (hgdl.load(INSPECTION), 400, True, False, 1),  # too little work per group
        (hgdl.load(INSPECTION), 2000, True, True, 1),  # one worker process
        (markov, 1000, True, False, 1),  # the spread would hold 458 MB more
        (markov, 1000, False, False, 2),
    ]:
        with pytest.raises(Asked):
            machine.simulate(runs=runs, spread=spread, isolated=isolated)
        assert asked.pop() == jobs


def test_groups_run_in_the_callers_numpy_error_state():
    seen: list[dict[str, str]] = []
    program = hgdl.load(INSPECTION).program

    def make(group):  # type: ignore[no-untyped-def]
        def work(tick, stop):  # type: ignore[no-untyped-def]
            seen.append(np.geterr())
            return Lockstep(program, group).run(2, tick, stop)
        return work

    with np.errstate(all="raise"):
        threads.run_threads(np.array_split(np.arange(4), 2), make, merge)
    assert len(seen) == 2 and all(set(s.values()) == {"raise"} for s in seen)


def test_ctrl_c_while_the_groups_are_made_leaves_no_thread_running():
    program = hgdl.load(INSPECTION).program
    made = []

    def make(group):  # type: ignore[no-untyped-def]
        if len(made) == 1:  # after the first group's work was made
            os.kill(os.getpid(), signal.SIGINT)
        made.append(group)
        return lambda tick, stop: Lockstep(program, group).run(10**6, tick, stop)

    with pytest.raises(KeyboardInterrupt):  # no group completed a task run
        threads.run_threads(np.array_split(np.arange(6), 3), make, merge)
    assert _group_threads() == []  # (threads of other tests may still be alive)


def _group_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "hgdl-group" and t.is_alive()]


def test_an_error_from_progress_stops_the_groups_and_is_raised():
    program = hgdl.load(INSPECTION).program
    calls: list[float] = []

    def progress(done: float) -> None:
        calls.append(done)
        if len(calls) == 3:
            raise ValueError("progress broke")

    def make(group):  # type: ignore[no-untyped-def]
        return lambda tick, stop: Lockstep(program, group).run(10**6, tick, stop)

    with pytest.raises(ValueError, match="progress broke"):
        threads.run_threads(np.array_split(np.arange(6), 3), make, merge, progress)
    assert len(calls) == 3
    assert _group_threads() == []


def test_ctrl_c_as_sigint_is_blocked_starts_every_group_stopped_and_unblocks_it(monkeypatch):
    """A Ctrl-C whose KeyboardInterrupt comes out of the call blocking SIGINT: raised, with
    SIGINT unblocked again and every group started (each sees stop and ends at once)."""
    real = signal.pthread_sigmask
    raised: list[bool] = []

    def pthread_sigmask(how, mask):  # type: ignore[no-untyped-def]
        held = real(how, mask)
        if how == signal.SIG_BLOCK and not raised:
            raised.append(True)
            raise KeyboardInterrupt
        return held

    monkeypatch.setattr(threads.signal, "pthread_sigmask", pthread_sigmask)
    program = hgdl.load(INSPECTION).program
    runs: list[int] = []

    def make(group):  # type: ignore[no-untyped-def]
        def work(tick, stop):  # type: ignore[no-untyped-def]
            partial = Lockstep(program, group).run(10**6, tick, stop)
            runs.append(partial.iterations)
            return partial
        return work

    with pytest.raises(KeyboardInterrupt):  # no group completed a task run
        threads.run_threads(np.array_split(np.arange(6), 3), make, merge)
    monkeypatch.undo()
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, set())
    assert raised == [True] and runs == [0, 0, 0]
    assert _group_threads() == []
