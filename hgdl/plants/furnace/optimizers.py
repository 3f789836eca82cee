"""The two on-line optimizers of the furnace case as CasADi NLPs (thesis section 7.1.1).

* (O1) ``max_thermal_efficiency`` (a31, Farmer & Bryant's scheme): choose the fuel flow and the
  excess air that maximize the thermal efficiency predicted by the energy-balance model (M1),
  keeping the [NO] predicted by (M2)-(M3) at the desired level [NO]_d.
* (O2) ``min_pollutant_levels`` (a41, the thesis's alternative): choose the excess air (and the
  fuel flow it needs) that minimize the predicted [NO], keeping the heat to the glass predicted by
  (M1) at the demand Qg_d.

Decision variables x = (V_f / V_0, lambda) within the model's valid range; one equality
constraint h(x) = target.  When the target cannot be reached inside the valid range (or the
solve is not certified), a second NLP (ipopt) finds the *nearest reachable* set points,
min (h(x) - target)^2 over the same box; they are applied, and the specification then fails on
the plant - the physical outcome of an unreachable demand.

Solvers: ``sqpmethod`` with the ``qrqp`` QP solver and an exact Hessian (eigenvalue clipping),
built once per process.  Each run's problem is solved on its own (about 0.1 ms a solve), so the
results do not depend on the batch; a ``map``-ped solver would be faster still, but one failing
run fails the whole mapped call.  Every solution is verified independently of the solver's status
- first-order optimality from the returned multipliers, constraint residual, bounds - and a run
whose solution fails every check gets NaN.  CasADi is imported only inside these functions.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from hgdl.plants.furnace.estimators import predicted_heat, predicted_log_no
from hgdl.plants.furnace.model import DESIGN, believed_air_heat, believed_fuel_power

#: Scale of the efficiency objective (efficiency differences are of order 1e-2).
EFFICIENCY_SCALE = 10.0
#: Tolerances of the post-solve checks (scaled units: ln-ppm for O1's h, MW for O2's h).
STATIONARITY_TOL = 1e-5
FEASIBILITY_TOL = 1e-6
#: Number of parameters: theta (4), beta (4), gamma (3), preheat, target.
N_PARAMETERS = 13

PROBLEMS = ("max_efficiency", "min_no")


@dataclass(frozen=True)
class Solution:
    """Optimizer results for a batch; arrays (b,).

    Attributes:
        fuel_flow: V_f, m^3/s.  excess_air: lambda.  (NaN where nothing was certified.)
        residual: h(x) - target at the solution (ln-ppm for O1, MW for O2).
        reached: True where the constrained NLP was solved (target reachable).
        converged: True where either NLP's solution passed its optimality check.
    """

    fuel_flow: np.ndarray
    excess_air: np.ndarray
    residual: np.ndarray
    reached: np.ndarray
    converged: np.ndarray


def _expressions(problem: str) -> tuple[Any, Any, Any, Any]:
    """Symbols x (2), p (13), the objective f and the constraint residual h(x) - target."""
    import casadi as ca

    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", N_PARAMETERS)
    theta, beta, gamma = p[0:4], p[4:8], p[8:11]
    preheat, target = p[11], p[12]
    # Outside the valid range the expressions are clamped so they stay defined while a solver's
    # trial step strays there; inside it (where every solution must lie) they are unchanged.
    flow = ca.fmax(x[0], 0.5 * DESIGN.fuel_flow_min / DESIGN.fuel_flow_ref) * DESIGN.fuel_flow_ref
    lam = ca.fmax(x[1], 1.0 + 0.5 * (DESIGN.excess_air_min - 1.0))
    if problem == "max_efficiency":
        heat = predicted_heat(theta, flow, lam, preheat, ca)
        energy = (believed_fuel_power(flow) + believed_air_heat(flow, lam, preheat)) / 1e6
        f = -EFFICIENCY_SCALE * heat / energy
        h = predicted_log_no(beta, gamma, flow, lam, preheat, ca) - target
    elif problem == "min_no":
        f = predicted_log_no(beta, gamma, flow, lam, preheat, ca)
        h = predicted_heat(theta, flow, lam, preheat, ca) - target
    else:
        raise ValueError(f"unknown furnace optimization problem '{problem}'")
    return x, p, f, h


_OPTIONS: dict[str, Any] = {
    "qpsol": "qrqp",
    "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
    "hessian_approximation": "exact",
    "convexify_strategy": "eigen-clip",
    "max_iter": 40,
    "print_time": False,
    "print_iteration": False,
    "print_header": False,
    "print_status": False,
    "error_on_fail": False,
    "show_eval_warnings": False,
}


@cache
def solver(problem: str) -> Any:
    """The constrained NLP (O1) or (O2) of one run: min f s.t. h = 0, box (built once)."""
    import casadi as ca

    x, p, f, h = _expressions(problem)
    return ca.nlpsol(f"furnace_{problem}", "sqpmethod", {"x": x, "p": p, "f": f, "g": h},
                     _OPTIONS)


@cache
def nearest(problem: str, method: str = "sqpmethod") -> Any:
    """The fallback NLP of one run: min h^2 over the box (nearest reachable set points).

    ``sqpmethod`` first; ``ipopt`` (an interior-point method, slower per solve but keeping every
    iterate inside the box) if that is not certified.
    """
    import casadi as ca

    x, p, _, h = _expressions(problem)
    options: dict[str, Any] = _OPTIONS if method == "sqpmethod" else {
        "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-10, "ipopt.max_iter": 200,
        "print_time": False, "error_on_fail": False, "show_eval_warnings": False}
    return ca.nlpsol(f"furnace_{problem}_nearest_{method}", method,
                     {"x": x, "p": p, "f": h**2}, options)


@cache
def optimality(problem: str) -> Any:
    """CasADi function (x, p) -> [grad f (2), grad h (2), h, grad h^2 (2)] (one vector, 7)."""
    import casadi as ca

    x, p, f, h = _expressions(problem)
    return ca.Function(f"furnace_{problem}_kkt", [x, p], [ca.vertcat(
        ca.gradient(f, x), ca.gradient(h, x), h, ca.gradient(h**2, x))])


def _derivatives(problem: str, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """grad f (0:2), grad h (2:4), h (4), grad h^2 (5:7) at x, as a numpy vector (7,)."""
    return optimality(problem)(x, p).full().ravel()


def bounds() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of x (2,): the model's valid range."""
    d = DESIGN
    return (np.array([d.fuel_flow_min / d.fuel_flow_ref, d.excess_air_min]),
            np.array([d.fuel_flow_max / d.fuel_flow_ref, d.excess_air_max]))


def _certified_constrained(x: np.ndarray, lam_g: float, lam_x: np.ndarray, d: np.ndarray) -> bool:
    """First-order (KKT) check of min f s.t. h = 0, lb <= x <= ub, with CasADi's multipliers.

    ``d`` is :func:`_derivatives` at x.
    """
    lower, upper = bounds()
    stationarity = d[0:2] + lam_g * d[2:4] + lam_x
    at_lower = x <= lower + 1e-9
    at_upper = x >= upper - 1e-9
    signs_ok = np.all(np.where(at_lower, lam_x <= 1e-8, True) & np.where(at_upper, lam_x >= -1e-8,
                      True) & np.where(~(at_lower | at_upper), np.abs(lam_x) <= 1e-8, True))
    return bool(np.max(np.abs(stationarity)) < STATIONARITY_TOL and abs(d[4]) < FEASIBILITY_TOL
                and signs_ok)


def _certified_nearest(x: np.ndarray, d: np.ndarray) -> bool:
    """Projected-gradient check of min h^2 over the box (``d``: :func:`_derivatives` at x)."""
    lower, upper = bounds()
    projected = x - np.clip(x - d[5:7], lower, upper)
    return bool(np.max(np.abs(projected)) < STATIONARITY_TOL)


def solve(problem: str, parameters: np.ndarray, start: np.ndarray) -> Solution:
    """Solve each run's NLP on its own.

    Args:
        problem: ``"max_efficiency"`` (O1) or ``"min_no"`` (O2).
        parameters: (13, b): theta, beta, gamma, preheat (K), target (ln([NO]_d/1 ppm) for O1,
            Qg_d in MW for O2).
        start: (2, b) initial fuel flow (m^3/s) and excess air, e.g. the current set points.

    Returns:
        The :class:`Solution`.  Runs whose parameters are not finite, or whose solutions fail
        every check, are NaN (never an exception).
    """
    size = parameters.shape[1]
    out = {k: np.full(size, np.nan) for k in ("v", "lam", "res")}
    reached = np.zeros(size, dtype=bool)
    converged = np.zeros(size, dtype=bool)
    lower, upper = bounds()
    corners, corner_h = _corner_residuals(problem, parameters)
    for j in range(size):
        p = parameters[:, j]
        x0 = np.array([start[0, j] / DESIGN.fuel_flow_ref, start[1, j]])
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(x0))):
            continue
        x0 = np.clip(x0, lower, upper)
        xs, d = None, None
        if np.min(corner_h[:, j]) <= 0.0 <= np.max(corner_h[:, j]):  # target reachable
            x = _run(solver(problem), x0, p, lower, upper, constrained=True)
            if x is not None:
                d = _derivatives(problem, x[0], p)
                if _certified_constrained(x[0], x[1], x[2], d):
                    reached[j] = True
                    xs = x[0]
        if xs is None:  # nearest reachable set points, from the best corner
            best = corners[:, int(np.argmin(np.abs(corner_h[:, j])))]
            for method in ("sqpmethod", "ipopt"):
                y = _run(nearest(problem, method), best, p, lower, upper, constrained=False)
                if y is not None:
                    d = _derivatives(problem, y[0], p)
                    if _certified_nearest(y[0], d):
                        xs = y[0]
                        break
        if xs is None or d is None:
            continue
        converged[j] = True
        out["v"][j] = xs[0] * DESIGN.fuel_flow_ref
        out["lam"][j] = xs[1]
        out["res"][j] = d[4]
    return Solution(out["v"], out["lam"], out["res"], reached, converged)


def _corner_residuals(problem: str, parameters: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """h at the four corners of the box for every run: corners (2, 4), h (4, b), numpy.

    The models are monotone in each set point over the valid range, so the target is reachable
    when h changes sign over the corners; otherwise the constrained NLP is skipped.
    """
    lower, upper = bounds()
    corners = np.array([[lower[0], lower[0], upper[0], upper[0]],
                        [lower[1], upper[1], lower[1], upper[1]]])
    theta, beta, gamma = parameters[0:4], parameters[4:8], parameters[8:11]
    preheat, target = parameters[11], parameters[12]
    flow = corners[0][:, None] * DESIGN.fuel_flow_ref
    lam = corners[1][:, None]
    with np.errstate(all="ignore"):
        if problem == "max_efficiency":
            h = predicted_log_no(beta[:, None], gamma[:, None], flow, lam, preheat) - target
        else:
            h = predicted_heat(theta[:, None], flow, lam, preheat) - target
    return corners, np.where(np.isfinite(h), h, 0.0)


def _run(nlp: Any, x0: np.ndarray, p: np.ndarray, lower: np.ndarray, upper: np.ndarray,
         constrained: bool) -> tuple[np.ndarray, float, np.ndarray] | None:
    """Call one solver; (x, lam_g, lam_x), or None on an evaluation error or a non-finite x."""
    try:
        if constrained:
            r = nlp(x0=x0, p=p, lbx=lower, ubx=upper, lbg=0.0, ubg=0.0)
        else:
            r = nlp(x0=x0, p=p, lbx=lower, ubx=upper)
    except RuntimeError:
        return None
    x = r["x"].full().ravel()
    if not np.all(np.isfinite(x)) or np.any(x < lower - 1e-6) or np.any(x > upper + 1e-6):
        return None  # outside the model's valid range (beyond the solvers' bound relaxation)
    x = np.clip(x, lower, upper)
    lam_g = float(r["lam_g"].full().ravel()[0]) if constrained else 0.0
    return x, lam_g, r["lam_x"].full().ravel()
