"""Benchmark: a table-driven sensor against ``observed yes`` (target: at most 1.5 x).

Run: ``.venv/bin/python bench/bench_sensor.py``.  The furnace's thesis scenario (outcomes from
Table 7.1, 50 runs x 500 task runs) simulated four ways, in process, side by side: ``observed
yes``, ``observed no``, a noisy sensor read as the value, the same sensor through the HMM filter
(acting on the most probable value, and by its belief).
Prints the median of seven timings (taken round-robin, so a loaded machine slows every variant
alike), the ratio to ``observed yes``, and each variant's peak traced memory (tracemalloc, one
extra run).  The time is the runtime's alone (``hgdl.runtime.simulate.run_simulation``), not the
optimality and regret reports ``Machine.simulate`` adds.
"""

from __future__ import annotations

import statistics
import time
import tracemalloc
from pathlib import Path

import hgdl
from hgdl.runtime.simulate import run_simulation

ROOT = Path(__file__).resolve().parents[1]
TARGET = 1.5

EXTRA = """
scenario bench_yes { outcomes table  environment { observed yes } }
scenario bench_no { outcomes table }
scenario bench_sensor { outcomes table  environment { estimate fuel by bench_analyser } }
scenario bench_filter { outcomes table  environment { estimate fuel by bench_tracker } }
scenario bench_belief { outcomes table  environment { estimate fuel by bench_sampler } }
"""
SENSORS = """    sensor bench_analyser of fuel { methane: [0.9, 0.1], methane_n2: [0.15, 0.85] }
    sensor bench_tracker of fuel { methane: [0.9, 0.1], methane_n2: [0.15, 0.85] }
        filter { methane: [0.995, 0.005], methane_n2: [0.0, 1.0] }
    sensor bench_sampler of fuel { methane: [0.9, 0.1], methane_n2: [0.15, 0.85] }
        filter { methane: [0.995, 0.005], methane_n2: [0.0, 1.0] } act by belief
    observed no"""


def machine() -> hgdl.Machine:
    text = (ROOT / "examples" / "furnace.hgd").read_text()
    head, sep, tail = text.partition("    observed no")
    return hgdl.loads(head + SENSORS + tail + EXTRA)


VARIANTS = (("observed yes", "bench_yes"), ("observed no", "bench_no"),
            ("table-driven sensor", "bench_sensor"), ("sensor + HMM filter", "bench_filter"),
            ("filter, act by belief", "bench_belief"))


def main(repeat: int = 7) -> None:
    m = machine()
    programs = {scen: m.with_scenario(scen).program for _, scen in VARIANTS}
    times: dict[str, list[float]] = {scen: [] for scen in programs}
    for _ in range(repeat):
        for scen, prog in programs.items():
            t = time.perf_counter()
            run_simulation(prog, 50, 500)
            times[scen].append(time.perf_counter() - t)
    base = statistics.median(times["bench_yes"])
    print(f"{'variant':<24} {'median':>10} {'ratio':>7} {'peak traced':>12}")
    worst = 1.0
    for label, scen in VARIANTS:
        t = statistics.median(times[scen])
        tracemalloc.start()
        run_simulation(programs[scen], 50, 500)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        if scen in ("bench_sensor", "bench_filter", "bench_belief"):
            worst = max(worst, t / base)
        print(f"{label:<24} {t * 1e3:7.1f} ms {t / base:7.2f} {peak / 2**20:9.1f} MB")
    verdict = "meets" if worst <= TARGET else "MISSES"
    print(f"worst sensor ratio {worst:.2f}: {verdict} the target of {TARGET} x")


if __name__ == "__main__":
    main()
