"""Learning schemes side by side on the same machines and the same seeds: regret and speed.

For each machine and each registered scheme (set on both stages, overriding the file's), RUNS
sample functions run ITERATIONS task runs in lockstep (table-driven outcomes).  Per run, the
regret of a task run is J_true of the task and algorithms actually chosen, in the true state,
minus the least J of any task in that state (:mod:`hgdl.runtime.regret`; the design-time
optimum's ``least_cost_task``, :mod:`hgdl.analysis.regret_report`).  Printed per scheme:

* cumulative regret after 100 and 500 task runs: mean over runs and 95 % interval of the mean
  (mean +- 1.96 s / sqrt(RUNS));
* at optimum: the fraction of runs whose last 50 task runs were all optimal choices
  (regret 0 within 1e-9);
* to 0.95: the median over runs of the first task run at which the fraction of optimal choices
  over the preceding 20 reaches 0.95 ("-" if fewer than half the runs get there);
* ms/task: CPU time per task run of all RUNS runs (learning and execution; no statistics),
  the median of REPEATS measurements, and its ratio to the thesis's scheme's median.  The
  schemes run side by side: CHUNK task runs of each in turn (every scheme's own lockstep
  simulation, so the results are those of separate runs), so that a load which changes while
  the benchmark runs (a shared machine) falls on every scheme alike; CPU time, not wall time.
  Every scheme runs on the numpy path (``Lockstep.step``); the thesis's scheme's compiled
  kernel (:mod:`hgdl.runtime.kernel`, ``bench/bench_kernel.py``) is not used here.

The robot's ``lights_off`` runs table-driven with the reliabilities ``hgdl analyze --samples``
estimated: each algorithm's implementation is replaced by its estimated reliability (per lights
state for e3, which sees the lights; pooled over the states for the others) and the machine set
to ``outcomes table``.  The estimates are those of ``bench/robot_lights_off_priors.json``
(:data:`ROBOT_PRIORS`), written by ``hgdl analyze examples/robot.hgd --scenario lights_off
--samples 400 --write-priors bench/robot_lights_off_priors.json`` (seed 0; at least 400 trials
of every algorithm in every state; about a minute of CPU time with the plant models) and kept
in the repository so that the table is the same from any checkout; ``--robot-priors FILE``
reads another such file.

Usage: ``nice -n 10 python bench/bench_schemes.py [RUNS] [ITERATIONS] [REPEATS]
[--robot-priors FILE]`` (defaults 50, 500 and 3).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import resource
import statistics
import time
from pathlib import Path

import numpy as np

import hgdl
from hgdl.analysis.regret_report import optimal_cost_function
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.override import scheme_choice, with_scheme
from hgdl.runtime.regret import true_cost_function
from hgdl.schemes import registry

#: task runs of one scheme between turns of the others
CHUNK = 10
#: the robot's estimated reliabilities (``hgdl analyze --samples 400 --write-priors``)
ROBOT_PRIORS = Path(__file__).resolve().parent / "robot_lights_off_priors.json"

MACHINES = [
    ("four_algorithms", "examples/four_algorithms.hgd", None),
    ("inspection", "examples/inspection.hgd", None),
    ("furnace --scenario thesis", "examples/furnace.hgd", "thesis"),
]


class Runner:
    """One scheme's lockstep simulation, stepped a chunk of task runs at a time."""

    def __init__(self, program, jstar: np.ndarray, runs: int, iterations: int) -> None:  # type: ignore[no-untyped-def]
        self.program, self.jstar = program, jstar
        self.lock = Lockstep(program, np.arange(runs))
        self.regret = np.zeros((iterations, runs))
        self.done = 0
        self.cpu = 0.0

    def chunk(self, count: int) -> None:
        lock, program = self.lock, self.program
        start = time.process_time()
        for it in range(self.done, min(self.done + count, len(self.regret))):
            tasks, _ = lock.step(it)
            j = true_cost_function(program, lock.executor.table, tasks, lock.last_algorithms,
                                   lock.last_true_state)
            self.regret[it] = j - self.jstar[lock.last_true_state]
        self.cpu += time.process_time() - start
        self.done = min(self.done + count, len(self.regret))


def run_side_by_side(programs: dict, jstar: np.ndarray, runs: int, iterations: int,  # type: ignore[type-arg]
                     chunk: int = CHUNK) -> dict[str, Runner]:
    """Every scheme's simulation, CHUNK task runs of each in turn until all are done: a load
    that changes while the benchmark runs falls on every scheme alike."""
    runners = {name: Runner(p, jstar, runs, iterations) for name, p in programs.items()}
    while any(r.done < iterations for r in runners.values()):
        for r in runners.values():
            r.chunk(chunk)
    return runners


def summary(regret: np.ndarray, runs: int) -> dict[str, str]:
    cum = np.cumsum(regret, axis=0)
    out = {}
    for n in (100, 500):
        if n <= len(cum):
            m, s = cum[n - 1].mean(), cum[n - 1].std(ddof=1) / math.sqrt(runs)
            out[f"R({n})"] = f"{m:7.2f} +- {1.96 * s:5.2f}"
        else:
            out[f"R({n})"] = "-"
    optimal = regret < 1e-9
    out["at optimum"] = f"{np.mean(optimal[-50:].all(axis=0)):.2f}"
    window = 20
    frac = np.array([optimal[max(0, i - window + 1): i + 1].mean(axis=0)
                     for i in range(window - 1, len(optimal))])
    first = np.array([np.argmax(col >= 0.95) + window if (col >= 0.95).any() else -1
                      for col in frac.T])
    reached = first[first >= 0]
    out["to 0.95"] = f"{int(np.median(reached))}" if len(reached) >= runs / 2 else "-"
    return out


def robot_table_text(priors: str) -> str:
    """examples/robot.hgd, table-driven with the estimated reliabilities of ``priors``."""
    doc = json.loads(Path(priors).read_text())
    per_state: dict[tuple[str, str], dict[str, tuple[int, int]]] = {}
    for e in doc["estimates"]:
        if e["trials"]:
            state = (e["state"] or "-").rpartition("=")[2]
            per_state.setdefault((e["event"], e["algorithm"]), {})[state] = (
                e["successes"], e["trials"])
    text = Path("examples/robot.hgd").read_text()
    text = re.sub(r"\nworld [^)]*\)\n", "\noutcomes table\n", text, count=1)
    out, event = [], None
    for line in text.splitlines():
        out.append(line)
        if m := re.match(r"event (\w+)", line):
            event = m.group(1)
        if (m := re.match(r"\s*algorithm (\w+)\b.*\{\s*$", line)) and event is not None:
            rows = per_state[(event, m.group(1))]
            if event == "e3":  # sees the lights
                table = ", ".join(f"{v}: {s / n:.4f}" for v, (s, n) in sorted(rows.items()))
                out.append(f"        reliability {{ {table} }}")
            else:
                s_, n_ = (sum(v[i] for v in rows.values()) for i in (0, 1))
                out.append(f"        reliability {s_ / n_:.4f}")
    return "\n".join(out) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description="every registered scheme side by side")
    parser.add_argument("runs", nargs="?", type=int, default=50)
    parser.add_argument("iterations", nargs="?", type=int, default=500)
    parser.add_argument("repeats", nargs="?", type=int, default=3)
    parser.add_argument("--robot-priors", default=str(ROBOT_PRIORS), metavar="FILE")
    options = parser.parse_args()
    runs, iterations, repeats = options.runs, options.iterations, options.repeats
    machines = [(label, hgdl.load(path, scenario=scenario)) for label, path, scenario in MACHINES]
    priors = options.robot_priors
    machines.append(("robot --scenario lights_off (table-driven, estimated reliabilities)",
                     hgdl.loads(robot_table_text(priors), scenario="lights_off")))
    print(f"{runs} runs, {iterations} task runs, seed of each file, CPU-time medians of "
          f"{repeats} interleaved repeats")
    for label, machine in machines:
        jstar = optimal_cost_function(machine.program)
        programs = {name: with_scheme(machine.program, scheme_choice(name),
                                      drop_probability_forgetting=True)
                    for name in registry.names()}
        times: dict[str, list[float]] = {name: [] for name in programs}
        regrets: dict[str, np.ndarray] = {}
        for _ in range(repeats):
            for name, r in run_side_by_side(programs, jstar, runs, iterations).items():
                regrets.setdefault(name, r.regret)
                times[name].append(r.cpu / iterations)
        print(f"\n## {label}\n")
        print("| scheme | R(100) | R(500) | at optimum | to 0.95 | ms/task | x thesis |")
        print("|---|---|---|---|---|---|---|")
        base = statistics.median(times[registry.DEFAULT])
        for name in programs:
            s = summary(regrets[name], runs)
            per_task = statistics.median(times[name])
            print(f"| {name} | {s['R(100)']} | {s['R(500)']} | {s['at optimum']} | "
                  f"{s['to 0.95']} | {1e3 * per_task:.2f} | {per_task / base:.2f} |", flush=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak memory (max RSS): {peak:.0f} MiB")


if __name__ == "__main__":
    main()
