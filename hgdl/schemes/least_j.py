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

from typing import Any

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


#: one group of rows for :func:`real_least_j`: (a, b, cost), each (n, r), every action real
Rows = tuple[np.ndarray, np.ndarray, np.ndarray]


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
    places, groups = [], []
    for r in np.unique(real[real > 1]):  # rows of r real actions, those gathered: no padding
        rows = np.flatnonzero(real == r)
        slots = np.argsort(~fm[rows], axis=-1, kind="stable")[:, :r]  # in order
        at = (rows[:, None], slots)
        places.append(at)
        groups.append((fa[at], fb[at], fc[at]))
    for at, p in zip(places, real_least_j(groups), strict=True):
        out[at] = p
    return out.reshape(shape)


def real_least_j(groups: list[Rows]) -> list[np.ndarray]:
    """:func:`least_j_probabilities` of groups of rows whose actions are all real.

    Each group is (a, b, cost) of shape (n, r), r >= 2 the same for its rows; returns each
    group's probabilities (n, r).  The exact sum where it applies (two actions of equal cost,
    integer parameters), the quadrature elsewhere, with the logit cumulants of every action of
    every group in one evaluation.
    """
    outs: list[np.ndarray] = []
    #: (out, rows, even, a, b, cost) of the rows left to the quadrature, indexed once
    quadrature: list[tuple[np.ndarray, Any, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    for a, b, c in groups:
        n, r = a.shape
        out = np.empty((n, r))
        outs.append(out)
        even = c.min(axis=-1) == c.max(axis=-1)  # equal costs (then J~ orders as R~ does)
        rows: Any = slice(None)
        if r == 2 and even.any():
            whole = ((np.abs(a - np.round(a)) < _INTEGER) & (np.abs(b - np.round(b)) < _INTEGER)
                     ).all(axis=-1)
            two = np.flatnonzero(even & whole)
            if len(two):
                exact = np.zeros(n, dtype=bool)
                exact[two] = _two_exact(out, two, a, b, c)
                rows = np.flatnonzero(~exact)
        quadrature.append((out, rows, even[rows], a[rows], b[rows], c[rows]))
    if not sum(q[3].size for q in quadrature):
        return outs
    moments = cumulants(np.concatenate([q[3].ravel() for q in quadrature]),
                        np.concatenate([q[4].ravel() for q in quadrature]))  # every action, once
    start = 0
    for out, rows, even, a, b, c in quadrature:
        size = a.size
        if not size:
            continue
        m = (moments[0][start:start + size].reshape(a.shape),
             moments[1][start:start + size].reshape(a.shape),
             moments[2][start:start + size].reshape(a.shape))
        start += size
        out[rows] = (_two_logit_normal(a, b, c, even, m) if a.shape[1] == 2
                     else _logit_normal(c, even, m))
    return outs


# ----------------------------------------------------------------------------- exact, two actions
def _two_exact(out: np.ndarray, rows: np.ndarray, a: np.ndarray, b: np.ndarray,
               cost: np.ndarray) -> np.ndarray:
    """Fill ``out[rows]`` (two real actions each) by the finite sum where it applies; which of
    ``rows`` it did."""
    a2, b2, c2 = a[rows], b[rows], cost[rows]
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
    out[done, 0] = p1[ok]
    out[done, 1] = 1.0 - p1[ok]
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
    """``t + sign skew (t^2 - 1) / 6``, continued linearly beyond 1.5 / |skew| (monotone):
    ``tc + s (tc^2 - 1) / 6 + (t - tc) (1 + s tc / 3)`` with ``tc`` = t clipped there and
    ``s = sign skew``, evaluated in that order in place (a fresh array of the broadcast shape)."""
    limit = np.minimum(3.0, 1.5 / np.maximum(np.abs(skew), 1e-12))
    tc = np.minimum(np.maximum(t, -limit), limit)  # (clip is slower with array bounds)
    s = sign * skew
    out = np.square(tc)
    out -= 1.0
    out *= s
    out /= 6
    out += tc
    slope = s * tc
    slope /= 3
    slope += 1.0
    beyond = t - tc
    beyond *= slope
    out += beyond
    return out


def _pairs(width: int) -> tuple[np.ndarray, np.ndarray]:
    """(k, j) for every ordered pair of distinct slots, k-major."""
    if width not in _PAIRS:
        _PAIRS[width] = np.nonzero(~np.eye(width, dtype=bool))  # type: ignore[assignment]
    return _PAIRS[width]


_PAIRS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _polygammas(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """psi'(x) and psi''(x), x > 0: six steps of the recurrences ``psi'(x) = psi'(x + 1) +
    1 / x^2``, ``psi''(x) = psi''(x + 1) - 2 / x^3``, then the asymptotic series at x + 6 >= 6
    (truncation error below 1e-9)."""
    steps = x[..., None] + _STEPS
    inv = np.divide(1.0, steps, out=steps)
    inv2 = inv * inv
    y = x + 6.0
    u = 1.0 / y
    u2 = u * u
    tri = u + u2 * (0.5 + u * (1 / 6 + u2 * (-1 / 30 + u2 * (1 / 42 - u2 / 30))))
    tetra = -u2 * (1.0 + u * (1.0 + u * (0.5 + u2 * (-1 / 6 + u2 * (1 / 6 - u2 * 0.3)))))
    tri += inv2.sum(axis=-1)
    inv2 *= inv
    return tri, tetra - 2.0 * inv2.sum(axis=-1)


_STEPS = np.arange(6.0)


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
    y = _cornish_fisher(t, skew[..., None], 1.0)
    y *= sd[..., None]
    y += mean[..., None]
    return y


def _sigmoid(y: np.ndarray) -> np.ndarray:
    """``1 / (1 + exp(-y))``, in a fresh array."""
    out = np.negative(y)
    np.exp(out, out=out)
    out += 1.0
    return np.divide(1.0, out, out=out)


def approximate_cdf(level: np.ndarray, y: np.ndarray, even: np.ndarray, mean: np.ndarray,
                    sd: np.ndarray, skew: np.ndarray) -> np.ndarray:
    """The approximate Beta CDF ``F^(level)`` of the module docstring; ``y`` is the logit the
    level is shifted from, which is the level's own logit where ``even`` (no cost shift)."""
    return _cdf(level, y, even, mean, sd, skew)


def _cdf(level: np.ndarray, y: np.ndarray | None, even: np.ndarray, mean: np.ndarray,
         sd: np.ndarray, skew: np.ndarray) -> np.ndarray:
    """:func:`approximate_cdf`; ``y`` may be None where no row is ``even``."""
    from scipy.special import ndtr

    some = bool(even.any())
    every = some and bool(even.all())
    if every:
        z = y - mean  # type: ignore[operator]
    else:
        z = np.clip(level, 1e-300, 1.0 - 1e-16)
        below_one = np.log1p(np.negative(z))
        np.log(z, out=z)
        z -= below_one  # the level's logit
        if some:
            np.copyto(z, y, where=even)  # type: ignore[arg-type]
        z -= mean
    z /= sd
    # clamped at +-8 standard deviations (a CDF error below 1e-15): products of many tiny
    # factors would otherwise fall into the subnormal range, which is slow to compute with
    f = _cornish_fisher(z, skew, -1.0)
    np.clip(f, -_TAIL, _TAIL, out=f)
    ndtr(f, out=f)
    if every:
        return f
    high, low = level >= 1.0, level <= 0.0
    if some:
        high &= ~even
        low &= ~even
    if high.any():
        f[high] = 1.0
    if low.any():
        f[low] = 0.0
    return f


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
    level = _sigmoid(y)
    level += (cost[w] - cost[n])[:, None]
    f = _cdf(level, y, even[:, None], mean[w][:, None], sd[w][:, None], skew[w][:, None])
    f *= _W
    p_n = np.clip(f.sum(axis=-1), 0.0, 1.0)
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
    level = _sigmoid(y)[:, k]
    level += (cost[:, j] - cost[:, k])[..., None]
    below = _cdf(level, y[:, k] if even.any() else None, even[:, None, None],
                 mean[:, j, None], sd[:, j, None], skew[:, j, None])
    each = below.reshape(n, width, width - 1, NODES).prod(axis=2)  # (n, K, G)
    each *= _W
    p = each.sum(axis=-1)
    total = p.sum(axis=-1, keepdims=True)
    return np.where(total > 0, p / np.where(total > 0, total, 1.0), 1.0 / width)  # type: ignore[no-any-return]
