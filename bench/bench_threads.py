"""Where splitting a table-driven simulation over threads pays (``hgdl.runtime.threads``).

For each number of runs n: one group's CPU time, and for a group of n/2 runs its CPU time and
the part of it that holds the GIL (everything but the C kernels' calls through ctypes and the
uniforms' fill, which release it), all timed by thread CPU time, so the figures hardly depend on
the machine's load.  Two groups of n/2 on two free CPUs take at least
``max(2 x held, one group of n/2)``: the GIL-held parts run one at a time.  The ratio to one
group's time is the best splitting can give (GIL hand-offs cost more); below 1 it cannot pay.
Then the wall and CPU time of ``Machine.simulate`` with 1 and 2 groups, which need free CPUs to
mean anything (the load average is printed).

``--work`` instead measures what the default number of groups rests on
(:func:`hgdl.runtime.workers.thread_jobs`), for several table-driven machines: the C kernels'
estimated work per run and task run (:func:`hgdl.runtime.workers.kernel_work`, entries of the
learning arrays), the C's thread CPU time per run and task run and per entry, the GIL-held time
of a group of 500 runs per task run, and the default groups for 1000 runs on 2 and 4 CPUs.
Run::

    .venv/bin/python bench/bench_threads.py [FILE.hgd] [--iterations 300] [--work]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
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
    from hgdl.runtime import simulate

    machine = hgdl.load(path)
    machine.simulate(runs=50, iterations=20)  # the kernel loaded, the modules imported
    free = [0.0]

    def group(runs: int) -> tuple[float, float]:
        best = (float("inf"), 0.0)
        for _ in range(3):
            free[0] = 0.0
            start = time.thread_time()
            simulate.run_simulation(machine.program, runs, iterations, jobs=1)
            best = min(best, (time.thread_time() - start, free[0]))
        return best

    with _free_time(free):
        for n in RUNS:
            one, _ = group(n)
            half, half_free = group(n // 2)
            bound = max(2 * (half - half_free), half)
            print(f"runs {n:5d}: one group {one:.3f} s CPU; a group of {n // 2}: {half:.3f} s, "
                  f"GIL held {half - half_free:.3f} s; two groups >= {bound:.3f} s "
                  f"({one / bound:.2f} x at best)", flush=True)


@contextlib.contextmanager
def _free_time(free: list[float]) -> Iterator[None]:
    """Count into ``free[0]`` the thread CPU time spent in the C kernels' calls and the
    uniforms' fill (what runs without the GIL)."""
    from hgdl.runtime import kernel, lockstep

    library = kernel.load(False)
    if library is None:
        raise SystemExit("no compiled kernel: nothing runs without the GIL")
    kernel._LOADED["library"] = kernel.Library(
        *(_timed(free, f) for f in (library.task_run, library.block_series,
                                    library.block_changes)))
    uniforms = lockstep.Lockstep.uniforms
    lockstep.Lockstep.uniforms = _timed(free, uniforms)  # type: ignore[method-assign]
    try:
        yield
    finally:
        kernel._LOADED["library"] = library
        lockstep.Lockstep.uniforms = uniforms  # type: ignore[method-assign]


def _machines() -> list[tuple[str, Any]]:
    import generated

    import hgdl

    return [
        ("four_algorithms", hgdl.load(ROOT / "examples" / "four_algorithms.hgd")),
        ("inspection", hgdl.load(ROOT / "examples" / "inspection.hgd")),
        ("furnace thesis", hgdl.load(ROOT / "examples" / "furnace.hgd", scenario="thesis")),
        ("markov7", hgdl.loads(generated.markov_machine(1000, 600))),
        ("6 binary variables", hgdl.loads(generated.state_variables(6))),
    ]


def work(iterations: int) -> None:
    from hgdl.runtime import simulate, workers

    machines = _machines()
    for _, machine in machines:
        machine.simulate(runs=50, iterations=20)  # the kernel loaded, the modules imported
    free = [0.0]
    cpus = workers.cpus
    with _free_time(free):
        for name, machine in machines:
            program = machine.program
            entries = workers.kernel_work(program)
            got = {}
            for n in (500, 1000):
                best = (float("inf"), 0.0)
                for _ in range(3):
                    free[0] = 0.0
                    start = time.thread_time()
                    simulate.run_simulation(program, n, iterations, jobs=1)
                    best = min(best, (time.thread_time() - start, free[0]))
                got[n] = best
            c_us = got[1000][1] / iterations / 1000 * 1e6
            held_us = (got[500][0] - got[500][1]) / iterations * 1e6
            groups = []
            for n_cpus in (2, 4):
                workers.cpus = lambda n_cpus=n_cpus: n_cpus  # type: ignore[assignment]
                groups.append(workers.thread_jobs(program, 1000, iterations))
            workers.cpus = cpus
            print(f"{name:20s} work {entries:4d} entries; C {c_us:5.2f} us per run and task run"
                  f" ({c_us / entries * 1000:4.0f} ns per entry); a group of 500: GIL held"
                  f" {held_us:4.0f} us, C {got[500][1] / iterations * 1e6:5.0f} us per task run;"
                  f" 1000 runs: {groups[0]} group(s) on 2 CPUs, {groups[1]} on 4", flush=True)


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
    parser.add_argument("--work", action="store_true",
                        help="the default groups' basis for several machines (module docstring)")
    args = parser.parse_args()
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    if args.work:
        print(f"{args.iterations} task runs, {os.cpu_count()} CPUs, load {load}")
        work(args.iterations)
    else:
        print(f"{args.file}, {args.iterations} task runs, {os.cpu_count()} CPUs, load {load}")
        bounds(Path(args.file), args.iterations)
        walls(Path(args.file), args.iterations, args.repeat)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"load {load} at the end", file=sys.stderr)


if __name__ == "__main__":
    main()
