"""Benchmark: on-line overhead of a learner - ``start`` + the steps + ``finish``.

Run: ``.venv/bin/python bench/bench_learner.py``.  Uses the robot machine's grammar and costs
(``bench/robot_tables.hgd``: no world model, so no plant work) and its four-event tasks; outcomes
are reported by hand, so only hgdl's own cost is measured.  Prints the
best and median time per episode over repeated blocks (target: under 200 microseconds).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

import hgdl

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    machine = hgdl.load(ROOT / "bench" / "robot_tables.hgd")
    learner = machine.learner(seed=0)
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
    for n, values in sorted(times.items()):
        print(f"{n}-event tasks ({len(values):5d} episodes): start + steps + finish "
              f"median {statistics.median(values) * 1e6:6.1f} us, "
              f"10th percentile {np.percentile(values, 10) * 1e6:6.1f} us")


if __name__ == "__main__":
    main()
