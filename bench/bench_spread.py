"""The spread over runs (hgdl.runtime.spread) inside Machine.simulate: its C against its numpy
path, in the same process, alternately.

For inspection 1000 x 500 and the generated 7-event machine (markov7) 1000 x 600, each run
reports the CPU of ``Accumulator._reduce_spread`` (the reducing thread's own CPU: the C releases
the GIL, and other groups' threads run meanwhile) and of the whole simulation (the process's
CPU).  The numpy path is had by withholding the C library (``spread_native.load`` giving None),
so the simulation kernel is the same in both.  Run with ``nice -n 10`` on a shared machine.

    PYTHONPATH=. python bench/bench_spread.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import generated

import hgdl
from hgdl.runtime import accumulation, spread_native

ROOT = Path(__file__).resolve().parents[1]


def _measure(simulate: Callable[[], Any], native: bool) -> tuple[float, float]:
    """(CPU of the spread's reduction, CPU of the whole simulation) of one simulation."""
    spent = [0.0]
    reduce, load = accumulation.Accumulator._reduce_spread, spread_native.load

    def timed(self: accumulation.Accumulator, *args: Any) -> None:
        start = time.thread_time()
        reduce(self, *args)
        spent[0] += time.thread_time() - start

    accumulation.Accumulator._reduce_spread = timed  # type: ignore[method-assign]
    if not native:
        spread_native.load = lambda build: None  # type: ignore[assignment]
    try:
        start = time.process_time()
        simulate()
        return spent[0], time.process_time() - start
    finally:
        accumulation.Accumulator._reduce_spread = reduce  # type: ignore[method-assign]
        spread_native.load = load  # type: ignore[assignment]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    assert spread_native.load(True) is not None, "no C library (no compiler?)"
    inspection = hgdl.load(ROOT / "examples" / "inspection.hgd")
    markov = hgdl.loads(generated.markov_machine(1000, 600))
    jobs = {
        "inspection 1000 x 500": lambda: inspection.simulate(runs=1000, iterations=500),
        "markov7 1000 x 600": lambda: markov.simulate(),
    }
    print(f"{'job':24} {'path':6} {'spread CPU (s)':>22} {'simulation CPU (s)':>22}")
    for label, simulate in jobs.items():
        simulate()  # imports, the kernel's library, caches
        figures: dict[bool, list[tuple[float, float]]] = {True: [], False: []}
        for _ in range(args.repeat):
            for native in (False, True):
                figures[native].append(_measure(simulate, native))
        for native in (False, True):
            spread = [s for s, _ in figures[native]]
            whole = [w for _, w in figures[native]]
            print(f"{label:24} {'C' if native else 'numpy':6} "
                  f"{min(spread):6.3f} - {max(spread):5.3f} ({statistics.median(spread):5.3f})"
                  f" {min(whole):6.2f} - {max(whole):5.2f} ({statistics.median(whole):5.2f})")


if __name__ == "__main__":
    main()
