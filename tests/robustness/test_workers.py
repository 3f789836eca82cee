"""Foreign code that ends, signals or blocks its process: one clear error naming it, in seconds;
the other workers' runs kept in the partial JSON; Ctrl-C always stops (exit 130)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import hgdl

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent

MACHINE = """
machine misbehave "an implementation that misbehaves"
event e1 act {{
    outputs {{ ok }}
    spec ok > 0.5
    algorithm a1 {{ cost 0.1  parameters {{ mode = {m} }}  implementation misbehave:act(mode) }}
    algorithm a2 {{ cost 0.2  parameters {{ mode = {m} }}  implementation misbehave:act(mode) }}
}}
command go {{ S -> e1 }}
simulation {{ runs 4 iterations 30 seed 3 }}
"""

MODES = {
    1: "raised SystemExit",
    2: "ended its worker process (exit code 3)",
    3: "killed its worker process (signal SIGSEGV)",
    4: "raised KeyboardInterrupt",
    5: "raised GeneratorExit",
    6: "raised SystemExit: bye",
    7: "killed its worker process (signal SIGTERM)",
    8: "sent an interrupt signal (SIGINT)",
}


def env(**extra: str) -> dict[str, str]:
    paths = [str(ROOT), str(HERE), os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in paths if p), **extra}


def write(tmp_path: Path, mode: int) -> Path:
    path = tmp_path / f"m{mode}.hgd"
    path.write_text(MACHINE.format(m=mode))
    return path


def hgdl_cli(*args: object, timeout: float = 120, **kw: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hgdl.cli.main", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, env=env(**kw),
                          timeout=timeout)


@pytest.mark.parametrize("jobs", ["1", "2"])
@pytest.mark.parametrize("mode", sorted(MODES))
def test_implementation_ending_its_process_is_one_error_naming_it(tmp_path, mode, jobs):
    out = tmp_path / "partial.json"
    sync = {"HGDL_TEST_SYNC": str(tmp_path / "sync")} if jobs == "2" else {}
    r = hgdl_cli("simulate", write(tmp_path, mode), "--jobs", jobs, "--quiet", "--out", out,
                 **sync)
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    errors = [line for line in r.stderr.splitlines() if "implementation of e1.a" in line]
    assert len(errors) == 1 and MODES[mode] in errors[0], r.stderr
    assert "(misbehave:act)" in errors[0] and f"m{mode}.hgd:" in errors[0]
    if jobs == "2":  # the other worker's runs (2 and 3) are kept
        doc = json.loads(out.read_text())
        kept = 4 if mode == 8 else 2  # after SIGINT the worker itself returns what it completed
        assert doc["complete"] is False and doc["runs"] == kept and doc["iterations"] >= 2


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_timeout_stops_a_sleeping_implementation(tmp_path, jobs):
    start = time.monotonic()
    r = hgdl_cli("simulate", write(tmp_path, 9), "--jobs", jobs, "--quiet", "--timeout", "1")
    assert r.returncode == 1, r.stderr
    assert "did not return within the time limit of 1 s" in r.stderr
    assert "implementation of e1.a" in r.stderr and "Traceback" not in r.stderr
    assert time.monotonic() - start < 60  # bounded (the machine may be loaded)


@pytest.mark.parametrize("jobs", ["1", "2"])
@pytest.mark.parametrize("mode", [9, 10])  # sleeps; spins in Python code
def test_ctrl_c_stops_a_blocked_implementation(tmp_path, mode, jobs):
    marker = tmp_path / "started"
    out = tmp_path / "partial.json"
    # under --jobs 2 run 0 misbehaves only once the other worker's run 2 has 3 task runs done,
    # so the partial results hold at least 2 whatever the load (misbehave.SYNC)
    sync = {"HGDL_TEST_SYNC": str(tmp_path / "sync")} if jobs == "2" else {}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hgdl.cli.main", "simulate", str(write(tmp_path, mode)),
         "--jobs", jobs, "--quiet", "--out", str(out)],
        cwd=ROOT, env=env(HGDL_TEST_MARKER=str(marker), **sync),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.monotonic() + 90
        while not marker.exists():
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=30)
        stopped = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert stopped < 30.0, stopped  # a hang guard; GRACE_SECONDS is 1 (bench_rejection.py times it)
    doc = json.loads(out.read_text())
    assert doc["complete"] is False and doc["iterations"] >= 2


def test_python_api_defaults_to_one_process_so_side_effects_reach_the_caller():
    calls: list[int] = []

    def counting(run, **_):
        calls.append(run.index)
        return {"ok": 1.0}

    text = MACHINE.format(m=0).replace("implementation misbehave:act(mode)", "")
    machine = hgdl.loads(text.replace("parameters { mode = 0 }", ""),
                         implementations={"e1.a1": counting, "e1.a2": counting})
    res = machine.simulate()
    assert len(calls) == res.runs * res.iterations == 4 * 30


def test_python_api_in_process_system_exit_is_an_error():
    def leaving(run, **_):
        sys.exit(0)

    text = MACHINE.format(m=0).replace("parameters { mode = 0 }", "").replace(
        "implementation misbehave:act(mode)", "")
    machine = hgdl.loads(text, implementations={"e1.a1": leaving, "e1.a2": leaving})
    with pytest.raises(hgdl.HgdlError, match=r"implementation of e1\.a\d .*raised SystemExit"):
        machine.simulate()


def test_python_api_worker_failure_carries_the_other_runs(tmp_path):
    sys.path.insert(0, str(HERE))
    try:
        machine = hgdl.load(write(tmp_path, 2))
        from hgdl.runtime.workers import WorkerFailure

        with pytest.raises(WorkerFailure, match="exit code 3") as info:
            machine.simulate(jobs=2)
        assert info.value.results.runs == 2 and not info.value.results.completed
    finally:
        sys.path.remove(str(HERE))


def test_same_results_in_process_and_isolated():
    text = """
machine iso "two table algorithms"
event e1 act { algorithm a1 { cost 0.1 reliability 0.9 } algorithm a2 { cost 0.2 reliability 0.6 } }
command go { S -> e1 }
simulation { runs 6 iterations 40 seed 5 }
"""
    machine = hgdl.loads(text)
    here = machine.simulate()
    for kwargs in ({"isolated": True}, {"jobs": 3}, {"jobs": 2, "timeout": 30.0}):
        other = machine.simulate(**kwargs)
        for k, v in here.means.items():
            assert (v == other.means[k]).all(), (kwargs, k)


def test_meanwhile_runs_once_here_while_the_workers_run():
    """run_simulation's ``meanwhile`` (the reports' preparation) runs once, in this process,
    with the workers started; the results do not depend on it; a failure in it is raised."""
    from hgdl.runtime.simulate import run_simulation

    machine = hgdl.loads("""
machine iso "two table algorithms"
event e1 act { algorithm a1 { cost 0.1 reliability 0.9 } algorithm a2 { cost 0.2 reliability 0.6 } }
command go { S -> e1 }
simulation { runs 6 iterations 40 seed 5 }
""")
    calls: list[int] = []
    alone = run_simulation(machine.program, 6, 40, jobs=2)
    both = run_simulation(machine.program, 6, 40, jobs=2,
                          meanwhile=lambda: calls.append(os.getpid()))
    assert calls == [os.getpid()]
    here = run_simulation(machine.program, 6, 40, meanwhile=lambda: calls.append(0))
    assert calls == [os.getpid()]  # in this process the runs come first: nothing to overlap
    for k, v in alone.partial.sums.items():
        assert (v == both.partial.sums[k]).all() and (v == here.partial.sums[k]).all(), k

    def fails() -> None:
        raise RuntimeError("report preparation failed")

    with pytest.raises(RuntimeError, match="report preparation failed"):
        run_simulation(machine.program, 6, 40, jobs=2, meanwhile=fails)


def test_which_runs_call_foreign_code_and_so_run_in_worker_processes(tmp_path, monkeypatch):
    """Implementations (hgdl's plant models too), monitors and world models from outside hgdl
    run in worker processes; a world model of hgdl's own plants that only feeds the triggers
    (the furnace's table-driven scenarios) runs in the command's process, with the same
    results as in a worker process."""
    from hgdl.cli import common
    from hgdl.runtime import workers
    from hgdl.runtime.workers import runs_foreign_code

    furnace = ROOT / "examples" / "furnace.hgd"
    assert runs_foreign_code(hgdl.load(furnace).program)  # CasADi optimizers
    assert runs_foreign_code(hgdl.load(furnace, scenario="fuel_monitored").program)
    thesis = hgdl.load(furnace, scenario="thesis")
    assert thesis.program.world is not None and not runs_foreign_code(thesis.program)
    outside = tmp_path / "outside_world.py"
    outside.write_text("from hgdl.plants.furnace import FurnaceWorld\n\n\n"
                       "class OutsideWorld(FurnaceWorld):\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    text = furnace.read_text().replace("world hgdl.plants.furnace:FurnaceWorld(",
                                       "world outside_world:OutsideWorld(")
    moved = tmp_path / "furnace.hgd"
    moved.write_text(text)
    assert runs_foreign_code(hgdl.load(moved, scenario="thesis").program)
    forked: list[int] = []
    real = workers.run_isolated

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        forked.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(workers, "run_isolated", counted)
    options = {"runs": 4, "iterations": 60, "seed": None, "jobs": None, "command": None,
               "progress": None, "timeout": None, "samples": 0, "entropy_task": None,
               "spread": True}
    here = common.simulate_or_report(thesis, None, **options)
    assert forked == []
    there = common.simulate_or_report(hgdl.load(moved, scenario="thesis"), None, **options)
    assert forked == [1]
    assert here.means.keys() == there.means.keys()
    for k, v in here.means.items():
        assert np.array_equal(v, there.means[k], equal_nan=True), k


_PRELOADED = """
import json, os, sys
import hgdl
from hgdl.runtime import simulate

machine = hgdl.loads('''
machine pre "two table algorithms, UCB1 below, pursuit above"
event e1 act { algorithm a1 { cost 0.1 reliability 0.9 } algorithm a2 { cost 0.2 reliability 0.6 } }
command go { S -> e1 }
learning { bottom_scheme ucb1 top_scheme pursuit }
simulation { runs 4 iterations 20 seed 5 }
''')
wanted = ("hgdl.schemes.ucb", "hgdl.schemes.pursuit", "numpy.random")  # (the numpy path's streams)
before = [m for m in wanted if m in sys.modules]
seen = sys.argv[1]


class Recording(simulate.Lockstep):
    def __init__(self, *args, **kwargs):
        with open(os.path.join(seen, str(os.getpid())), "w") as f:
            json.dump([m for m in wanted if m in sys.modules], f)
        super().__init__(*args, **kwargs)


simulate.Lockstep = Recording
out = simulate.run_simulation(machine.program, 4, 20, jobs=2, isolated=True)
print(json.dumps({"before": before, "parent": [m for m in wanted if m in sys.modules],
                  "iterations": out.partial.iterations}))
"""


def test_workers_start_with_what_each_would_import_imported_once_before_the_fork(tmp_path):
    """The program's scheme classes, and numpy's generators for its streams, are imported in
    the parent before the fork (:func:`hgdl.runtime.simulate.import_for_workers`): each worker
    has them before its first task run instead of importing them itself."""
    script = tmp_path / "preloaded.py"
    script.write_text(_PRELOADED)
    seen = tmp_path / "seen"
    seen.mkdir()
    done = subprocess.run([sys.executable, str(script), str(seen)], capture_output=True,
                          text=True, cwd=ROOT, env=env(), timeout=120)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    wanted = ["hgdl.schemes.ucb", "hgdl.schemes.pursuit", "numpy.random"]
    assert report["before"] == [] and report["iterations"] == 20
    assert report["parent"] == wanted
    children = [json.loads(p.read_text()) for p in seen.iterdir()]
    assert len(children) == 2 and all(c == wanted for c in children)
