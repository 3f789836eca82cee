"""A series as the JSON outputs write it: each value a Python float rounded to 12 decimals.

``round(x, 12)`` (Python's correctly rounded decimal rounding, not numpy's) is what every
``hgdl.results/1`` series holds; it costs about a microsecond a value, and a wide machine's
series repeat few distinct values (an automaton never visited keeps its initial probability,
most spreads are 0), so each distinct value is rounded once and then looked up.  Exact: equal
non-zero floats have the same bits, zeros (either sign) are their own rounding, and a NaN
(never equal to itself) is rounded every time.

:func:`rounded` does the same to a whole array at once, and :class:`Distinct` codes it into
its distinct values (``np.unique``), so the many series that are slices of one array cost one
index and ``tolist`` each.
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


_SPLIT = 134217729.0  # 2**27 + 1: Veltkamp's splitting of a double into two 26-bit halves
_SCALE = 1e12  # 10**12, a double exactly
_FAST = 4096.0  # below it x * 10**12 < 2**52: the products and rint below are exact


def _split(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = _SPLIT * a
    high = c - (c - a)
    return high, a - high


def rounded(values: np.ndarray) -> np.ndarray:
    """A float64 copy of ``values`` with every element as :func:`json_series` makes it:
    ``round(x, 12)``, zeros (either sign) kept as they are; the array owns its memory.

    ``round(x, 12)`` is the double nearest ``N / 10**12``, N the integer nearest the exact
    ``x * 10**12`` (ties to even).  For ``1e-14 <= |x| < 4096`` that product is ``p + e``
    exactly (Dekker's product: ``p`` the rounded product, ``e`` its error), ``n = rint(p)``,
    and N is n, or n + 1 (n - 1) when ``(p - n) + e`` is above 0.5 (below -0.5); a division by
    10**12 (correctly rounded) gives the double.  Where ``(p - n) + e`` is within 1e-6 of a
    half (a possible tie), and outside that range (|x| < 1e-14 rounds to a signed zero),
    Python's ``round`` is called.
    """
    given = np.asarray(values, dtype=np.float64)
    result = np.empty(given.shape)  # its own memory: slices of it have it as their base
    x, out = given.reshape(-1), result.reshape(-1)
    for start in range(0, x.size, _CHUNK):  # the temporaries a chunk long
        _round_into(x[start:start + _CHUNK], out[start:start + _CHUNK])
    return result


_CHUNK = 1 << 18
#: Veltkamp's halves of 10**12
_SCALE_SPLIT = _split(np.array(_SCALE))


def _round_into(x: np.ndarray, out: np.ndarray) -> None:
    """:func:`rounded` of the 1-d ``x`` written into ``out``."""
    size = np.abs(x)
    fast = (size >= 1e-14) & (size < _FAST)
    a = x[fast]
    p = a * _SCALE
    high, low = _split(a)
    scale_high, scale_low = _SCALE_SPLIT
    e = ((high * scale_high - p) + high * scale_low + low * scale_high) + low * scale_low
    n = np.rint(p)
    rest = (p - n) + e
    n += (rest > 0.5).astype(np.float64) - (rest < -0.5)
    tie = np.abs(np.abs(rest) - 0.5) < 1e-6
    out[fast] = np.copysign(n / _SCALE, a)
    tiny = size < 1e-14
    out[tiny] = np.copysign(0.0, x[tiny])
    slow = ~(fast | tiny)
    slow[np.flatnonzero(fast)[tie]] = True
    if slow.any():
        out[slow] = [round(v, 12) for v in x[slow].tolist()]


class Distinct:
    """Wide arrays as codes into their distinct :func:`rounded` values, so that a series
    sliced from one costs an index and a ``tolist``, and each distinct value is rounded once
    (a 16-variable machine's results hold about 33 million numbers, 6.5 million of them
    distinct).  :meth:`Results.to_dict` uses it; ``to_json`` writes the entries' texts
    (:mod:`hgdl.runtime.json_entries`).

    :meth:`codes` registers an array and returns its codes (an int64 array of its shape that
    owns its memory); :meth:`series` turns a slice of those codes into the series' floats.
    Zeros keep their sign (-0.0 is a value of its own).
    """

    def __init__(self) -> None:
        self._tables: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def codes(self, values: np.ndarray) -> np.ndarray:
        r = rounded(values)
        distinct, where = np.unique(r, return_inverse=True)
        codes = np.array(where.reshape(r.shape), dtype=np.int64)  # a copy: its own memory
        distinct[distinct == 0.0] = 0.0  # the zero found is +0.0 ...
        negative = (r == 0.0) & np.signbit(r)
        if negative.any():  # ... and -0.0 one of its own
            codes[negative] = distinct.size
            distinct = np.append(distinct, -0.0)
        self._tables[id(codes)] = (codes, distinct)
        return codes

    def series(self, codes: np.ndarray) -> list[float]:
        """The series of ``codes``, a slice (or the whole) of an array :meth:`codes` made."""
        owner = codes if codes.base is None else codes.base
        _, distinct = self._tables[id(owner)]
        return distinct[codes.reshape(-1)].tolist()

    def __contains__(self, codes: np.ndarray) -> bool:
        owner = codes if codes.base is None else codes.base
        return id(owner) in self._tables
