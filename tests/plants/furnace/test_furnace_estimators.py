"""Recursive least squares and the machine's local models (hgdl.plants.furnace.estimators)."""

from __future__ import annotations

import numpy as np
import pytest

from hgdl.plants.furnace.estimators import (
    MW,
    PPM,
    RecursiveLeastSquares,
    design_models,
    energy_regressors,
    no_regressors,
)
from hgdl.plants.furnace.model import steady_state


@pytest.mark.parametrize("forgetting", [1.0, 0.97])
def test_rls_converges_to_true_parameters_on_noise_free_data(forgetting: float) -> None:
    rng = np.random.default_rng(0)
    b, n, samples = 6, 4, 200
    truth = rng.normal(size=(b, n))
    phi = rng.normal(size=(b, samples, n))
    y = np.einsum("bkn,bn->bk", phi, truth)
    # A diffuse prior (P(0) = 1e8 I): its weight in the estimate decays like 1 / (P(0) k).
    rls = RecursiveLeastSquares(np.zeros((b, n)), 1e8 * np.tile(np.eye(n), (b, 1, 1)), forgetting,
                                trace_limit=1e12)
    rls.run(phi, y)
    np.testing.assert_allclose(rls.theta, truth, atol=1e-6)


def test_rls_runs_are_independent_of_batching() -> None:
    rng = np.random.default_rng(1)
    phi = rng.normal(size=(4, 30, 3))
    y = rng.normal(size=(4, 30))
    whole = RecursiveLeastSquares(np.zeros((4, 3)), np.tile(np.eye(3), (4, 1, 1)))
    whole.run(phi, y)
    for i in range(4):
        one = RecursiveLeastSquares(np.zeros((1, 3)), np.eye(3)[None])
        one.run(phi[i : i + 1], y[i : i + 1])
        np.testing.assert_array_equal(one.theta[0], whole.theta[i])


def test_design_models_fit_methane_closely() -> None:
    m = design_models(1250.0, 1450.0)
    rng = np.random.default_rng(2)
    v = rng.uniform(0.16, 0.28, 500)
    lam = rng.uniform(1.02, 1.10, 500)
    ta = rng.uniform(1250.0, 1450.0, 500)
    s = steady_state(v, lam, ta)
    heat = np.stack(energy_regressors(v, lam, ta), axis=1) @ m.theta * MW
    assert np.sqrt(np.mean((heat / s.heat_to_glass - 1) ** 2)) < 0.02
    log_no = np.stack(no_regressors(s.oxygen, s.flame_length, ta), axis=1) @ m.beta
    assert np.sqrt(np.mean((log_no - np.log(s.nitric_oxide / PPM)) ** 2)) < 0.1
