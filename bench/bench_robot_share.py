"""Where one worker of the robot's main job spends its CPU: the shares of its parts.

Simulates one worker's share of ``hgdl simulate examples/robot.hgd`` (runs 0 - 24 of the 50,
150 task runs) with ``Lockstep`` in this process, after a warm-up task run (libraries loaded,
python-control's models built), and measures the CPU time (``time.process_time``) spent inside
each event's implementation, e1's moves (``simulate_planned_moves``: the kernel and its
inputs), the specification's verdicts, the world resets and the statistics; the rest is the
lock-step loop itself (derivation, choices, learning updates, the executor).  Run::

    .venv/bin/python bench/bench_robot_share.py [--runs 25] [--iterations 150]
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import hgdl
import hgdl.plants.robot.computed_torque as ct
from hgdl.runtime import executor, kernel
from hgdl.runtime.accumulation import Accumulator
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.world_hooks import WorldHooks

ROBOT = Path(__file__).resolve().parents[1] / "examples" / "robot.hgd"
SPENT: Counter[str] = Counter()


def timed(name: str, function: Callable[..., Any]) -> Callable[..., Any]:
    """``function``, its CPU time added to ``SPENT[name]``."""
    def call(*args: Any, **kwargs: Any) -> Any:
        start = time.process_time()
        try:
            return function(*args, **kwargs)
        finally:
            SPENT[name] += time.process_time() - start

    return call


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=25)
    parser.add_argument("--iterations", type=int, default=150)
    args = parser.parse_args()
    program = hgdl.load(ROBOT).program
    kernel.prepare(program, 50, args.iterations)
    Lockstep(program, np.arange(2)).run(1)  # warm-up
    for event in program.machine.events:
        for algorithm in event.algorithms:
            impl = algorithm.implementation
            if impl is not None:  # frozen records: the timed function set in place
                object.__setattr__(impl, "function", timed(event.name, impl.function))
    ct.simulate_planned_moves = timed("e1 moves (kernel)", ct.simulate_planned_moves)
    executor.Executor._verdict = timed("verdicts", executor.Executor._verdict)  # type: ignore[method-assign]
    WorldHooks.begin_task = timed("world resets", WorldHooks.begin_task)  # type: ignore[method-assign]
    Accumulator.record = timed("statistics", Accumulator.record)  # type: ignore[method-assign]
    lock = Lockstep(program, np.arange(args.runs))
    start = time.process_time()
    lock.run(args.iterations)
    total = time.process_time() - start
    print(f"{args.runs} runs x {args.iterations} task runs, load average "
          f"{os.getloadavg()[0]:.2f}: {total:.2f} s CPU")
    inside = sum(v for k, v in SPENT.items() if k != "e1 moves (kernel)")
    for name, seconds in sorted(SPENT.items(), key=lambda kv: -kv[1]):
        print(f"  {name:20s} {seconds:6.2f} s  {100 * seconds / total:5.1f} %")
    rest = total - inside
    print(f"  {'the rest':20s} {rest:6.2f} s  {100 * rest / total:5.1f} %  "
          "(lock-step loop, learning updates, executor)")


if __name__ == "__main__":
    main()
