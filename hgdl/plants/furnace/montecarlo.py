"""Monte Carlo of the furnace case's primitive algorithms in their task context.

Runs the tasks ``e1 e2 e3`` / ``e1 e2 e4`` (each task run picks e3 or e4 with probability 1/2,
as the machine does before it has learned) on many sample functions, with the true fuel switching
from methane to methane + N2 at a given task run, and scores every algorithm's outputs with the
event specifications.  The estimators' state is thus exactly what it would be in a run.
Used by ``bench/calibrate_furnace.py`` and by the tests.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from hgdl.environment.protocol import Batch
from hgdl.plants.furnace.algorithms import (
    estimate_energy_balance,
    estimate_pollutant_levels,
    max_thermal_efficiency,
    min_pollutant_levels,
)
from hgdl.plants.furnace.world import FurnaceWorld

ALGORITHMS = ("a11", "a21", "a31", "a41")
STATES = ("methane", "methane_n2")


@dataclass(frozen=True)
class Tolerances:
    """The specifications' tolerances eps1..eps4 (SI) and [NO]_d, as in ``examples/furnace.hgd``.

    Attributes:
        qg_variance: eps1, W^2.  no_variance: eps2, (mol/mol)^2.
        no_error: eps3, mol/mol.  qg_error: eps4, W.  no_desired: [NO]_d, mol/mol.
    """

    qg_variance: float = 0.09e12
    no_variance: float = (250e-6) ** 2
    no_error: float = 75e-6
    qg_error: float = 0.14e6
    no_desired: float = 485e-6


@dataclass
class Tally:
    """The specification quantity of every trial, per (algorithm, true state).

    The quantity is what the event's specification compares with its tolerance: the window
    variance for a11 / a21, |[NO]^ - [NO]_d| for a31, |Qg^ - Qg_d| for a41 (NaN: invalid output).
    Keeping the quantities lets any tolerance be scored without rerunning the plant.
    """

    values: dict[tuple[str, str], list[np.ndarray]] = field(default_factory=dict)
    limits: dict[str, float] = field(default_factory=dict)

    def add(self, alg: str, state: str, value: np.ndarray) -> None:
        self.values.setdefault((alg, state), []).append(np.asarray(value, dtype=float))

    def quantities(self, alg: str, state: str) -> np.ndarray:
        """All trials' specification quantities, shape (n,)."""
        parts = self.values.get((alg, state), [])
        return np.concatenate(parts) if parts else np.zeros(0)

    def trials(self, alg: str, state: str) -> int:
        return int(self.quantities(alg, state).size)

    def invalid(self, alg: str, state: str) -> int:
        return int(np.sum(np.isnan(self.quantities(alg, state))))

    def reliability(self, alg: str, state: str, limit: float | None = None) -> float:
        """Fraction of trials meeting ``quantity < limit`` (NaN fails); default the tolerance."""
        q = self.quantities(alg, state)
        bound = self.limits[alg] if limit is None else limit
        return float(np.mean(np.nan_to_num(q, nan=np.inf) < bound)) if q.size else float("nan")


def plant_generator(seed: int, run: int) -> np.random.Generator:
    """Each sample function's own plant generator."""
    return np.random.default_rng([seed, run, 1])


def run_tasks(
    runs: int,
    tasks: int,
    switch: int,
    seed: int = 0,
    tolerances: Tolerances = Tolerances(),
    world: Mapping[str, float] | None = None,
    split: int | None = None,
) -> Tally:
    """Simulate ``runs`` sample functions x ``tasks`` task runs and tally every outcome.

    Args:
        runs, tasks: sample functions and task runs.  switch: first task run with methane + N2.
        seed: base seed.  tolerances: the specifications.  world: FurnaceWorld parameters.
        split: if given, call each algorithm on sub-batches of at most this many runs (the
            results must not change).
    """
    worlds = [FurnaceWorld(**(world or {})) for _ in range(runs)]
    plant = [plant_generator(seed, r) for r in range(runs)]
    choice = np.random.default_rng([seed, 2]).random((tasks, runs)) < 0.5  # True: e3
    tally = Tally(limits={"a11": tolerances.qg_variance, "a21": tolerances.no_variance,
                          "a31": tolerances.no_error, "a41": tolerances.qg_error})
    step = split or runs
    for it in range(tasks):
        state = STATES[1] if it >= switch else STATES[0]
        for w, g in zip(worlds, plant, strict=True):
            w.begin_task({"fuel": state}, g)
        everyone = np.arange(runs)
        for alg, fn, key in (
            ("a11", estimate_energy_balance, "qg_error_var"),
            ("a21", estimate_pollutant_levels, "no_error_var"),
        ):
            tally.add(alg, state, _call(fn, everyone, it, worlds, plant, state, step, {})[key])
        e3 = np.flatnonzero(choice[it])
        e4 = np.flatnonzero(~choice[it])
        if e3.size:
            out = _call(max_thermal_efficiency, e3, it, worlds, plant, state, step,
                        {"no_desired": tolerances.no_desired})
            tally.add("a31", state, np.abs(out["no_hat"] - out["no_d"]))
        if e4.size:
            out = _call(min_pollutant_levels, e4, it, worlds, plant, state, step, {})
            tally.add("a41", state, np.abs(out["qg_hat"] - out["qg_d"]))
    return tally


def _call(fn, runs, iteration, worlds, rngs, state, step, params):  # type: ignore[no-untyped-def]
    """Call a batched algorithm on ``runs`` in sub-batches of ``step``; concatenate outputs."""
    parts: list[dict[str, np.ndarray]] = []
    for start in range(0, runs.size, step):
        idx = runs[start : start + step]
        batch = Batch(idx, iteration, tuple(worlds[i] for i in idx),
                      tuple(rngs[i] for i in idx), tuple({"fuel": state} for _ in idx))
        parts.append({k: np.asarray(v, dtype=float) for k, v in fn(batch, **params).items()})
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
