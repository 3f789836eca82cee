"""Benchmark: on-line overhead of a learner - ``start`` + the steps + ``finish``.

Run: ``.venv/bin/python bench/bench_learner.py [--schemes all] [--episodes N]``.  Uses the robot
machine's grammar and costs (``bench/robot_tables.hgd``: no world model, so no plant work) and
its three- and four-event tasks; outcomes are reported by hand from a precomputed list of
verdicts, so only hgdl's own cost is measured.  Prints the median and 10th percentile time per
episode (goal: a median of at most 50 microseconds for four-event tasks, docs/performance.md),
the scheme path the learner takes, and the load average; next to them the time of a fixed
pure-Python loop (one million additions), to compare figures taken at different loads of a
shared machine.  With ``--schemes`` the same episodes for every registered scheme (or the named
ones, comma-separated) at both stages, one line each, after the file's own (the thesis's).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

import hgdl

ROOT = Path(__file__).resolve().parents[1]
TITLE = '"case study 2, table-driven (for benchmarks)"'


def episodes(machine: hgdl.Machine, count: int) -> tuple[str, dict[int, list[float]]]:
    """The learner's path and the time of each of ``count`` episodes, by task length."""
    from hgdl.runtime.single_run import SingleRun

    learner = machine.learner(seed=0)
    path = "one run on Python numbers" if isinstance(learner._core, SingleRun) else "arrays"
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
    args = parser.parse_args()
    text = (ROOT / "bench" / "robot_tables.hgd").read_text()
    path, times = episodes(hgdl.loads(text), args.episodes)
    print(f"load average {os.getloadavg()[0]:.1f}; learner path: {path}")
    print(f"reference: a pure-Python loop of one million additions takes "
          f"{reference():.3f} s of CPU")
    for n, values in sorted(times.items()):
        print(f"{n}-event tasks ({len(values):5d} episodes): start + steps + finish "
              f"median {statistics.median(values) * 1e6:6.1f} us, "
              f"10th percentile {np.percentile(values, 10) * 1e6:6.1f} us")
    if not args.schemes:
        return
    from hgdl.schemes.registry import names

    chosen = list(names()) if args.schemes == "all" else args.schemes.split(",")
    for name in chosen:
        machine = hgdl.loads(text.replace(TITLE, f"{TITLE}\nlearning {{ scheme {name} }}"))
        path, times = episodes(machine, args.scheme_episodes)
        figures = ", ".join(f"{n} events {statistics.median(v) * 1e6:7.1f} us"
                            for n, v in sorted(times.items()))
        print(f"scheme {name:9s} ({path}): median per episode: {figures}")
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
