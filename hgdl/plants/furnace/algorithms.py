"""The four primitive algorithms of Case Study 1 (thesis section 7.1, Table 7.1) as batched
implementations (see :mod:`hgdl.protocol`).

=====  =============================  =========================================================
alg.   event                          outputs (SI) and the specification they serve
=====  =============================  =========================================================
a11    e1 estimate_energy_balance     ``qg_error_var`` W^2: var(Qg^ - Qg) < eps1
a21    e2 estimate_pollutant_levels   ``no_error_var`` (mol/mol)^2: var([NO]^ - [NO]) < eps2
a31    e3 max_thermal_efficiency      ``no_hat``, ``no_d`` (mol/mol): |[NO]^ - [NO]_d| < eps3
a41    e4 min_pollutant_levels        ``qg_hat``, ``qg_d`` (W): |Qg^ - Qg_d| < eps4
=====  =============================  =========================================================

The estimators' variances are over the task run's window of samples, against the simulated
truth.  The optimizers' outcomes are the plant's *measured* response after their set points are
applied: [NO]^ from the NO analyzer, Qg^ from the temperature soft sensor (the on-line check the
thesis describes: "from the specified Qgd and [NO]d, and the estimates").  NaN marks a solution
the optimizer could not certify; the set points are then left unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from hgdl.plants.furnace.estimators import MW, PPM
from hgdl.plants.furnace.model import FurnaceState, steady_state
from hgdl.plants.furnace.world import (
    FurnaceWorld,
    gather,
    measure_windows,
    scatter,
    settle,
    stacked,
    stacked_truth,
    window_regressors,
)
from hgdl.protocol import Batch, batched

if TYPE_CHECKING:  # the optimizers' module is imported when an optimizer first runs
    from hgdl.plants.furnace.optimizers import Solution


def _worlds(batch: Batch) -> list[FurnaceWorld]:
    worlds = list(batch.worlds)
    if not all(isinstance(w, FurnaceWorld) for w in worlds):
        from hgdl.errors import HgdlRuntimeError

        raise HgdlRuntimeError(
            "the furnace algorithms need the world model hgdl.plants.furnace:FurnaceWorld"
        )
    settle(worlds)  # the begun task runs' draws before this algorithm's
    return worlds


@batched
def estimate_energy_balance(batch: Batch) -> dict[str, np.ndarray]:
    """a11: on-line RLS of the energy-balance model (M1) from the crown, gas and glass
    temperature soft sensor of Qg; returns var over the window of (Qg^ - Qg), W^2."""
    worlds = _worlds(batch)
    measure_windows(worlds, batch.rngs)
    phi = window_regressors(worlds)["energy"]
    measured = np.concatenate([
        w.glass_radiation(w.measured().gas_temperature, w.measured().crown_temperature,
                          w.measured().glass_temperature) for w in worlds
    ])
    rls = gather(worlds, "energy")
    rls.run(phi, measured / MW)
    scatter(worlds, "energy", rls)
    estimate = np.einsum("bki,bi->bk", phi, rls.theta) * MW
    error = estimate - stacked_truth(worlds, "heat_to_glass")
    return {"qg_error_var": np.var(error, axis=1, ddof=1)}


@batched
def estimate_pollutant_levels(batch: Batch) -> dict[str, np.ndarray]:
    """a21: on-line RLS of the flame-length model (M2) from the vision system and of the NO
    model (M3) from flame length, oxygen and preheat against the NO analyzer; returns var over
    the window of ([NO]^ - [NO]), (mol/mol)^2."""
    worlds = _worlds(batch)
    measure_windows(worlds, batch.rngs)
    regs = window_regressors(worlds)
    flame = gather(worlds, "flame")
    flame.run(regs["flame"], np.log(np.maximum(stacked(worlds, "flame_length"), 0.1)))
    scatter(worlds, "flame", flame)
    analyzer = np.maximum(stacked(worlds, "nitric_oxide"), 1e-9)
    pollutant = gather(worlds, "pollutant")
    pollutant.run(regs["pollutant"], np.log(analyzer / PPM))
    scatter(worlds, "pollutant", pollutant)
    estimate = np.exp(np.einsum("bki,bi->bk", regs["pollutant"], pollutant.theta)) * PPM
    error = estimate - stacked_truth(worlds, "nitric_oxide")
    return {"no_error_var": np.var(error, axis=1, ddof=1)}


def _model_parameters(worlds: Sequence[FurnaceWorld], target: np.ndarray) -> np.ndarray:
    """NLP parameters (13, b): the worlds' current estimates, preheat at application, target."""
    return np.vstack([
        np.concatenate([w.energy.theta for w in worlds]).T,
        np.concatenate([w.pollutant.theta for w in worlds]).T,
        np.concatenate([w.flame.theta for w in worlds]).T,
        np.array([w.application_preheat for w in worlds])[None, :],
        target[None, :],
    ])


def _apply(
    worlds: Sequence[FurnaceWorld], rngs: Sequence[np.random.Generator], solution: Solution
) -> tuple[FurnaceState, dict[str, np.ndarray]]:
    """Move the certified set points to the plant; return its settled state and measurements.

    Five standard normals per run (flame offset, gas, crown and glass temperatures, analyzer),
    drawn whether or not the run's solution was certified, from the run's own generator.
    """
    for w, ok, v, lam in zip(worlds, solution.converged, solution.fuel_flow,
                             solution.excess_air, strict=True):
        if ok:
            w.fuel_flow, w.excess_air = float(v), float(lam)
    noise = np.stack([rng.standard_normal(5) for rng in rngs], axis=1)
    col = np.array
    t_sd = col([w.temperature_noise for w in worlds])
    state = steady_state(
        col([w.fuel_flow for w in worlds]),
        col([w.excess_air for w in worlds]),
        col([w.application_preheat for w in worlds]),
        col([w.nitrogen for w in worlds]),
        col([w.exchange for w in worlds]),
        col([w.flame_noise for w in worlds]) * noise[0],
        worlds[0].design,
    )
    for j, w in enumerate(worlds):  # the batch balance of the task run (batch.py)
        w.applied_heat = float(state.heat_to_glass[j])
    glass = worlds[0].design.glass_temperature + t_sd * noise[3]
    measured = {
        "heat_to_glass": worlds[0].glass_radiation(
            state.gas_temperature + t_sd * noise[1], state.crown_temperature + t_sd * noise[2],
            glass),
        "nitric_oxide": state.nitric_oxide * (1.0 + col([w.analyzer_noise for w in worlds])
                                              * noise[4]),
    }
    return state, measured


def _start(worlds: Sequence[FurnaceWorld]) -> np.ndarray:
    return np.array([[w.fuel_flow for w in worlds], [w.excess_air for w in worlds]])


@batched
def max_thermal_efficiency(batch: Batch, *, no_desired: float) -> dict[str, np.ndarray]:
    """a31: the NLP (O1) - maximize predicted thermal efficiency keeping predicted [NO] at
    ``no_desired`` (mole fraction) - applied to the plant; returns the measured [NO] and [NO]_d."""
    if not 0.0 < no_desired < 0.1:
        from hgdl.errors import HgdlRuntimeError

        raise HgdlRuntimeError(f"max_thermal_efficiency: no_desired={no_desired} is not a mole "
                               "fraction in (0, 0.1)")
    worlds = _worlds(batch)
    target = np.full(len(worlds), np.log(no_desired / PPM))
    from hgdl.plants.furnace.optimizers import solve

    solution = solve("max_efficiency", _model_parameters(worlds, target), _start(worlds))
    _, measured = _apply(worlds, batch.rngs, solution)
    no_hat = np.where(solution.converged, measured["nitric_oxide"], np.nan)
    return {"no_hat": no_hat, "no_d": np.full(len(worlds), no_desired)}


@batched
def min_pollutant_levels(batch: Batch) -> dict[str, np.ndarray]:
    """a41: the NLP (O2) - minimize predicted [NO] keeping predicted Qg at the task run's demand
    Qg_d - applied to the plant; returns the measured Qg^ and Qg_d (W)."""
    worlds = _worlds(batch)
    demand = np.array([w.demand for w in worlds])
    from hgdl.plants.furnace.optimizers import solve

    solution = solve("min_no", _model_parameters(worlds, demand / MW), _start(worlds))
    _, measured = _apply(worlds, batch.rngs, solution)
    qg_hat = np.where(solution.converged, measured["heat_to_glass"], np.nan)
    return {"qg_hat": qg_hat, "qg_d": demand}
