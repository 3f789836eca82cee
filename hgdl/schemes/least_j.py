"""The probability that an action has the least sampled J, for independent Beta posteriors.

Thompson sampling (:mod:`hgdl.schemes.thompson`) chooses the action of least
``J~_k = 1 - R~_k + C_k`` with ``R~_k ~ Beta(a_k, b_k)`` independent; the probability of an
action is ``P(k) = P(J~_k < J~_j for every other real action j)``
``= integral f_k(x) prod_{j != k} F_j(x + C_j - C_k) dx`` (f, F the Beta densities and CDFs;
ties have probability 0).  It is computed

* **exactly** for two actions of equal cost whose four Beta parameters are integers (W = 0, no
  forgetting: ``Beta(1 + successes, 1 + failures)``), by the finite sum
  ``P(X_B > X_A) = sum_{i=0}^{a_B - 1} B(a_A + i, b_A + b_B) / ((b_B + i) B(1 + i, b_B)
  B(a_A, b_A))`` (the integral above expanded term by term; its terms obey
  ``t_{i+1} / t_i = (a_A + i)(b_B + i) / ((a_A + b_A + b_B + i)(1 + i))``, so the sum costs one
  product per term), summed over whichever of the four integer parameters is least (symmetries
  ``P(X_B > X_A) = 1 - P(X_A > X_B)`` and ``X -> 1 - X``), with at most :data:`MAX_TERMS` terms;
* otherwise by a **logit-normal quadrature**: the logit of a Beta(a, b) variable has exactly the
  cumulants ``psi(a) - psi(b)``, ``psi'(a) + psi'(b)``, ``psi''(a) - psi''(b)`` (a difference of
  log-gamma variables), so each F_j is approximated by the normal CDF of the logit with its
  skewness corrected (Cornish-Fisher, first order; made monotone beyond 1.5 / |skewness|
  standard deviations by continuing linearly), and the integral by :data:`NODES`-point
  Gauss-Hermite quadrature over action k's logit at the same corrected quantiles;
  normalized to sum to 1.  With two real actions only the one whose posterior is the narrower
  (least Beta variance) is integrated over, the other gets 1 minus its probability: the
  integrand, the wider posterior's CDF, is then smooth on the scale of the nodes.  Each row is
  computed on its real actions only (gathered, padding dropped), and the logit cumulants of
  every action once per call.  Deterministic, no incomplete Beta function; its error bound is
  derived in docs/schemes.md and asserted in tests/schemes/test_least_j.py.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial.hermite_e import hermegauss

#: Gauss-Hermite nodes of the logit-normal quadrature
NODES = 16
_T, _W = hermegauss(NODES)
_W = _W / _W.sum()
#: the most terms of the exact two-action sum (beyond: the quadrature)
MAX_TERMS = 4096
_INTEGER = 1e-9  # a Beta parameter within this of an integer is that integer
_TAIL = 8.0  # standardized logits beyond this are clamped (ndtr(-8) = 6e-16)


def least_j_probabilities(
    a: np.ndarray, b: np.ndarray, cost: np.ndarray, mask: np.ndarray
) -> np.ndarray:
    """P(action k has the least J~ = 1 - R~ + C), R~_k ~ Beta(a_k, b_k) independent, (..., K).

    ``mask`` marks the real actions (others get 0); an automaton with one real action has
    probability 1 on it.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    cost, mask = np.asarray(cost, dtype=float), np.asarray(mask, dtype=bool)
    if not a.shape == b.shape == cost.shape == mask.shape:
        shape = np.broadcast_shapes(a.shape, b.shape, cost.shape, mask.shape)
        a, b, cost, mask = (np.broadcast_to(x, shape) for x in (a, b, cost, mask))
    shape = a.shape
    width = shape[-1]
    fa, fb, fc, fm = (x.reshape(-1, width) for x in (a, b, cost, mask))
    out = fm.astype(float)
    real = fm.sum(axis=-1)
    # equal costs of the real actions (then J~ orders as R~ does)
    even = np.where(fm, fc, np.inf).min(axis=-1) == np.where(fm, fc, -np.inf).max(axis=-1)
    exact = np.zeros(len(out), dtype=bool)
    two = np.flatnonzero((real == 2) & even)
    if len(two):  # candidates of the exact sum: also integer parameters
        ta, tb, tm = fa[two], fb[two], fm[two]
        whole = ((np.abs(ta - np.round(ta)) < _INTEGER) & (np.abs(tb - np.round(tb)) < _INTEGER)
                 | ~tm).all(axis=-1)
        two = two[whole]
        if len(two):
            exact[two] = _two_exact(out, two, fa, fb, fc, fm)
    rest = np.flatnonzero((real > 1) & ~exact)
    if len(rest):  # the logit cumulants of every real action, once
        ra, rb = np.where(fm[rest], fa[rest], 1.0), np.where(fm[rest], fb[rest], 1.0)
        moments = cumulants(ra, rb)
        for r in np.unique(real[rest]):  # rows of r real actions, those gathered: no padding
            group = np.flatnonzero(real[rest] == r)
            slots = np.argsort(~fm[rest[group]], axis=-1, kind="stable")[:, :r]  # in order
            at = (group[:, None], slots)
            m = (moments[0][at], moments[1][at], moments[2][at])
            c = fc[rest[group][:, None], slots]
            out[rest[group][:, None], slots] = (
                _two_logit_normal(ra[at], rb[at], c, even[rest[group]], m) if r == 2 else
                _logit_normal(c, even[rest[group]], m))
    return out.reshape(shape)


# ----------------------------------------------------------------------------- exact, two actions
def _two_exact(out: np.ndarray, rows: np.ndarray, a: np.ndarray, b: np.ndarray,
               cost: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Fill ``out[rows]`` by the finite sum where it applies; which of ``rows`` it did."""
    order = np.argsort(~mask[rows], axis=-1, kind="stable")[:, :2]  # the two real actions
    r = np.arange(len(rows))[:, None]
    a2, b2, c2 = a[rows][r, order], b[rows][r, order], cost[rows][r, order]
    ints = np.abs(np.concatenate([a2, b2], axis=1) - np.round(np.concatenate([a2, b2], axis=1)))
    ok = (ints < _INTEGER).all(axis=1) & (c2[:, 0] == c2[:, 1])
    a2, b2 = np.round(a2), np.round(b2)
    # P(R_1 > R_2) (action 1 has the least J) by the form with the fewest terms:
    # S(A=2, B=1) [a_1 terms], 1 - S(A=1, B=2) [a_2], S over 1 - R: S'(A=1, B=2) [b_2],
    # 1 - S'(A=2, B=1) [b_1]
    terms = np.stack([a2[:, 0], a2[:, 1], b2[:, 1], b2[:, 0]], axis=1)
    form = np.argmin(terms, axis=1)
    ok &= terms[np.arange(len(rows)), form] <= MAX_TERMS
    p1 = np.zeros(len(rows))
    for f in range(4):
        w = np.flatnonzero(ok & (form == f))
        if not len(w):
            continue
        a_1, b_1, a_2, b_2 = a2[w, 0], b2[w, 0], a2[w, 1], b2[w, 1]
        if f == 0:
            p1[w] = _greater(a_2, b_2, a_1, b_1)
        elif f == 1:
            p1[w] = 1.0 - _greater(a_1, b_1, a_2, b_2)
        elif f == 2:
            p1[w] = _greater(b_1, a_1, b_2, a_2)
        else:
            p1[w] = 1.0 - _greater(b_2, a_2, b_1, a_1)
    p1 = np.clip(p1, 0.0, 1.0)
    done = rows[ok]
    row = np.zeros((len(done), out.shape[1]))
    idx = order[ok]
    row[np.arange(len(done)), idx[:, 0]] = p1[ok]
    row[np.arange(len(done)), idx[:, 1]] = 1.0 - p1[ok]
    out[done] = row
    return ok


def _greater(a_a: np.ndarray, b_a: np.ndarray, a_b: np.ndarray, b_b: np.ndarray) -> np.ndarray:
    """P(X_B > X_A), X_A ~ Beta(a_a, b_a), X_B ~ Beta(a_b, b_b), a_b a positive integer."""
    from scipy.special import betaln

    n = int(a_b.max())
    i = np.arange(n - 1, dtype=float)[None, :]
    ratio = ((a_a[:, None] + i) * (b_b[:, None] + i)
             / ((a_a[:, None] + b_a[:, None] + b_b[:, None] + i) * (1.0 + i)))
    first = np.exp(betaln(a_a, b_a + b_b) - betaln(a_a, b_a))
    t = first[:, None] * np.cumprod(np.concatenate([np.ones((len(a_a), 1)), ratio], axis=1),
                                    axis=1)
    # sequential partial sums, read at each row's own last term: no dependence on the padding
    total = np.cumsum(t, axis=1)
    return total[np.arange(len(a_a)), a_b.astype(np.int64) - 1]  # type: ignore[no-any-return]


# ----------------------------------------------------------------------------- logit-normal
def _cornish_fisher(t: np.ndarray, skew: np.ndarray, sign: float) -> np.ndarray:
    """``t + sign skew (t^2 - 1) / 6``, continued linearly beyond 1.5 / |skew| (monotone)."""
    limit = np.minimum(3.0, 1.5 / np.maximum(np.abs(skew), 1e-12))
    tc = np.minimum(np.maximum(t, -limit), limit)
    return tc + sign * skew * (tc**2 - 1) / 6 + (t - tc) * (1 + sign * skew * tc / 3)


def _pairs(width: int) -> tuple[np.ndarray, np.ndarray]:
    """(k, j) for every ordered pair of distinct slots, k-major."""
    k, j = np.nonzero(~np.eye(width, dtype=bool))
    return k, j


def _polygammas(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """psi'(x) and psi''(x), x > 0: six steps of the recurrences ``psi'(x) = psi'(x + 1) +
    1 / x^2``, ``psi''(x) = psi''(x + 1) - 2 / x^3``, then the asymptotic series at x + 6 >= 6
    (truncation error below 1e-9)."""
    steps = x[..., None] + np.arange(6.0)
    inv = 1.0 / steps
    inv2 = inv * inv
    y = x + 6.0
    u = 1.0 / y
    u2 = u * u
    tri = u + u2 * (0.5 + u * (1 / 6 + u2 * (-1 / 30 + u2 * (1 / 42 - u2 / 30))))
    tetra = -u2 * (1.0 + u * (1.0 + u * (0.5 + u2 * (-1 / 6 + u2 * (1 / 6 - u2 * 0.3)))))
    return tri + inv2.sum(axis=-1), tetra - 2.0 * (inv2 * inv).sum(axis=-1)


def cumulants(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean, standard deviation and skewness of the logit of a Beta(a, b) variable."""
    from scipy.special import digamma

    ab = np.stack([a, b])
    psi = digamma(ab)
    tri, tetra = _polygammas(ab)
    var = tri[0] + tri[1]
    sd = np.sqrt(var)
    return psi[0] - psi[1], sd, (tetra[0] - tetra[1]) / (var * sd)


def quantile_logits(mean: np.ndarray, sd: np.ndarray, skew: np.ndarray, t: np.ndarray
                    ) -> np.ndarray:
    """The approximate logit quantiles ``mean + sd CF(t)`` at standard-normal points t (last
    axis)."""
    return mean[..., None] + sd[..., None] * _cornish_fisher(t, skew[..., None], 1.0)


def approximate_cdf(level: np.ndarray, y: np.ndarray, even: np.ndarray, mean: np.ndarray,
                    sd: np.ndarray, skew: np.ndarray) -> np.ndarray:
    """The approximate Beta CDF ``F^(level)`` of the module docstring; ``y`` is the logit the
    level is shifted from, which is the level's own logit where ``even`` (no cost shift)."""
    from scipy.special import ndtr

    if even.all():
        logit = y
    else:
        inside = np.minimum(np.maximum(level, 1e-300), 1.0 - 1e-16)
        logit = np.where(even, y, np.log(inside) - np.log1p(-inside))
    z = (logit - mean) / sd
    # clamped at +-8 standard deviations (a CDF error below 1e-15): products of many tiny
    # factors would otherwise fall into the subnormal range, which is slow to compute with
    below = ndtr(np.minimum(np.maximum(_cornish_fisher(z, skew, -1.0), -_TAIL), _TAIL))
    if even.all():
        return below  # type: ignore[no-any-return]
    return np.where(  # type: ignore[no-any-return]
        even, below, np.where(level >= 1.0, 1.0, np.where(level <= 0.0, 0.0, below)))


def _two_logit_normal(a: np.ndarray, b: np.ndarray, cost: np.ndarray, even: np.ndarray,
                      moments: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    """Rows (n, 2) of two real actions: ``P(n) = E[F^_w(R~_n + C_w - C_n)]`` over the action
    n whose posterior is the narrower (least Beta variance), ``P(w) = 1 - P(n)``.

    Integrating over the narrower posterior keeps the integrand (the other's CDF) smooth on
    the scale of the quadrature's nodes; the wider one's CDF would be nearly a step there.
    ``moments``: the logit cumulants of each action (:func:`cumulants`)."""
    mean, sd, skew = moments
    s = a + b
    narrow = np.argmin(a * b / (s * s * (s + 1)), axis=-1)  # ties: the first action
    r = np.arange(len(a))
    n, w = (r, narrow), (r, 1 - narrow)
    y = quantile_logits(mean[n], sd[n], skew[n], _T)  # (rows, G)
    shift = (cost[w] - cost[n])[:, None]
    level = 1.0 / (1.0 + np.exp(-y)) + shift
    f = approximate_cdf(level, y, even[:, None], mean[w][:, None], sd[w][:, None],
                        skew[w][:, None])
    p_n = np.minimum(np.maximum((f * _W).sum(axis=-1), 0.0), 1.0)
    out = np.empty_like(a)
    out[n], out[w] = p_n, 1.0 - p_n
    return out


def _logit_normal(cost: np.ndarray, even: np.ndarray,
                  moments: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    """The quadrature of the module docstring for rows (n, K) of K >= 3 real actions; ``even``
    (n,) marks the rows whose actions cost the same; ``moments``: their logit cumulants."""
    mean, sd, skew = moments
    n, width = cost.shape
    k, j = _pairs(width)
    # logit of R~_k at the corrected Gauss-Hermite quantiles: (n, K, G)
    y = quantile_logits(mean, sd, skew, _T)
    # P(J~_j > J~_k) = P(R~_j < R~_k + shift): (n, P, G)
    shift = (cost[:, j] - cost[:, k])[..., None]
    level = 1.0 / (1.0 + np.exp(-y[:, k])) + shift
    below = approximate_cdf(level, y[:, k], even[:, None, None],
                            mean[:, j, None], sd[:, j, None], skew[:, j, None])
    each = below.reshape(n, width, width - 1, NODES).prod(axis=2)  # (n, K, G)
    p = (each * _W).sum(axis=-1)
    total = p.sum(axis=-1, keepdims=True)
    return np.where(total > 0, p / np.where(total > 0, total, 1.0), 1.0 / width)  # type: ignore[no-any-return]
