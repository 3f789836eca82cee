"""The series a simulation recorded, by name: asking for one it was not asked to record is a
usage error naming the series and how to have it recorded.

A simulation records every series unless it is asked for fewer (``Machine.simulate(series=...)``,
``hgdl simulate`` without ``--out``, ``--csv`` or ``--plot``): then the entropies in the believed
state and the command terms (:data:`hgdl.runtime.entropies.TERMS`) and what follows from them
(:data:`hgdl.runtime.entropies.DERIVED`) are computed only when one of them is asked for.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from hgdl.errors import HgdlUsageError
from hgdl.runtime.entropies import DERIVED, TERMS

__all__ = ["Recorded", "recorded"]

class Recorded(dict[str, np.ndarray]):
    """Series by name (a dict); reading one of ``unrecorded`` raises :class:`HgdlUsageError`."""

    def __init__(self, series: Mapping[str, np.ndarray], unrecorded: frozenset[str]) -> None:
        super().__init__(series)
        self.unrecorded = unrecorded

    def __missing__(self, name: str) -> np.ndarray:
        if name in self.unrecorded:
            raise HgdlUsageError(
                f"the series '{name}' was not recorded: the simulation was asked for fewer "
                "series; simulate with series=None (every series) or with it among series=..., "
                "or run `hgdl simulate` with --out, --csv or --plot")
        raise KeyError(name)


def recorded(series: Mapping[str, np.ndarray]) -> Recorded:
    """``series`` (the means or final values of a simulation) as :class:`Recorded`: when the
    believed-state terms are absent (not asked for), they and the series derived from them are
    the unrecorded ones."""
    terms = TERMS[0] in series
    return Recorded(series, frozenset() if terms else frozenset((*TERMS, *DERIVED)))
