"""On-line estimators of the furnace case: recursive least squares with forgetting, and the
regressors of the three local models the machine keeps (docs/furnace.md, (M1)-(M3)).

* (M1) energy-balance model (a11, Farmer & Bryant's scheme, thesis section 7.1.1)::

      Qg / 1 MW = theta . [1, P_f, P_a, P_f exp(-(lambda - 1) / delta_u)]     (P in MW)

  relating the heat to the glass to the fuel energy and the air's sensible heat, with the
  unburnt-fuel loss of low excess air; P_f and P_a are what the machine *believes* (pure methane).
* (M2) flame-length model (a21)::  ln(L_f / 1 m) = gamma . [1, ln(V_f / V_0), ln lambda]
* (M3) nitric-oxide model (a21), from flame features and oxygen::

      ln([NO] / 1 ppm) = beta . [1, ln x_O2, ln(L_f / 1 m), T_a / 1000 K]

Each regressor function takes ``lib`` (``numpy`` or ``casadi``) so the optimizers build their
NLPs from the very same expressions the estimators fit.
"""

from __future__ import annotations

from functools import lru_cache
from types import ModuleType
from typing import Any

import numpy as np

from hgdl.plants.furnace.model import (
    DESIGN,
    FurnaceDesign,
    believed_air_heat,
    believed_fuel_power,
    believed_oxygen,
    steady_state,
)
from hgdl.records import frozen, record

MW = 1e6
PPM = 1e-6


def energy_regressors(
    fuel_flow: Any, excess_air: Any, preheat: Any, lib: ModuleType = np,
    design: FurnaceDesign = DESIGN,
) -> list[Any]:
    """The regressors of (M1), in MW, for numpy arrays or CasADi symbols."""
    power = believed_fuel_power(fuel_flow) / MW
    return [
        1.0 + 0.0 * power,
        power,
        believed_air_heat(fuel_flow, excess_air, preheat, design) / MW,
        power * lib.exp(-(excess_air - 1.0) / design.unburnt_scale),
    ]


def flame_regressors(
    fuel_flow: Any, excess_air: Any, lib: ModuleType = np, design: FurnaceDesign = DESIGN
) -> list[Any]:
    """The regressors of (M2)."""
    ln_v = lib.log(fuel_flow / design.fuel_flow_ref)
    return [1.0 + 0.0 * ln_v, ln_v, lib.log(excess_air)]


def no_regressors(oxygen: Any, length: Any, preheat: Any, lib: ModuleType = np) -> list[Any]:
    """The regressors of (M3): dry O2 mole fraction, flame length (m), air preheat (K)."""
    ln_o2 = lib.log(oxygen)
    return [1.0 + 0.0 * ln_o2, ln_o2, lib.log(length), preheat / 1000.0]


def predicted_log_no(
    beta: Any, gamma: Any, fuel_flow: Any, excess_air: Any, preheat: Any,
    lib: ModuleType = np, design: FurnaceDesign = DESIGN,
) -> Any:
    """ln([NO]/1 ppm) the machine predicts at set points (V_f, lambda): (M3) after (M2) and (F4).

    ``beta`` (4,) and ``gamma`` (3,) index along the first axis (numpy: shape (4, ...)).
    """
    chi = flame_regressors(fuel_flow, excess_air, lib, design)
    ln_length = sum(gamma[j] * chi[j] for j in range(3))
    psi = no_regressors(believed_oxygen(excess_air), lib.exp(ln_length), preheat, lib)
    return sum(beta[j] * psi[j] for j in range(4))


def predicted_heat(
    theta: Any, fuel_flow: Any, excess_air: Any, preheat: Any,
    lib: ModuleType = np, design: FurnaceDesign = DESIGN,
) -> Any:
    """Qg / 1 MW the machine predicts by (M1)."""
    phi = energy_regressors(fuel_flow, excess_air, preheat, lib, design)
    return sum(theta[j] * phi[j] for j in range(4))


@record
class RecursiveLeastSquares:
    """Recursive least squares with exponential forgetting, vectorized over b runs.

    theta(k) = theta(k-1) + K (y - phi' theta(k-1)),  K = P phi / (mu + phi' P phi),
    P(k) = (P - K phi' P) / mu  (Ljung, *System Identification*, 2nd ed., eq. 11.63), with the
    division by mu skipped while trace(P) exceeds ``trace_limit`` (anti-windup under poor
    excitation).

    Attributes:
        theta: parameter estimates, shape (b, n).
        covariance: P, shape (b, n, n).
        forgetting: mu in (0, 1].
        trace_limit: bound on trace(P).
    """

    theta: np.ndarray
    covariance: np.ndarray
    forgetting: float = 0.97
    trace_limit: float = 1e3

    def update(self, phi: np.ndarray, y: np.ndarray) -> None:
        """One sample per run: ``phi`` (b, n), ``y`` (b,)."""
        p_phi = np.einsum("bij,bj->bi", self.covariance, phi)
        gain = p_phi / (self.forgetting + np.einsum("bi,bi->b", phi, p_phi))[:, None]
        error = y - np.einsum("bi,bi->b", phi, self.theta)
        self.theta = self.theta + gain * error[:, None]
        cov = self.covariance - gain[:, :, None] * p_phi[:, None, :]
        cov = 0.5 * (cov + np.transpose(cov, (0, 2, 1)))
        trace = np.trace(cov, axis1=1, axis2=2)
        scale = np.where(trace < self.trace_limit, 1.0 / self.forgetting, 1.0)
        self.covariance = cov * scale[:, None, None]

    def run(self, phi: np.ndarray, y: np.ndarray) -> None:
        """A window of samples: ``phi`` (b, N, n), ``y`` (b, N), in order."""
        for k in range(phi.shape[1]):
            self.update(phi[:, k, :], y[:, k])


@frozen
class DesignModels:
    """Initial estimates of (M1)-(M3): least squares on noise-free *methane* design data."""

    theta: np.ndarray  #: (4,)
    gamma: np.ndarray  #: (3,)
    beta: np.ndarray  #: (4,)


@lru_cache(maxsize=8)
def design_models(preheat_low: float, preheat_high: float,
                  design: FurnaceDesign = DESIGN) -> DesignModels:
    """Fit (M1)-(M3) on a grid over the valid set points and preheats, pure methane, no noise.

    This is the commissioning model the estimators start from: they were "tuned on methane".
    """
    grid = np.meshgrid(
        np.linspace(design.fuel_flow_min, design.fuel_flow_max, 7),
        np.linspace(design.excess_air_min, design.excess_air_max, 7),
        np.linspace(preheat_low, preheat_high, 5),
        indexing="ij",
    )
    v, lam, ta = (g.ravel() for g in grid)
    s = steady_state(v, lam, ta, design=design)
    phi = np.stack(energy_regressors(v, lam, ta, np, design), axis=1)
    theta = np.linalg.lstsq(phi, s.heat_to_glass / MW, rcond=None)[0]
    chi = np.stack(flame_regressors(v, lam, np, design), axis=1)
    gamma = np.linalg.lstsq(chi, np.log(s.flame_length), rcond=None)[0]
    psi = np.stack(no_regressors(s.oxygen, s.flame_length, ta), axis=1)
    beta = np.linalg.lstsq(psi, np.log(s.nitric_oxide / PPM), rcond=None)[0]
    return DesignModels(theta, gamma, beta)
