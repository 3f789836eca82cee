"""When a furnace world's task-run draws are made (:meth:`FurnaceWorld.begin_tasks
<hgdl.plants.furnace.world.FurnaceWorld.begin_tasks>`).

A task run's regenerator phase, heat demand and batch-blanket factor are drawn from the run's
generator when the plant first needs them, with the values and in the order of drawing them at
``begin_task``.  Whatever draws from a run's generator on a furnace world calls :func:`settle`
first (the furnace's algorithms and ``measure_windows`` do), so the draws keep the order of the
task runs: the begun task runs', then its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def settle(worlds: Sequence[Any]) -> None:
    """Make the draws of the task runs the worlds have begun (worlds that are not furnace
    worlds, or owe none, are left as they are)."""
    todo = [w for w in worlds if getattr(w, "_undrawn", 0)]
    if not todo:
        return
    log_kappa = [w._draw() for w in todo]
    for w, exchange in zip(todo, np.exp(np.array(log_kappa)).tolist(), strict=True):
        w._exchange = exchange
