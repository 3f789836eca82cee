"""Benchmark: on-line overhead of a learner - ``start`` + the steps + ``finish``.

Run: ``.venv/bin/python bench/bench_learner.py``.  Uses the robot machine's grammar and costs
(``bench/robot_tables.hgd``: no world model, so no plant work) and its four-event tasks; outcomes
are reported by hand, so only hgdl's own cost is measured.  Prints the median and 10th
percentile time per episode (goal: a median of at most 50 microseconds for four-event tasks,
docs/performance.md), the scheme path the learner takes, and the load average; next to them the
time of a fixed pure-Python loop (one million additions), to compare figures taken at different
loads of a shared machine.
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

import numpy as np

import hgdl

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    from hgdl.runtime.single_run import SingleRun

    machine = hgdl.load(ROOT / "bench" / "robot_tables.hgd")
    learner = machine.learner(seed=0)
    path = "one run on Python numbers" if isinstance(learner._core, SingleRun) else "arrays"
    print(f"load average {os.getloadavg()[0]:.1f}; learner path: {path}")
    outcomes = np.random.default_rng(0).random(10**6) < 0.85
    k = 0
    times: dict[int, list[float]] = {}
    clock = time.perf_counter
    for _ in range(6000):
        t = clock()
        episode = learner.start(state={"lights": "on"})
        for step in episode:
            step.report(success=bool(outcomes[k]))
            k += 1
        episode.finish()
        times.setdefault(len(episode.task), []).append(clock() - t)
    t = time.process_time()
    total = 0
    for i in range(10**6):
        total += i
    print(f"reference: a pure-Python loop of one million additions takes "
          f"{time.process_time() - t:.3f} s of CPU")
    for n, values in sorted(times.items()):
        print(f"{n}-event tasks ({len(values):5d} episodes): start + steps + finish "
              f"median {statistics.median(values) * 1e6:6.1f} us, "
              f"10th percentile {np.percentile(values, 10) * 1e6:6.1f} us")


if __name__ == "__main__":
    main()
