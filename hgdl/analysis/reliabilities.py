"""Where the analysis gets an algorithm's reliability R(a|x) from.

In order: an estimate supplied by the caller (e.g. Monte Carlo runs of an implemented
algorithm, keyed ``(event, algorithm, state key)``), the algorithm's reliability table, and, only
when asked, its prior ``R^(0)`` (6.10).  Implemented algorithms without a table have no known
reliability until they are estimated.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

from hgdl.model.machine import Algorithm, StateKey

__all__ = ["ReliabilityEstimates", "Source", "known_reliability"]

#: (event, algorithm, state key) -> reliability in [0, 1]
ReliabilityEstimates = Mapping[tuple[str, str, StateKey], float]

Source = Literal["estimate", "table", "prior"]


def known_reliability(
    event: str,
    algorithm: Algorithm,
    key: StateKey,
    estimates: ReliabilityEstimates | None = None,
    *,
    use_priors: bool = False,
) -> tuple[float, Source] | None:
    """R(a|x) and where it came from, or None when nothing is known.

    Args:
        event: the event's name.
        algorithm: one of its algorithms.
        key: the state of the variables the event sees.
        estimates: reliabilities estimated elsewhere; they take precedence.
        use_priors: fall back to the algorithm's initial estimate ``R^(0)``.
    """
    if estimates is not None and (event, algorithm.name, key) in estimates:
        return float(estimates[(event, algorithm.name, key)]), "estimate"
    if algorithm.reliability is not None and key in algorithm.reliability:
        return float(algorithm.reliability[key]), "table"
    if use_priors and algorithm.prior is not None:
        return float(algorithm.prior), "prior"
    return None
