"""Benchmark e1 (computed-torque move of the full PUMA 560): cost per execution.

Measures, in one process:

* the one-time cost with a cold cache (build the CasADi expressions, generate C, gcc -O2) and
  with a warm cache (load the cached library), each in a fresh cache state;
* e1 per execution, amortized over batches of ``--batch`` runs (default 25, the size of a
  batch when 50 runs split between a11 and a12), timing only ``computed_torque``: the worlds are
  prepared (begin_task, a41 plan to the rough estimate) outside the timed region; fastest of
  ``--repeat`` passes;
* the same executions on the two-lane kernel alone (SSE2), for comparison with the AVX widths
  this processor runs;
* ``--chunk N``: N executions through CasADi's generated chunk (the kernel's fallback when
  the lane kernel cannot be built), for comparison;
* optionally (``--interpreted N``) the interpreted fallback on N executions;
* peak resident memory of the process (``ru_maxrss``).

Usage::

    .venv/bin/python bench/bench_robot_e1.py                   # 2000 executions, batches of 25
    .venv/bin/python bench/bench_robot_e1.py --executions 7500 --batch 25 --interpreted 50
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
import warnings

from hgdl.plants.robot import computed_torque as ct
from hgdl.plants.robot.sampling import fresh_batch


def time_executions(executions: int, batch_size: int, repeat: int = 1) -> tuple[float, float]:
    """Wall-clock and CPU seconds per e1 execution, amortized over batches.

    The batches are prepared once; the timed pass over all of them is repeated ``repeat`` times
    and the fastest pass is reported (the CPU time, ``time.process_time``, and the minimum over
    passes are less sensitive than one wall-clock pass to other processes sharing the machine).
    """
    sizes = [min(batch_size, executions - done) for done in range(0, executions, batch_size)]
    batches = [fresh_batch(range(size), seed) for seed, size in enumerate(sizes)]
    best_wall = best_cpu = float("inf")
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        for batch in batches:
            ct.computed_torque(batch, kp=100.0, kv=8.0)
        best_wall = min(best_wall, time.perf_counter() - start)
        best_cpu = min(best_cpu, time.process_time() - start_cpu)
    return best_wall / executions, best_cpu / executions


def one_time_cost() -> float:
    """Seconds to get e1's compiled code: the lane kernels and the CasADi chunks."""
    ct.simulator.cache_clear()
    ct.moves_kernel.cache_clear()
    start = time.perf_counter()
    ct.moves_kernel()
    ct.simulator()
    ct.simulator(1)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--executions", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=25)
    parser.add_argument("--chunk", type=int, default=0, help="executions, CasADi's C chunk")
    parser.add_argument("--interpreted", type=int, default=0, help="executions, interpreted")
    parser.add_argument("--repeat", type=int, default=3, help="timed passes (fastest reported)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as cache:
        os.environ["HGDL_CACHE_DIR"] = cache
        cold = one_time_cost()
        warm = one_time_cost()
        kernels = ct.moves_kernel()
        widths = sorted(kernels) if kernels else []
        wall, cpu = time_executions(args.executions, args.batch, args.repeat)
        print(
            f"Ts = {ct.CONTROL_PERIOD * 1e3:g} ms, settle {ct.SETTLE_TIME * 1e3:g} ms, "
            f"lane kernel widths {widths} (runs per call, whole moves)"
        )
        print(
            f"one-time cost: cold cache {cold:.2f} s (expressions + C + gcc), "
            f"warm cache {warm:.3f} s"
        )
        print(
            f"e1 compiled: {wall * 1e3:.3f} ms per execution (CPU {cpu * 1e3:.3f} ms) over "
            f"{args.executions} executions in batches of {args.batch}, fastest of {args.repeat}"
        )
        if kernels and len(kernels) > 1:
            kernel = ct.moves_kernel
            ct.moves_kernel = lambda: {2: kernels[2]}  # type: ignore[assignment]
            wall2, cpu2 = time_executions(args.executions, args.batch, args.repeat)
            ct.moves_kernel = kernel  # type: ignore[assignment]
            print(
                f"e1, two lanes only: {wall2 * 1e3:.3f} ms per execution "
                f"(CPU {cpu2 * 1e3:.3f} ms)"
            )
        if args.chunk:
            kernel = ct.moves_kernel
            ct.moves_kernel = lambda: None  # type: ignore[assignment]
            wall, cpu = time_executions(args.chunk, args.batch)
            ct.moves_kernel = kernel  # type: ignore[assignment]
            print(
                f"e1 through CasADi's chunk: {wall * 1e3:.3f} ms per execution "
                f"(CPU {cpu * 1e3:.3f} ms) over {args.chunk} executions"
            )
        if args.interpreted:
            os.environ["CC"] = "/nonexistent/cc"
            ct.moves_kernel.cache_clear()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                one_time_cost()
                wall, cpu = time_executions(args.interpreted, args.batch)
            print(
                f"e1 interpreted (no C compiler): {wall * 1e3:.1f} ms per execution "
                f"(CPU {cpu * 1e3:.1f} ms) over {args.interpreted} executions"
            )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak resident memory: {peak:.0f} MiB; load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
