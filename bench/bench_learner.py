"""Benchmark: on-line overhead of a learner - ``start`` + the steps + ``finish``.

Run: ``.venv/bin/python bench/bench_learner.py [--schemes all] [--episodes N]``.  Uses the robot
machine's grammar and costs (``bench/robot_tables.hgd``: no world model, so no plant work) and
its three- and four-event tasks; outcomes are reported by hand from a precomputed list of
verdicts, so only hgdl's own cost is measured.  Prints the median and 10th percentile time per
episode (goal: a median of at most 50 microseconds for four-event tasks, docs/performance.md),
the scheme path the learner takes (the compiled step, built first if it is not cached, unless
``HGDL_KERNEL=0``), the load average and the peak memory; next to them the time of a fixed
pure-Python loop (one million additions), to compare figures taken at different loads of a
shared machine.  With ``--schemes`` the same episodes for every registered scheme (or the named
ones, comma-separated) at both stages, one line each, after the file's own (the thesis's).
``--counts N`` counts instead the Python opcodes and calls of N episodes (deterministic, whatever
the machine's load; for instructions run the script under ``valgrind --tool=callgrind`` with two
values of ``--episodes`` and subtract).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import hgdl

ROOT = Path(__file__).resolve().parents[1]
TITLE = '"case study 2, table-driven (for benchmarks)"'


def path_of(learner: Any) -> str:
    """The path the learner's episodes take (its core)."""
    from hgdl.runtime.single_run import SingleRun

    if isinstance(learner._core, SingleRun):
        return "one run on Python numbers"
    return "arrays" if learner._core is learner._hlsa else "compiled"


def episodes(machine: hgdl.Machine, count: int) -> tuple[str, dict[int, list[float]]]:
    """The learner's path and the time of each of ``count`` episodes, by task length."""
    learner = machine.learner(seed=0)
    path = path_of(learner)
    verdicts: list[bool] = (np.random.default_rng(0).random(count * 8) < 0.85).tolist()
    k = 0
    times: dict[int, list[float]] = {}
    clock = time.perf_counter
    state = {"lights": "on"}
    for _ in range(count):
        t = clock()
        episode = learner.start(state=state)
        for step in episode:
            step.report(success=verdicts[k])
            k += 1
        episode.finish()
        elapsed = clock() - t
        times.setdefault(len(episode.task), []).append(elapsed)
    return path, times


def counts(machine: hgdl.Machine, count: int) -> tuple[float, float]:
    """Python opcodes and Python calls per episode over ``count`` episodes (``sys.settrace``;
    deterministic, unlike the times: the loop of :func:`episodes` without the clock)."""
    learner = machine.learner(seed=0)
    verdicts: list[bool] = (np.random.default_rng(0).random(count * 8) < 0.85).tolist()
    tally = {"opcode": 0, "call": 0}

    def trace(frame: Any, event: str, arg: Any) -> Any:
        frame.f_trace_opcodes = True
        if event in tally:
            tally[event] += 1
        return trace

    state = {"lights": "on"}
    k = 0
    sys.settrace(trace)
    try:
        for _ in range(count):
            episode = learner.start(state=state)
            for step in episode:
                step.report(success=verdicts[k])
                k += 1
            episode.finish()
    finally:
        sys.settrace(None)
    return tally["opcode"] / count, tally["call"] / count


def reference() -> float:
    """CPU seconds of a pure-Python loop of one million additions."""
    t = time.process_time()
    total = 0
    for i in range(10**6):
        total += i
    return time.process_time() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--schemes", default="",
                        help="'all' or comma-separated scheme names: also time these")
    parser.add_argument("--episodes", type=int, default=6000, help="episodes of the file's scheme")
    parser.add_argument("--scheme-episodes", type=int, default=2000,
                        help="episodes of each scheme of --schemes")
    parser.add_argument("--counts", type=int, default=0, metavar="N",
                        help="instead of timing, count Python opcodes and calls per episode "
                             "over N episodes of the file's scheme")
    args = parser.parse_args()
    text = (ROOT / "bench" / "robot_tables.hgd").read_text()
    from hgdl.runtime.kernel import learner_step, mode

    if mode() != "numpy":  # the warm-cache figure: the compiled step built first if it is not
        learner_step.load(True)
    if args.counts:
        ops, calls = counts(hgdl.loads(text), args.counts)
        print(f"per episode ({args.counts} episodes, the mix of three- and four-event tasks): "
              f"{ops:.0f} Python opcodes, {calls:.1f} Python calls")
        return
    path, times = episodes(hgdl.loads(text), args.episodes)
    print(f"load average {os.getloadavg()[0]:.1f}; learner path: {path}")
    print(f"reference: a pure-Python loop of one million additions takes "
          f"{reference():.3f} s of CPU")
    for n, values in sorted(times.items()):
        print(f"{n}-event tasks ({len(values):5d} episodes): start + steps + finish "
              f"median {statistics.median(values) * 1e6:6.1f} us, "
              f"10th percentile {np.percentile(values, 10) * 1e6:6.1f} us")
    if not args.schemes:
        print(peak())
        return
    from hgdl.schemes.registry import names

    chosen = list(names()) if args.schemes == "all" else args.schemes.split(",")
    for name in chosen:
        machine = hgdl.loads(text.replace(TITLE, f"{TITLE}\nlearning {{ scheme {name} }}"))
        path, times = episodes(machine, args.scheme_episodes)
        figures = ", ".join(f"{n} events {statistics.median(v) * 1e6:7.1f} us"
                            for n, v in sorted(times.items()))
        print(f"scheme {name:9s} ({path}): median per episode: {figures}")
    print(f"load average {os.getloadavg()[0]:.1f}; {peak()}")


def peak() -> str:
    """The process's peak resident set size."""
    return f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB"


if __name__ == "__main__":
    main()
