"""Speed of the robot plant models this package owns: e3 (stereo), e2 / e5 (grasps), world reset
(run by run and batched).

Times one call per batch size (median of repeats, after a warm-up call that builds and caches
the python-control models) and prints microseconds per run.  Run::

    .venv/bin/python bench/robot_speed.py
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from hgdl.plants.robot import geometry as g
from hgdl.plants.robot.compliance import grasp_hard, grasp_with_compliance
from hgdl.plants.robot.stereo import locate_object
from hgdl.plants.robot.world import StrutWorld
from hgdl.protocol import Batch

REPEATS = 20


def batch_of(n: int) -> Batch:
    worlds = []
    for i in range(n):
        world = StrutWorld()
        world.begin_task({"lights": "on"}, np.random.default_rng(i))
        world.tip = g.TRANS(0, 0, 0.1) @ world.rough_estimate
        world.q = world.grasp_configuration.copy()
        worlds.append(world)
    rngs = tuple(np.random.default_rng([1, i]) for i in range(n))
    return Batch(np.arange(n), 0, tuple(worlds), rngs, tuple({"lights": "on"} for _ in range(n)))


def per_run(call: Callable[[Batch], object], n: int) -> float:
    """Median wall time of ``call`` on a batch of n runs, in microseconds per run."""
    times = []
    for _ in range(REPEATS):
        batch = batch_of(n)
        start = time.perf_counter()
        call(batch)
        times.append(time.perf_counter() - start)
    return statistics.median(times) / n * 1e6


def main() -> None:
    cases: dict[str, Callable[[Batch], object]] = {
        "e3 locate_object (a32)": lambda b: locate_object(
            b, resolution_error=0.46, spot_noise_on=0.05, spot_noise_off=0.3,
            spot_coverage=0.4),
        "e2 grasp_with_compliance (a22)": lambda b: grasp_with_compliance(
            b, B=30, K=10, position_widening=0.2, orientation_widening=0.5),
        "e5 grasp_hard (a51)": lambda b: grasp_hard(b),
        "StrutWorld.begin_task": lambda b: [
            w.begin_task({"lights": "on"}, r) for w, r in zip(b.worlds, b.rngs, strict=True)],
        "StrutWorld.begin_tasks (batched)": lambda b: StrutWorld.begin_tasks(b),
    }
    warm = batch_of(2)
    for call in cases.values():
        call(warm)  # imports python-control and caches the MSD models
    print(f"{'call':36s} " + " ".join(f"{f'b={n}':>10s}" for n in (1, 10, 50, 250)))
    for name, call in cases.items():
        row = " ".join(f"{per_run(call, n):8.1f}us" for n in (1, 10, 50, 250))
        print(f"{name:36s} {row}")


if __name__ == "__main__":
    main()
