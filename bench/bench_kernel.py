"""The lockstep simulation's task runs with the compiled kernel and on the numpy path.

For each machine: CPU time per run and task run of ``Lockstep.step`` alone (the execution
algorithm's steps 1-7, no statistics), with the kernel (:mod:`hgdl.runtime.kernel`) and with
``HGDL_KERNEL=0``; of ``Lockstep.run`` (the steps and the recording of every series: with the
kernel, the series computed in C, :mod:`hgdl.runtime.kernel.statistics`; the numpy path's
otherwise); then the same machine under every other registered scheme (which the kernel does
not run), on the numpy path.  Then ``hgdl simulate`` of a 10 x 50 machine, whole process,
on a cold cache (the job is too small to compile the kernel: the numpy path) and on a warm one.
Run::

    nice -n 10 .venv/bin/python bench/bench_kernel.py [--runs 1000] [--iterations 128]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import generated  # noqa: E402
from process_tree import measure  # noqa: E402

import hgdl  # noqa: E402
from hgdl.model.machine import SchemeChoice  # noqa: E402
from hgdl.runtime import kernel  # noqa: E402
from hgdl.runtime.lockstep import Lockstep  # noqa: E402
from hgdl.runtime.override import with_scheme  # noqa: E402
from hgdl.runtime.program import compile_machine  # noqa: E402
from hgdl.schemes.registry import names as scheme_names  # noqa: E402


def _per_task(program, runs: int, iterations: int, use: str) -> float:  # type: ignore[no-untyped-def]
    """CPU microseconds per run and task run of Lockstep.step."""
    os.environ[kernel.ENVIRONMENT] = use
    lock = Lockstep(program, np.arange(runs))
    lock.kernel = kernel.attach(lock, 10**9)
    if use == "1" and lock.kernel is None:
        raise SystemExit(f"the kernel does not apply: {kernel.unsupported(lock)}")
    start = time.process_time()
    for it in range(iterations):
        lock.step(it)
    return (time.process_time() - start) / (runs * iterations) * 1e6


def _per_run(program, runs: int, iterations: int, use: str) -> float:  # type: ignore[no-untyped-def]
    """CPU microseconds per run and task run of Lockstep.run (steps and statistics)."""
    os.environ[kernel.ENVIRONMENT] = use
    lock = Lockstep(program, np.arange(runs))
    start = time.process_time()
    lock.run(iterations)
    return (time.process_time() - start) / (runs * iterations) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--iterations", type=int, default=128)
    args = parser.parse_args()
    assert kernel.load(build=True) is not None, "no C compiler"
    print(f"load average {os.getloadavg()[0]:.2f}; CPU us per run and task run of "
          f"Lockstep.step, {args.runs} runs x {args.iterations} task runs")
    machines = {
        "inspection": (hgdl.load(ROOT / "examples" / "inspection.hgd").model, None),
        "four_algorithms": (hgdl.load(ROOT / "examples" / "four_algorithms.hgd").model, None),
        "furnace thesis": (hgdl.load(ROOT / "examples" / "furnace.hgd").model, "thesis"),
        "markov7": (hgdl.loads(generated.markov_machine()).model, None),
    }
    print(f"{'':18s} {'step':>17s} {'run (with statistics)':>24s}")
    print(f"{'machine':18s} {'kernel':>8s} {'numpy':>8s} {'ratio':>6s} {'kernel':>8s} "
          f"{'numpy':>8s} {'ratio':>6s}   other schemes (numpy, step)")
    for label, (model, scenario) in machines.items():
        program = compile_machine(model, scenario)
        fast = _per_task(program, args.runs, args.iterations, "1")
        slow = _per_task(program, args.runs, args.iterations, "0")
        whole_fast = _per_run(program, args.runs, args.iterations, "1")
        whole_slow = _per_run(program, args.runs, args.iterations, "0")
        others = []
        for name in scheme_names():
            if name == "thesis":
                continue
            try:
                cost = _per_task(with_scheme(program, SchemeChoice(name), True), args.runs,
                                 args.iterations, "0")
            except Exception as exc:  # noqa: BLE001 - a scheme refusing a setting is shown
                others.append(f"{name} -({type(exc).__name__})")
                continue
            others.append(f"{name} {cost:.1f} ({cost / fast:.0f}x)")
        print(f"{label:18s} {fast:8.2f} {slow:8.2f} {slow / fast:5.1f}x {whole_fast:8.2f} "
              f"{whole_slow:8.2f} {whole_slow / whole_fast:5.1f}x   {', '.join(others)}")
    os.environ.pop(kernel.ENVIRONMENT)
    with tempfile.TemporaryDirectory(prefix="hgdl-kernel-") as tmp:
        path = Path(tmp) / "small.hgd"
        path.write_text(generated.markov_machine(10, 50))
        env = dict(os.environ, PYTHONPATH=str(ROOT), HGDL_CACHE_DIR=str(Path(tmp) / "cache"))
        argv = [sys.executable, "-m", "hgdl.cli.main", "simulate", str(path), "--quiet"]
        for label in ("cold cache", "warm cache"):
            if label == "warm cache":
                measure([sys.executable, "-c", "from hgdl.runtime import kernel; "
                         "kernel.load(build=True)"], cwd=ROOT, env=env)
            runs = [measure(argv, cwd=ROOT, env=env) for _ in range(5)]
            assert all(r.returncode == 0 for r in runs), runs[-1].stderr
            print(f"hgdl simulate 10 x 50, {label}: wall "
                  f"{statistics.median(r.wall for r in runs):.2f} s, CPU "
                  f"{statistics.median(r.cpu for r in runs):.2f} s, "
                  f"{max(r.peak_mib for r in runs):.0f} MB; "
                  f"cached kernels: {len(list((Path(tmp) / 'cache').glob('*.so')))}")


if __name__ == "__main__":
    main()
