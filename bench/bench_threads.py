"""Where splitting a table-driven simulation over threads pays (``hgdl.runtime.threads``).

For each number of runs n: one group's CPU time, and for a group of n/2 runs its CPU time and
the part of it that holds the GIL (everything but the C kernels' calls through ctypes and the
uniforms' fill, which release it), all timed by thread CPU time, so the figures hardly depend on
the machine's load.  Two groups of n/2 on two free CPUs take at least
``max(2 x held, one group of n/2)``: the GIL-held parts run one at a time.  The ratio to one
group's time is the best splitting can give (GIL hand-offs cost more); below 1 it cannot pay.
Then the wall and CPU time of ``Machine.simulate`` with 1 and 2 groups, which need free CPUs to
mean anything (the load average is printed).  Run::

    .venv/bin/python bench/bench_threads.py [FILE.hgd] [--iterations 300]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RUNS = (10, 50, 100, 200, 400, 1000)


def _timed(spent: list[float], function: Callable[..., Any]) -> Callable[..., Any]:
    def call(*args: Any) -> Any:
        start = time.thread_time()
        try:
            return function(*args)
        finally:
            spent[0] += time.thread_time() - start
    return call


def bounds(path: Path, iterations: int) -> None:
    import hgdl
    from hgdl.runtime import kernel, lockstep, simulate

    machine = hgdl.load(path)
    machine.simulate(runs=50, iterations=20)  # the kernel loaded, the modules imported
    library = kernel.load(False)
    if library is None:
        print("no compiled kernel: nothing runs without the GIL")
        return
    free = [0.0]
    kernel._LOADED["library"] = kernel.Library(
        *(_timed(free, f) for f in (library.task_run, library.block_series,
                                    library.block_changes)))
    uniforms = lockstep.Lockstep.uniforms
    lockstep.Lockstep.uniforms = _timed(free, uniforms)  # type: ignore[method-assign]

    def group(runs: int) -> tuple[float, float]:
        best = (float("inf"), 0.0)
        for _ in range(3):
            free[0] = 0.0
            start = time.thread_time()
            simulate.run_simulation(machine.program, runs, iterations, jobs=1)
            best = min(best, (time.thread_time() - start, free[0]))
        return best

    try:
        for n in RUNS:
            one, _ = group(n)
            half, half_free = group(n // 2)
            bound = max(2 * (half - half_free), half)
            print(f"runs {n:5d}: one group {one:.3f} s CPU; a group of {n // 2}: {half:.3f} s, "
                  f"GIL held {half - half_free:.3f} s; two groups >= {bound:.3f} s "
                  f"({one / bound:.2f} x at best)", flush=True)
    finally:
        kernel._LOADED["library"] = library
        lockstep.Lockstep.uniforms = uniforms  # type: ignore[method-assign]


def walls(path: Path, iterations: int, repeat: int) -> None:
    import hgdl

    machine = hgdl.load(path)
    for n in RUNS:
        got: dict[int, tuple[list[float], list[float]]] = {1: ([], []), 2: ([], [])}
        for _ in range(repeat):
            for jobs in (1, 2):  # interleaved: the same load for both
                start, cpu = time.perf_counter(), time.process_time()
                machine.simulate(runs=n, iterations=iterations, jobs=jobs, spread=False)
                got[jobs][0].append(time.perf_counter() - start)
                got[jobs][1].append(time.process_time() - cpu)
        print(f"runs {n:5d}: " + "; ".join(
            f"{jobs} group{'s' if jobs > 1 else ''} wall {min(w):.3f} - {max(w):.3f} s "
            f"(median {statistics.median(w):.3f}), CPU {min(c):.3f} - {max(c):.3f} s"
            for jobs, (w, c) in got.items()), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?", default=str(ROOT / "examples" / "inspection.hgd"))
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{args.file}, {args.iterations} task runs, {os.cpu_count()} CPUs, load {load}")
    bounds(Path(args.file), args.iterations)
    walls(Path(args.file), args.iterations, args.repeat)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"load {load} at the end", file=sys.stderr)


if __name__ == "__main__":
    main()
