"""Benchmark of the furnace case: optimizer cost per call, plant work per task, whole simulation.

Measures, on this machine:

1. the amortized cost of one optimizer call (one run's NLP, including the reachability test,
   the fallback when needed and the optimality check) for (O1) and (O2), over parameter sets taken
   from estimators in the state they reach in a run - target <= 2 ms;
2. the plant work per task run and per run (e1, e2, then e3 or e4), from the Monte Carlo of
   ``hgdl.plants.furnace.montecarlo`` - target about 1 ms;
3. ``hgdl simulate examples/furnace.hgd`` (50 runs x 500 task runs) as a child process: wall time
   and peak resident memory (``resource.getrusage(RUSAGE_CHILDREN)``) - targets 60 s and 300 MB.

``--shares`` instead prints where the whole process of ``hgdl simulate examples/furnace.hgd
--scenario thesis --quiet`` spends its CPU time (medians of ``--repeat`` fresh interpreters,
each step timed in the process that does it): Python's start, numpy's import, the imports of
hgdl's command line and simulation (hgdl's own modules are compiled at every start where
``PYTHONDONTWRITEBYTECODE`` is set and nothing is cached), parse and bind, compile
(``Program``), the runs (in the command's process: the world model only feeds the trigger;
``--fork`` forks them as for a world model from outside hgdl), and the reports after them.

``--hooks`` prints the cost of one call of each per-task-run step around the kernel in that job
(the true state's index, the command issue with the trigger's features, ``begin_task``), for
the 50 runs of a group after a few task runs: the least of 7 repeats of 2000 calls.

Run:  .venv/bin/python bench/bench_furnace.py [--skip-simulate] [--shares [--repeat N] [--fork]]
      .venv/bin/python bench/bench_furnace.py --hooks
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import hgdl
from hgdl.model.machine import Machine as Model
from hgdl.plants.furnace import estimate_energy_balance, estimate_pollutant_levels, optimizers
from hgdl.plants.furnace.algorithms import _model_parameters, _start
from hgdl.plants.furnace.estimators import MW, PPM
from hgdl.plants.furnace.montecarlo import cross_check_generator, run_tasks
from hgdl.protocol import Batch

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "furnace.hgd"


def optimizer_cost(machine: Model, runs: int = 50) -> None:
    """Time (O1) and (O2) on parameter sets from worlds after 100 task runs of learning."""
    assert machine.world is not None
    worlds = [machine.world.factory(**machine.world.parameters) for _ in range(runs)]
    rngs = [cross_check_generator(9, r) for r in range(runs)]
    for it in range(100):
        for w, g in zip(worlds, rngs, strict=True):
            w.begin_task({"fuel": "methane" if it < 50 else "methane_n2"}, g)
        b = Batch(np.arange(runs), it, tuple(worlds), tuple(rngs), ({},) * runs)
        estimate_energy_balance(b)
        estimate_pollutant_levels(b)
    optimizers.solver("max_efficiency")  # build outside the timing (once per process)
    optimizers.solver("min_no")
    for problem, target in (("max_efficiency", np.full(runs, np.log(485e-6 / PPM))),
                            ("min_no", np.array([w.demand for w in worlds]) / MW)):
        params, start = _model_parameters(worlds, target), _start(worlds)
        optimizers.solve(problem, params, start)  # warm caches
        reps = 10
        t = time.perf_counter()
        for _ in range(reps):
            s = optimizers.solve(problem, params, start)
        per_call = (time.perf_counter() - t) / (reps * runs) * 1e3
        print(f"optimizer {problem:15s}: {per_call:.3f} ms per call (amortized over {reps} x "
              f"{runs} runs); target reachable in {s.reached.mean():.0%}, certified in "
              f"{s.converged.mean():.0%}")


def task_cost(machine: Model) -> None:
    runs, tasks = 50, 200
    run_tasks(machine, 2, 2, 0, seed=0)  # build solvers, warm caches
    t = time.perf_counter()
    run_tasks(machine, runs, tasks, switch=100, seed=0)
    dt = time.perf_counter() - t
    print(f"plant work (e1, e2, e3|e4), {runs} runs x {tasks} task runs: {dt:.2f} s = "
          f"{dt / tasks * 1e3:.1f} ms per task run = {dt / (runs * tasks) * 1e3:.3f} ms per run "
          f"and task run")


def whole_simulation() -> None:
    cmd = [str(ROOT / ".venv" / "bin" / "hgdl"), "simulate", str(EXAMPLE), "--quiet"]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    dt = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # kB -> MB (Linux)
    print(f"hgdl simulate examples/furnace.hgd (50 x 500): {dt:.1f} s wall, peak RSS "
          f"{peak:.0f} MB (targets: 60 s, 300 MB)")


#: One whole ``hgdl simulate --scenario thesis``, its steps timed (CPU of this process; the runs
#: run here - the world model only feeds the trigger - unless ``--fork`` forks them as a world
#: model from outside hgdl would be: then they are read from ``os.times`` of the children).
#: Prints a JSON object of seconds.
_STEPS = r"""
import json, os, sys, time
cpu = time.process_time
marks = {"start": cpu()}
import numpy
marks["numpy"] = cpu()
import hgdl.cli.main, hgdl.cli.simulate, hgdl.cli.common, hgdl.machine, hgdl.runtime.simulate
marks["imports"] = cpu()
from hgdl.cli.common import load_model
from hgdl.machine import Machine
model = load_model(sys.argv[1])
marks["parse and bind"] = cpu()
machine = Machine(model, "thesis")
marks["compile"] = cpu()
from hgdl.runtime import simulate, workers
run_simulation = simulate.run_simulation
runs = {}
def timed(*args, **kwargs):
    before, start = os.times(), cpu()
    outcome = run_simulation(*args, **kwargs)
    after = os.times()
    runs["here"] = cpu() - start
    runs["children"] = (after.children_user + after.children_system
                        - before.children_user - before.children_system)
    return outcome
simulate.run_simulation = timed
fork = sys.argv[2] == "fork"
if fork:
    workers.runs_foreign_code = lambda program: True
import contextlib, io
with contextlib.redirect_stdout(io.StringIO()):
    from hgdl.cli.common import simulate_or_report
    results = simulate_or_report(machine, None, runs=None, iterations=None, seed=None, jobs=None,
                                 command=None, progress=None, timeout=None, samples=0,
                                 entropy_task=None, spread=False)
    text = results.summary()
marks["reports"] = cpu()
values = list(marks.values())
steps = {name: b - a for name, a, b in zip(list(marks)[1:], values, values[1:])}
if fork:  # the mode given (a cold kernel build's compiler is a child in either)
    steps["runs (worker process)"] = runs["children"]
    steps["fork, reports' imports beside it"] = runs["here"]
else:
    steps["runs (this process)"] = runs["here"]
steps["reports"] -= runs["here"]
print(json.dumps(steps))
"""


def shares(repeat: int, fork: bool = False) -> None:
    """The table of shares of the thesis scenario's whole process (module docstring)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    rows: dict[str, list[float]] = {}
    start: list[float] = []
    for _ in range(repeat):
        t = os.times()
        subprocess.run([sys.executable, "-c", "pass"], check=True, env=env)
        u = os.times()
        start.append(u.children_user + u.children_system - t.children_user - t.children_system)
        done = subprocess.run([sys.executable, "-c", _STEPS, str(EXAMPLE),
                               "fork" if fork else "here"], check=True, env=env,
                              capture_output=True, text=True, cwd=ROOT)
        for name, value in json.loads(done.stdout).items():
            rows.setdefault(name, []).append(value)
    table = {"Python start": statistics.median(start)}
    table.update({name: statistics.median(v) for name, v in rows.items()})
    total = sum(table.values())
    print(f"hgdl simulate examples/furnace.hgd --scenario thesis: CPU time by step, medians of "
          f"{repeat} (PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r}, "
          f"load average {os.getloadavg()[0]:.1f})")
    for name, value in table.items():
        print(f"  {name:28s} {value * 1e3:7.0f} ms  {value / total:5.1%}")
    print(f"  {'total':28s} {total * 1e3:7.0f} ms")


def hooks() -> None:
    """The per-call costs of ``--hooks`` (module docstring)."""
    import timeit

    from hgdl.runtime.lockstep import Lockstep
    from hgdl.runtime.uniforms import pick

    machine = hgdl.load(EXAMPLE, scenario="thesis")
    prog = machine.program
    group = Lockstep(prog, np.arange(prog.runs), command=None)
    group.run(3)
    it = 3
    u = group.uniforms(it)
    true_s = prog.state_index(group.state)

    def features(names: tuple[str, ...]) -> dict[str, np.ndarray]:
        return group.hooks.features(it, names)

    steps = {
        "state_index (the true state)": lambda: prog.state_index(group.state),
        "world features (the trigger's)": lambda: features(group.issuer.feature_names),
        "command issue, with the features": lambda: group.issuer.issue(
            it, true_s, pick(u, *group._issue_rows), features),
        "begin_task (a group at rest)": lambda: group.hooks.begin_task(it, group.state, true_s),
    }
    print(f"furnace thesis, {prog.runs} runs: per-task-run steps around the kernel, one call "
          f"(least of 7 x 2000; load average {os.getloadavg()[0]:.1f})")
    for name, step in steps.items():
        cost = min(timeit.repeat(step, number=2000, repeat=7)) / 2000
        print(f"  {name:34s} {cost * 1e6:6.2f} us")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-simulate", action="store_true")
    parser.add_argument("--shares", action="store_true",
                        help="only the thesis scenario's CPU time by step")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--fork", action="store_true",
                        help="with --shares: the runs in a forked worker process, as for a "
                        "world model from outside hgdl")
    parser.add_argument("--hooks", action="store_true",
                        help="only the per-task-run steps around the kernel, one call each")
    args = parser.parse_args()
    if args.hooks:
        hooks()
        return
    if args.shares:
        shares(args.repeat, args.fork)
        return
    machine = hgdl.load(EXAMPLE).model
    optimizer_cost(machine)
    task_cost(machine)
    if not args.skip_simulate:
        whole_simulation()
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"this benchmark's own peak RSS: {own:.0f} MB (python {sys.version.split()[0]})")


if __name__ == "__main__":
    main()
