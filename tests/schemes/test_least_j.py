"""The probability that an action has the least sampled J (hgdl/schemes/least_j.py), against
adaptive quadrature of the exact integral ``P(k) = integral f_k(x) prod_{j != k} F_j(x + C_j -
C_k) dx`` (scipy.integrate.quad, whose own error estimate is added to every tolerance).

The exact two-action sum must agree to 1e-10.  The logit-normal quadrature is held to the error
bound derived in docs/schemes.md ("Error bound of the quadrature"), computed for each case:

* X^_k, the distribution the nodes are quantiles of (``sigma(mean + sd CF+(t))``, t standard
  normal), and F^_j, the approximate CDF the other actions enter by, differ from the Beta
  distributions by the Kolmogorov distances ``dX_k = sup |P(X^_k <= x) - F_k(x)|`` and ``dF_j =
  sup |F^_j - F_j|``, computed here on a dense grid with the bracket that monotonicity gives
  between grid points (so they are upper bounds, not samples);
* the raw value ``p_k = sum_i w_i g^_k(x^_k(t_i))`` (``g^_k = prod_{j != k} F^_j(. + C_j - C_k)``)
  is off from P(k) by at most ``beta_k = e_k + sum_{j != k} dF_j + dX_k``: ``|prod u - prod v| <=
  sum |u - v|`` for factors in [0, 1], and ``|E_P g - E_Q g| <= d_K(P, Q)`` for g nondecreasing
  with values in [0, 1] (``E g = integral_0^1 P(g(X) > s) ds``, ``{g > s}`` a half-line);
  e_k, the Gauss-Hermite error on the model's own (smooth) integrand, is measured by adaptive
  quadrature of that integrand;
* two actions: the narrower one's ``p_n`` is reported, the other gets ``1 - p_n``: both are within
  ``beta_n``; three or more: ``p_k / T``, T the sum, is within ``(beta_k + min(1, p_k + beta_k)
  B) / T`` with ``B = sum beta``.

The test also checks that the library's output is ``p / T`` (or ``p_n, 1 - p_n``) of the raw
values recomputed here, so the bound is asserted of what hgdl reports.  Cases: posteriors with
a, b >= 1 (the bottom stage's Beta(1 + R m, 1 + (1 - R) m)) and moment-matched posteriors with
parameters below 1 (the top stage under indirect reinforcement), drawn with fixed seeds.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial.hermite_e import hermegauss
from scipy import integrate, stats
from scipy.special import betainc, ndtr

from hgdl.schemes.least_j import (
    NODES,
    approximate_cdf,
    cumulants,
    least_j_probabilities,
    quantile_logits,
)

T_NODES, W_NODES = hermegauss(NODES)
W_NODES = W_NODES / W_NODES.sum()


def exact(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    """P(k) by adaptive quadrature, and the sum of quad's own error estimates."""
    out, err = [], 0.0
    for k in range(len(a)):
        def integrand(x: float, k: int = k) -> float:
            v = stats.beta.pdf(x, a[k], b[k])
            for j in range(len(a)):
                if j != k:
                    v *= betainc(a[j], b[j], min(max(x + c[j] - c[k], 0.0), 1.0))
            return float(v)
        lo, hi = stats.beta.ppf([1e-12, 1 - 1e-12], a[k], b[k])
        value, e = integrate.quad(integrand, lo, hi, limit=200, epsabs=1e-12)
        out.append(value)
        err += e + 2e-12  # the truncated tails
    return np.array(out), err


def cases(small: bool, count: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        k = int(rng.integers(2, 4))
        m = rng.uniform(0, rng.choice([2.0, 10.0, 50.0, 300.0]), k)
        r = rng.uniform(0.4, 1.0, k)
        a, b = 1 + r * m, 1 + (1 - r) * m
        if small:
            a, b = a * 0.4, b * 0.4
        c = rng.choice([0.0, 0.02, 0.1], k) if rng.uniform() < 0.5 else np.zeros(k)
        out.append((a, b, c))
    return out


# ----------------------------------------------------------------------------- the bound
def moments(a: float, b: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return cumulants(np.array([a]), np.array([b]))


def kolmogorov_bracket(lower_x: np.ndarray, cdf_hat: np.ndarray, cdf: np.ndarray) -> float:
    """sup_x |F^(x) - F(x)| for two nondecreasing CDFs known at increasing points: on each
    interval between points the difference is bracketed by the endpoint values."""
    inner = np.maximum(cdf_hat[1:] - cdf[:-1], cdf[1:] - cdf_hat[:-1]).max()
    tails = max(cdf_hat[0], cdf[0], 1 - cdf_hat[-1], 1 - cdf[-1])
    return float(max(inner, tails, np.abs(cdf_hat - cdf).max()))


def distance_of_cdf(a: float, b: float) -> float:
    """dF: sup |F^ - F| of the approximate CDF the other actions enter by."""
    mean, sd, skew = moments(a, b)
    y = mean + sd * np.linspace(-60.0, 60.0, 40001)  # logits, 0.003 standard deviations apart
    x = 1.0 / (1.0 + np.exp(-y))
    f_hat = approximate_cdf(x, y, np.ones(1, bool), mean, sd, skew)
    return kolmogorov_bracket(y, f_hat, betainc(a, b, x))


def distance_of_nodes(a: float, b: float) -> float:
    """dX: sup |P(X^ <= x) - F(x)| of the distribution the nodes are quantiles of (its CDF at
    x^(t) is Phi(t): x^ increases with t)."""
    mean, sd, skew = moments(a, b)
    t = np.linspace(-12.0, 12.0, 40001)
    y = quantile_logits(mean, sd, skew, t)[0]
    return kolmogorov_bracket(y, ndtr(t), betainc(a, b, 1.0 / (1.0 + np.exp(-y))))


def model_integrand(k: int, t: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
                    ) -> np.ndarray:
    """g^_k(x^_k(t)): the approximate CDFs of the others at action k's approximate quantile."""
    mean, sd, skew = cumulants(a, b)
    even = np.full(1, bool(np.all(c == c[0])))
    y = quantile_logits(mean[k:k + 1], sd[k:k + 1], skew[k:k + 1], np.atleast_1d(t))[0]
    v = np.ones_like(y)
    for j in range(len(a)):
        if j != k:
            level = 1.0 / (1.0 + np.exp(-y)) + c[j] - c[k]
            v = v * approximate_cdf(level, y, even, mean[j], sd[j], skew[j])
    return v


def raw_and_beta(k: int, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[float, float]:
    """p_k (the Gauss-Hermite sum of the model) and beta_k = e_k + sum dF_j + dX_k."""
    raw = float((model_integrand(k, T_NODES, a, b, c) * W_NODES).sum())
    reference, err = integrate.quad(
        lambda t: float(model_integrand(k, np.array([t]), a, b, c)[0] * stats.norm.pdf(t)),
        -12, 12, limit=400, epsabs=1e-12, points=[0.0])
    e_k = abs(raw - reference) + err + 1e-12
    d = sum(distance_of_cdf(a[j], b[j]) for j in range(len(a)) if j != k)
    return raw, e_k + d + distance_of_nodes(a[k], b[k])


def derived_bound(a: np.ndarray, b: np.ndarray, c: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The bound of the module docstring for each action; also checks that ``p`` (hgdl's
    output) is what the bound is about."""
    if len(a) == 2:
        s = a + b
        n = int(np.argmin(a * b / (s * s * (s + 1))))
        raw, beta = raw_and_beta(n, a, b, c)
        assert p[n] == pytest.approx(min(max(raw, 0.0), 1.0), abs=1e-12)
        return np.full(2, beta)
    raws, betas = zip(*(raw_and_beta(k, a, b, c) for k in range(len(a))), strict=True)
    raw, beta = np.array(raws), np.array(betas)
    total = raw.sum()
    assert np.allclose(p, raw / total, rtol=0, atol=1e-12)
    return (beta + np.minimum(1.0, raw + beta) * beta.sum()) / total  # type: ignore[no-any-return]


# ----------------------------------------------------------------------------- tests
def test_two_integer_posteriors_of_equal_cost_are_exact() -> None:
    for (a1, b1), (a2, b2) in [((1, 1), (1, 1)), ((3, 2), (5, 4)), ((91, 11), (81, 21)),
                               ((2, 40), (1, 1)), ((900, 101), (790, 212))]:
        a, b = np.array([a1, a2], float), np.array([b1, b2], float)
        p = least_j_probabilities(a, b, np.zeros(2), np.ones(2, bool))
        reference, err = exact(a, b, np.zeros(2))
        assert np.abs(p - reference).max() < 1e-10 + err, (a, b, p)
        assert p.sum() == pytest.approx(1, abs=1e-12)


@pytest.mark.parametrize("small", [False, True])
def test_logit_normal_quadrature_within_its_derived_bound(small: bool) -> None:
    for a, b, c in cases(small, 25, 12 + small):
        p = least_j_probabilities(a, b, c, np.ones(len(a), bool))
        reference, err = exact(a, b, c)
        bound = derived_bound(a, b, c, p)
        assert (np.abs(p - reference) <= bound + err).all(), (a, b, c, p, reference, bound)
        assert p.sum() == pytest.approx(1, abs=1e-12) and (p >= 0).all()


def test_kolmogorov_distances_of_the_logit_normal_on_the_bottom_stages_domain() -> None:
    """The a-priori part of the bound (docs/schemes.md): the Kolmogorov distances dF and dX
    depend on (a, b) only.  Their suprema over this grid are the constants docs/schemes.md
    states: 0.0321 for a, b >= 1 (dX at b = 1 with a large, or a = 1 with b large: a strongly
    skewed logit; dF 0.0280 there) and 0.0021 once both parameters are at least 20 (a posterior
    after about 20 successes and 20 failures); the test fails if a change of the approximation
    makes them grow."""
    grid = [1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0, 100.0, 300.0, 1000.0, 1e4]
    worst, settled = 0.0, 0.0
    for a in grid:
        for b in grid:
            d = max(distance_of_cdf(a, b), distance_of_nodes(a, b))
            worst = max(worst, d)
            if min(a, b) >= 20:
                settled = max(settled, d)
    assert worst < 0.0325  # 0.032 as docs/schemes.md states it (two digits)
    assert settled < 0.00215  # 0.0021 as docs/schemes.md states it


def test_rows_are_independent_of_the_batch_and_of_padding() -> None:
    """Bit-identical per row whatever else is computed with it (same results whatever --jobs)."""
    rng = np.random.default_rng(5)
    a, b = 1 + rng.uniform(0, 80, (7, 3)), 1 + rng.uniform(0, 20, (7, 3))
    a[0, :2], b[0, :2] = [5.0, 9.0], [3.0, 2.0]  # an integer pair of equal cost
    c = np.where(np.arange(7)[:, None] % 2 == 0, 0.0, rng.uniform(0, 0.1, (7, 3)))
    mask = np.ones((7, 3), bool)
    mask[0, 2] = mask[3, 1] = False
    whole = least_j_probabilities(a, b, c, mask)
    for i in range(7):
        alone = least_j_probabilities(a[i:i + 1], b[i:i + 1], c[i:i + 1], mask[i:i + 1])
        assert np.array_equal(alone[0], whole[i])
    assert whole[0, 2] == 0 and whole[3, 1] == 0
    assert np.array_equal(least_j_probabilities(a[:1, :1], b[:1, :1], c[:1, :1],
                                                mask[:1, :1]), np.ones((1, 1)))
