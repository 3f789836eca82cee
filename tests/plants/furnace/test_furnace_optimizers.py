"""The CasADi optimizers (O1), (O2): known optima, first-order conditions, unreachable targets,
invalid input -> NaN without exceptions."""

from __future__ import annotations

import numpy as np
import pytest

from hgdl.plants.furnace import optimizers as opt
from hgdl.plants.furnace.estimators import design_models, predicted_heat, predicted_log_no
from hgdl.plants.furnace.model import DESIGN, METHANE_LHV, MOLAR_VOLUME, believed_oxygen

PREHEAT = 1350.0
START = np.array([[0.2], [1.05]])


def parameters(theta: np.ndarray, target: float) -> np.ndarray:
    m = design_models(1250.0, 1450.0)
    return np.concatenate([theta, m.beta, m.gamma, [PREHEAT, target]])[:, None]


def test_min_no_known_optimum() -> None:
    # Qg depends on the fuel only, so the constraint fixes V_f; [NO] grows with excess air at any
    # fixed V_f under the design models, so lambda* is the lowest valid excess air.
    theta = np.array([0.3, 0.45, 0.0, 0.0])
    demand = 3.9  # MW
    power = (demand - theta[0]) / theta[1] * 1e6  # W
    flow = power / (METHANE_LHV / MOLAR_VOLUME)
    s = opt.solve("min_no", parameters(theta, demand), START)
    assert s.reached[0] and s.converged[0]
    assert s.fuel_flow[0] == pytest.approx(flow, rel=1e-7)
    assert s.excess_air[0] == pytest.approx(DESIGN.excess_air_min, abs=1e-8)
    assert abs(s.residual[0]) < 1e-6
    heat = predicted_heat(theta, s.fuel_flow[0], s.excess_air[0], PREHEAT)
    assert heat == pytest.approx(demand, abs=1e-6)


def test_max_efficiency_known_optimum() -> None:
    # Qg proportional to the fuel power: the efficiency falls with excess air and does not depend
    # on V_f, so lambda* is the lowest valid excess air and V_f solves ln[NO] = target there.
    m = design_models(1250.0, 1450.0)
    theta = np.array([0.0, 0.5, 0.0, 0.0])
    lam = DESIGN.excess_air_min
    flow_expected = 0.23
    target = float(predicted_log_no(m.beta, m.gamma, flow_expected, lam, PREHEAT))
    s = opt.solve("max_efficiency", parameters(theta, target), START)
    assert s.reached[0] and s.converged[0]
    assert s.excess_air[0] == pytest.approx(lam, abs=1e-8)
    assert s.fuel_flow[0] == pytest.approx(flow_expected, rel=1e-6)
    # the same V_f in closed form from (M2)-(M3)
    b, g = m.beta, m.gamma
    ln_length = (target - b[0] - b[1] * np.log(believed_oxygen(lam)) - b[3] * PREHEAT / 1e3) / b[2]
    ln_v = (ln_length - g[0] - g[2] * np.log(lam)) / g[1]
    assert s.fuel_flow[0] == pytest.approx(DESIGN.fuel_flow_ref * np.exp(ln_v), rel=1e-6)


def test_first_order_check_rejects_a_non_optimal_point() -> None:
    theta = np.array([0.3, 0.45, 0.0, 0.0])
    p = parameters(theta, 3.9)[:, 0]
    s = opt.solve("min_no", p[:, None], START)
    x = np.array([s.fuel_flow[0] / DESIGN.fuel_flow_ref, s.excess_air[0]])
    d = opt._derivatives("min_no", x, p)
    lam_g = -d[0] / d[2]  # multiplier from the interior (fuel) component of stationarity
    lam_x = np.array([0.0, -(d[1] + lam_g * d[3])])
    assert opt._certified_constrained(x, lam_g, lam_x, d)
    moved = x + np.array([0.0, 0.01])  # off the bound: the bound multiplier must vanish
    assert not opt._certified_constrained(moved, lam_g, lam_x, opt._derivatives("min_no", moved, p))


def test_unreachable_demand_gives_the_nearest_reachable_set_points() -> None:
    m = design_models(1250.0, 1450.0)
    s = opt.solve("min_no", parameters(m.theta, 100.0), START)  # 100 MW: far beyond capacity
    assert s.converged[0] and not s.reached[0]
    lower, upper = opt.bounds()
    assert s.fuel_flow[0] == pytest.approx(upper[0] * DESIGN.fuel_flow_ref)
    # (M1) of the design grows with excess air: the nearest point is the top corner.
    assert s.excess_air[0] == pytest.approx(upper[1])
    assert s.residual[0] < 0


@pytest.mark.parametrize("problem", opt.PROBLEMS)
def test_invalid_parameters_give_nan_without_exceptions(problem: str) -> None:
    m = design_models(1250.0, 1450.0)
    good = parameters(m.theta, 3.9 if problem == "min_no" else np.log(480.0))
    bad = good.copy()
    bad[1, 0] = np.nan
    both = np.hstack([bad, good, good * np.inf])
    s = opt.solve(problem, both, np.tile(START, (1, 3)))
    assert np.isnan(s.fuel_flow[[0, 2]]).all() and np.isnan(s.excess_air[[0, 2]]).all()
    assert not s.converged[0] and not s.converged[2]
    assert s.converged[1] and np.isfinite(s.fuel_flow[1])


def test_solutions_do_not_depend_on_the_batch() -> None:
    m = design_models(1250.0, 1450.0)
    rng = np.random.default_rng(4)
    targets = rng.uniform(np.log(250.0), np.log(900.0), 7)
    params = np.hstack([parameters(m.theta, t) for t in targets])
    params[11] = rng.uniform(1250.0, 1450.0, 7)
    starts = np.vstack([rng.uniform(0.17, 0.27, 7), rng.uniform(1.03, 1.07, 7)])
    whole = opt.solve("max_efficiency", params, starts)
    for j in range(7):
        one = opt.solve("max_efficiency", params[:, j : j + 1], starts[:, j : j + 1])
        assert one.fuel_flow[0] == whole.fuel_flow[j]
        assert one.excess_air[0] == whole.excess_air[j]
