"""State estimation from sensor readings: the noisy sensor and the hidden-Markov-model filter.

The machine does not see the true value x(n) of a state variable; a sensor reports a reading
z(n) drawn from a confusion table (the observation model of a hidden Markov model)

    O[i, k] = Pr{ z(n) = value k | x(n) = value i },      each row summing to 1,

and, where the machine is told a Markov chain for the variable (its own model A, which may differ
from the true chain), it keeps the belief b_n(j) = Pr{ x(n) = j | z(0), ..., z(n) } by the forward
recursion of a hidden Markov model (normalized forward variables, Rabiner 1989, eqs. 19-20):

    predict:  b^-_n(j) = sum_i b_{n-1}(i) A[i, j]                  (n > 0; b^-_0 = the prior)
    update:   b_n(j)   = O[j, z(n)] b^-_n(j) / sum_l O[l, z(n)] b^-_n(l)

and acts on the most probable value argmax_j b_n(j) (ties to the lowest index, the declaration
order), or on a value drawn from the belief itself, Pr{ x^(n) = j } = b_n(j) (a randomized
state estimate: the automata of every state act, and are reinforced, in proportion to the
belief in that state).  A reading the model gives probability zero (the denominator is 0: the
machine's chain or table excludes what it just saw) restarts the belief from that reading alone,
b_n(j) = O[j, z(n)] / sum_l O[l, z(n)].

This module is pure: every function takes and returns arrays with the runs first, so one call
serves every sample function of a simulation.
"""

from __future__ import annotations

import numpy as np

__all__ = ["draw_readings", "filter_update", "most_probable", "predict", "sample_belief"]


def draw_readings(cdf: np.ndarray, true_values: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Readings z drawn from the confusion table given each run's true value.

    Args:
        cdf: the confusion table's rows accumulated, (d, d) with ``cdf[i, -1] == 1``.
        true_values: value index per run, (n,).
        u: one uniform in [0, 1) per run, (n,).

    Returns:
        the reading's value index per run: the first k with ``u < cdf[x, k]`` (inverse CDF).
    """
    rows = cdf[true_values]
    return np.minimum((rows <= u[:, None]).sum(axis=1), cdf.shape[1] - 1)


def predict(belief: np.ndarray, transition: np.ndarray) -> np.ndarray:
    """The prediction step b^-(j) = sum_i b(i) A[i, j], beliefs (n, d), A (d, d)."""
    return belief @ transition  # type: ignore[no-any-return]


def filter_update(
    predicted: np.ndarray, confusion: np.ndarray, readings: np.ndarray
) -> np.ndarray:
    """The measurement update of the forward recursion (module docstring).

    Args:
        predicted: b^- per run, (n, d).
        confusion: the machine's confusion table O, (d, d).
        readings: the reading's value index per run, (n,).

    Returns:
        the posterior belief b per run, (n, d); rows sum to 1.
    """
    likelihood = confusion[:, readings].T  # (n, d): O[j, z] for each run
    joint = predicted * likelihood
    total = joint.sum(axis=1, keepdims=True)
    impossible = total[:, 0] <= 0.0
    if impossible.any():  # the model excluded the reading: restart from the reading alone
        joint[impossible] = likelihood[impossible]
        total[impossible] = likelihood[impossible].sum(axis=1, keepdims=True)
    return joint / total  # type: ignore[no-any-return]


def most_probable(belief: np.ndarray) -> np.ndarray:
    """argmax_j b(j) per run (the lowest index among ties), (n, d) -> (n,)."""
    return np.argmax(belief, axis=1)


def sample_belief(belief: np.ndarray, u: np.ndarray) -> np.ndarray:
    """A value drawn from each run's belief by the inverse CDF: the first j with
    ``u < sum_{l <= j} b(l)``, so Pr{j} = b(j); beliefs (n, d), one uniform per run (n,)."""
    cdf = np.cumsum(belief, axis=1)
    return np.minimum((cdf <= u[:, None]).sum(axis=1), belief.shape[1] - 1)
