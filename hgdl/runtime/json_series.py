"""A series as the JSON outputs write it: each value a Python float rounded to 12 decimals.

``round(x, 12)`` (Python's correctly rounded decimal rounding, not numpy's) is what every
``hgdl.results/1`` series holds; it costs about a microsecond a value, and a wide machine's
series repeat few distinct values (an automaton never visited keeps its initial probability,
most spreads are 0), so each distinct value is rounded once and then looked up.  Exact: equal
non-zero floats have the same bits, zeros (either sign) are their own rounding, and a NaN
(never equal to itself) is rounded every time.
"""

from __future__ import annotations

import numpy as np

#: distinct values rounded so far -> their rounding (cleared when it grows past this size)
_ROUNDED: dict[float, float] = {}
_LIMIT = 1 << 16


def _rounded(x: float) -> float:
    r = _ROUNDED[x] = round(x, 12)
    return r


def json_series(values: np.ndarray) -> list[float]:
    """``[round(float(x), 12) for x in values]``, with each distinct value rounded once."""
    if len(_ROUNDED) > _LIMIT:
        _ROUNDED.clear()
    get = _ROUNDED.get
    return [x if x == 0.0 else (get(x) or _rounded(x))
            for x in np.asarray(values, dtype=np.float64).reshape(-1).tolist()]
