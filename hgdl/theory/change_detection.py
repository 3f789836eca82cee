"""Change detection on a success stream: the Page-Hinkley test and two-sided CUSUM.

Beyond the thesis: a machine that cannot observe a state variable at all can still notice that
the success rate of one of its automata has moved, and restart that automaton's learning.  The
stream x_1, x_2, ... is the automaton's outcomes y (0 or 1) since its last restart.

**Page-Hinkley** (Page 1954; Hinkley 1971), two-sided, with the running mean
xbar_t = (x_1 + ... + x_t) / t, tolerance delta and threshold lambda:

    m+_t = m+_{t-1} + (x_t - xbar_t - delta),   M+_t = min(M+_{t-1}, m+_t)    (a rise)
    m-_t = m-_{t-1} + (x_t - xbar_t + delta),   M-_t = max(M-_{t-1}, m-_t)    (a drop)
    alarm when m+_t - M+_t > lambda  or  M-_t - m-_t > lambda;   m_0 = M_0 = 0.

**CUSUM** (Page 1954), two-sided, against the reference mean mu_0 of the first ``warmup``
outcomes after a restart, with allowance k and threshold h; for t > warmup:

    g+_t = max(0, g+_{t-1} + x_t - mu_0 - k),   g-_t = max(0, g-_{t-1} + mu_0 - x_t - k)
    alarm when g+_t > h  or  g-_t > h;   g_warmup = 0.

After an alarm every statistic restarts (t = 0), as the automaton's estimates do.

The functions are pure and vectorized: a detector's statistics are a dict of equal-shape arrays
(one entry per monitored stream), :func:`initial` makes them, :func:`step` returns the updated
statistics and the alarms.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Literal

from hgdl.records import frozen

if TYPE_CHECKING:  # numpy is imported where the statistics are computed: a description that
    import numpy as np  # declares a detector is checked without it (hgdl check stays light)

Method = Literal["page_hinkley", "cusum"]
METHODS: tuple[str, ...] = ("page_hinkley", "cusum")

#: the statistics each method keeps, per stream
FIELDS: dict[str, tuple[str, ...]] = {
    "page_hinkley": ("count", "mean", "m_up", "min_up", "m_down", "max_down"),
    "cusum": ("count", "mean", "g_up", "g_down"),
}


@frozen
class Detector:
    """One detector's method and parameters.

    Page-Hinkley: ``delta`` (tolerance) and ``threshold`` (lambda).  CUSUM: ``delta`` (allowance
    k), ``threshold`` (h) and ``warmup`` (outcomes that fix the reference mean mu_0, >= 1).
    ``reset_probabilities``: on an alarm the automaton's probabilities restart from their initial
    values too (its estimates always restart from their priors).
    """

    method: Method
    delta: float
    threshold: float
    warmup: int = 0
    reset_probabilities: bool = False


def initial(method: str, shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    """Statistics of streams that have seen nothing yet."""
    import numpy as np

    return {name: np.zeros(shape) for name in FIELDS[method]}


def step(
    detector: Detector, stats: Mapping[str, np.ndarray], x: np.ndarray
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """One outcome ``x`` per stream (same shape as the statistics): (new statistics, alarms).

    Streams that alarm come back restarted (all statistics 0).
    """
    import numpy as np

    x = np.asarray(x, dtype=float)
    count = stats["count"] + 1.0
    mean = stats["mean"] + (x - stats["mean"]) / count
    if detector.method == "page_hinkley":
        m_up = stats["m_up"] + (x - mean - detector.delta)
        min_up = np.minimum(stats["min_up"], m_up)
        m_down = stats["m_down"] + (x - mean + detector.delta)
        max_down = np.maximum(stats["max_down"], m_down)
        alarm = (m_up - min_up > detector.threshold) | (max_down - m_down > detector.threshold)
        new = {"count": count, "mean": mean, "m_up": m_up, "min_up": min_up,
               "m_down": m_down, "max_down": max_down}
    else:
        warm = stats["count"] >= detector.warmup  # the reference mean is fixed
        reference = stats["mean"]
        g_up = np.where(warm, np.maximum(0.0, stats["g_up"] + x - reference - detector.delta), 0.0)
        g_down = np.where(
            warm, np.maximum(0.0, stats["g_down"] + reference - x - detector.delta), 0.0
        )
        alarm = warm & ((g_up > detector.threshold) | (g_down > detector.threshold))
        new = {"count": count, "mean": np.where(warm, stats["mean"], mean),
               "g_up": g_up, "g_down": g_down}
    if alarm.any():
        new = {k: np.where(alarm, 0.0, v) for k, v in new.items()}
    return new, alarm
