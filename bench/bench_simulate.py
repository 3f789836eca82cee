"""Benchmark: ``hgdl simulate examples/furnace.hgd`` (50 x 500) against a pure-Python baseline.

Run: ``.venv/bin/python bench/bench_simulate.py``.  Prints the in-process time of the vectorized
runtime, of the per-run per-step baseline (``bench/baseline_hlsa.py``), their ratio, and the wall
time and peak memory of the whole command (start-up included), each the median of several runs.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from baseline_hlsa import simulate_baseline  # noqa: E402

import hgdl  # noqa: E402


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    path = ROOT / "examples" / "furnace.hgd"
    machine = hgdl.load(path, scenario="thesis") if _has_thesis(path) else hgdl.load(path)
    runs, iterations = 50, 500
    fast = median_time(lambda: machine.simulate(runs=runs, iterations=iterations), 5)
    slow = median_time(lambda: simulate_baseline(machine.model, runs, iterations), 3)
    print(f"vectorized runtime, in process: {fast * 1e3:8.1f} ms  (50 x 500)")
    print(f"pure-Python baseline:           {slow * 1e3:8.1f} ms")
    print(f"speed-up:                       {slow / fast:8.1f} x")
    big = 500
    fast_big = median_time(lambda: machine.simulate(runs=big, iterations=iterations), 3)
    slow_big = median_time(lambda: simulate_baseline(machine.model, big, iterations), 1)
    print(f"at {big} x 500: runtime {fast_big * 1e3:.0f} ms, baseline {slow_big * 1e3:.0f} ms, "
          f"speed-up {slow_big / fast_big:.1f} x")
    exe = Path(sys.executable).with_name("hgdl")
    args = [str(exe), "simulate", str(path), "--quiet"]
    if _has_thesis(path):
        args += ["--scenario", "thesis"]
    walls, peaks = [], []
    for _ in range(5):
        t = time.perf_counter()
        out = subprocess.run(["/usr/bin/time", "-f", "%M", *args], capture_output=True, text=True,
                             check=True)
        walls.append(time.perf_counter() - t)
        peaks.append(int(out.stderr.strip().splitlines()[-1]))
    print(f"whole command (start-up incl.): {statistics.median(walls) * 1e3:8.1f} ms  "
          f"(median of 5), peak RSS {max(peaks) / 1024:.0f} MB")


def _has_thesis(path: Path) -> bool:
    return "scenario thesis" in path.read_text()


if __name__ == "__main__":
    main()
