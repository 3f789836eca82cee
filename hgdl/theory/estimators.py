"""The stochastic-approximation updates of the thesis's generalized learning automata.

All functions are pure and vectorized: arguments broadcast elementwise (one entry per run, or per
run and action), so one call updates every sample function at once.  The same functions serve
one run on Python numbers (the on-line learner's path, :mod:`hgdl.runtime.single_run`): the
elementwise ones take floats as they are, and the per-action ones (:func:`winners`,
:func:`probability_update`) take lists for one automaton's actions, with the same operations in
the same order, so both give the same bits.

Equations (numbers as in Lima 1994; the reconstructed forms are those of the "Binding choices"):

* reliability estimate with prior R0 of confidence W and forgetting factor lambda: the weighted
  mean (7.1), updated by its exact recursion (7.2); with lambda = 1 this is (6.10), and with
  W = 0 also (5.17)/(5.18);
* Fu's acceleration (section 6.2.1): the observation y is replaced by the running mean of the pair's
  observations;
* probability update (5.20)/(5.24) with gain 1/(k+1) at the k-th update (eq. 6.6), i.e. the same
  (7.1) operator applied to delta with the initial probability as a prior of weight 1;
* delta (5.22)/(5.26): the minimisers of J share 1 equally (ties within 1e-12).
"""

from __future__ import annotations

from itertools import repeat
from operator import add, sub
from typing import Any

import numpy as np

from hgdl.theory.sums import sum_last

#: scalars or arrays: every function here broadcasts elementwise
Numeric = np.ndarray | float

#: Two values of J closer than this are a tie in (5.22)/(5.26).
TIE_TOLERANCE = 1e-12


def initial_reliability(prior: Numeric, confidence: Numeric) -> np.ndarray:
    """R^(0): the prior where its confidence W > 0, else 1.

    With W = 0 the thesis's implementation estimated the complement 1 - R starting from 0, so an
    untried action looks perfectly reliable (binding choice 2; section 7.2.2).
    """
    prior = np.asarray(prior, dtype=float)
    confidence = np.asarray(confidence, dtype=float)
    return np.where(confidence > 0, prior, 1.0)


def reliability_update(
    estimate: Numeric,
    count: Numeric,
    y: Numeric,
    prior: Numeric,
    confidence: Numeric,
    forgetting: Numeric = 1.0,
) -> Numeric:
    """One step of the forgetting-factor estimator, exact recursion (7.2) of (7.1).

    ``R(n+1) = [lambda (n+W) R(n) + (n(1-lambda) + 1) y(n+1) + (1-lambda) W R0] / (n+1+W)``

    Args:
        estimate: R(n), the current estimate.
        count: n, the observations so far (before this one).
        y: the new observation y(n+1) in [0, 1] (or, with Fu's acceleration, the running mean).
        prior: R0 of eq. (6.10).
        confidence: W of eq. (6.10), W >= 0.
        forgetting: lambda in (0, 1]; 1 gives (6.10), and with W = 0 the sample mean (5.16).

    Returns:
        R(n+1), same shape as the broadcast arguments.
    """
    n, lam, w = count, forgetting, confidence  # floats or arrays: no conversion (one run's path)
    return (lam * (n + w) * estimate + (n * (1.0 - lam) + 1.0) * y + (1.0 - lam) * w * prior) / (
        n + 1.0 + w
    )


def reliability_batch(
    observations: np.ndarray, prior: float, confidence: float, forgetting: float = 1.0
) -> float:
    """The closed (batch) form (7.1) of the estimate after all ``observations``.

    ``R(n) = [sum_i lambda^(n-i) (i - (i-1) lambda) y(i) + W R0] / (n + W)``; with lambda = 1
    this is the batch form of (6.10).  Used to test :func:`reliability_update`; not on any hot path.
    """
    y = np.asarray(observations, dtype=float)
    n = len(y)
    if n == 0:
        return float(initial_reliability(prior, confidence))
    i = np.arange(1, n + 1, dtype=float)
    weights = forgetting ** (n - i) * (i - (i - 1) * forgetting)
    return float((np.dot(weights, y) + confidence * prior) / (n + confidence))


def running_mean_update(mean: Numeric, count: Numeric, y: Numeric) -> Numeric:
    """Fu's acceleration (6.2.1): ybar(n+1) = ybar(n) + (y(n+1) - ybar(n)) / (n+1)."""
    return mean + (y - mean) / (count + 1.0)


def cost_function(reliability: Any, cost: Any) -> Any:
    """J = 1 - R + C, eqs. (5.19) and (5.23) (also (4.7)); lists (one automaton of one run)
    elementwise."""
    if isinstance(reliability, list):  # (1 - R) + C, in C loops
        return list(map(add, map(sub, repeat(1.0), reliability), cost))
    return 1.0 - reliability + cost


def winners(j: Any, mask: Any) -> Any:
    """delta of (5.22)/(5.26) along the last axis: 1/|argmin| on every minimiser of J, else 0.

    Args:
        j: cost functions, shape (..., K).
        mask: which of the K slots are real actions, shape broadcastable to ``j``.

    Returns:
        delta, shape (..., K), summing to 1 over the real actions (a list for a list ``j``: one
        automaton of one run, its real actions only, ``mask`` not read).
    """
    if isinstance(j, list):
        low = min(j) + TIE_TOLERANCE
        ties = 0
        for x in j:
            if x <= low:
                ties += 1
        share = 1.0 / ties
        out = []
        for x in j:
            out.append(share if x <= low else 0.0)
        return out
    big = np.where(mask, j, np.inf)
    is_min = big <= big.min(axis=-1, keepdims=True) + TIE_TOLERANCE
    return is_min / is_min.sum(axis=-1, keepdims=True)


def probability_update(
    p: Any,
    updates: Any,
    delta: Any,
    initial: Any,
    forgetting: Any = 1.0,
) -> Any:
    """One update of an automaton's probabilities, (5.20)/(5.24) with the gain of (6.6).

    After k updates p = (p(0) + delta_1 + ... + delta_k) / (k+1) (binding choice 1); with a
    forgetting factor lambda the same (7.1) operator is applied to delta with p(0) as a prior of
    weight 1 (binding choice 3):

    ``p(k+1) = [lambda (k+1) p(k) + (k(1-lambda) + 1) delta + (1-lambda) p(0)] / (k+2)``

    Args:
        p: p(k), shape (..., K).
        updates: k, the updates so far, shape (...) (broadcast over K).
        delta: the winners of this update, shape (..., K).
        initial: p(0), shape (..., K).
        forgetting: lambda in (0, 1], shape (...) or scalar.

    Returns:
        p(k+1); it sums to 1 whenever p(k), delta and p(0) do (a list for a list ``p``: one
        automaton of one run, ``updates`` and ``forgetting`` then numbers).
    """
    if isinstance(p, list):
        a, b, c = _gains(updates, forgetting)
        out = []
        for x, d, i in zip(p, delta, initial, strict=True):
            out.append(a * x + b * d + c * i)
        return out
    counts = np.asarray(updates, dtype=float)
    if counts.ndim:
        lam = (np.asarray(forgetting, dtype=float) + np.zeros_like(counts))[..., None]
        a, b, c = _gains(counts[..., None], lam)
    else:
        a, b, c = _gains(float(counts), float(forgetting))  # type: ignore[arg-type]
    return a * p + b * delta + c * initial


def _gains(k: Any, lam: Any) -> tuple[Any, Any, Any]:
    """The weights of p(k), delta and p(0) in :func:`probability_update`."""
    scale = 1.0 / (k + 2.0)
    return lam * (k + 1.0) * scale, (k * (1.0 - lam) + 1.0) * scale, (1.0 - lam) * scale


def event_estimates_of(
    p: np.ndarray, reliability: np.ndarray, cost: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(5.1)/(5.2) for arrays of any leading shape: (..., A, K) -> (R, C) of shape (..., A),
    summed in numpy's own order (:func:`hgdl.theory.sums.sum_last`)."""
    return sum_last(p * reliability), sum_last(p * cost)
