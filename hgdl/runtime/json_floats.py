"""The JSON text of many series of rounded floats at once, as ``json.dumps`` writes each list.

The results JSON holds ``round(x, 12)`` of every value (:func:`hgdl.runtime.json_series.
rounded`), and ``json`` writes a float as ``float.__repr__``: the shortest decimal that reads
back as the same double, about a microsecond a value in Python.  For a rounded value
``d`` with ``1e-4 <= |d| < 1000`` (or a zero) that text is known without searching: ``d`` is
the double nearest ``N / 10**12`` with ``N < 10**15``, a decimal of at most 15 significant
digits; two different decimals of at most 15 digits never read as the same double (a double
holds 15 decimal digits, C's ``DBL_DIG``), so no other decimal that short or shorter reads as
``d``, and the shortest is ``N / 10**12`` itself without its trailing zeros (``repr`` writes
it in positional notation from ``1e-4`` to ``1e16``, with at least one digit after the
point).  ``N`` is ``rint(|d| * 10**12)`` exactly (the product is within ``N * 2**-52 < 0.25``
of ``N``).  :func:`series_texts` builds those digits for whole series in numpy (from tables of
three-digit groups, the padding between them removed from the whole text at once); a series
with any other value (smaller, larger, NaN or infinite), or written deeper than level 5
(at indent 1: a separator longer than eight bytes), is written by ``float.__repr__``.
"""

from __future__ import annotations

import functools

import numpy as np

from hgdl.runtime.json_text import floats_text

__all__ = ["series_texts"]

_LOW, _HIGH = 1e-4, 1000.0  # the rounded values written from their digits here
_FRACTION = 12  # decimals of round(x, 12)
_INTEGER = 3  # digits of the integer part below _HIGH


def series_texts(rows: np.ndarray, level: int, indent: int = 1) -> list[str]:
    """The text ``json.dumps(..., indent=indent)`` writes for each row of ``rows`` (series,
    iterations) of rounded floats, as a list written ``level`` deep."""
    count, length = rows.shape
    if not length:
        return ["[]"] * count
    inner = "\n" + " " * (indent * (level + 1))
    opening, closing = "[" + inner, "\n" + " " * (indent * level) + "]"
    separator = "," + inner
    size = np.abs(rows)
    fast = ((size >= _LOW) & (size < _HIGH)) | (rows == 0.0)
    whole = fast.all(axis=1) & (len(separator) <= _WORD)  # (deeper: the separator is longer)
    texts: list[str] = [""] * count
    for r in np.flatnonzero(~whole).tolist():
        texts[r] = opening + floats_text(rows[r].tolist(), separator) + closing
    picked = np.flatnonzero(whole)
    if len(picked):
        joined = _digits(rows[picked], separator.encode("ascii"))
        for r, text in zip(picked.tolist(), joined, strict=True):
            texts[r] = opening + text + closing
    return texts


#: a value's 32 bytes: sign, 3 integer digits, "." (then padding: 8 bytes); four groups of
#: three decimals (4 bytes each); the separator after it (up to 8 bytes).  Padding is zero
#: bytes, removed from the whole text at once.
_WORD = 8
_GROUPS = 4


def _tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bytes of every three-digit group as one uint32 (its digits, then a zero byte), of
    every integer part below 1000 after its sign cell as one uint64 (``"-ddd."``), and how
    many trailing zeros each three-digit group has."""
    if not _TABLES:
        i = np.arange(1000, dtype=np.int64)
        three = np.zeros((1000, 4), dtype=np.uint8)
        head = np.zeros((1000, _WORD), dtype=np.uint8)
        head[:, 0] = ord("-")
        for k in range(3):
            three[:, k] = head[:, 1 + k] = ord("0") + (i // 10 ** (2 - k)) % 10
        head[:, 1 + _INTEGER] = ord(".")
        zeros = (i % 10 == 0).astype(np.int64) + (i % 100 == 0) + (i % 1000 == 0)
        _TABLES.extend((three.view(np.uint32).ravel(), head.view(np.uint64).ravel(), zeros))
    return _TABLES[0], _TABLES[1], _TABLES[2]


_TABLES: list[np.ndarray] = []


@functools.lru_cache(maxsize=8)
def _kept(separator: int) -> tuple[np.ndarray, np.ndarray]:
    """The mask of the bytes kept of a value (as four uint64 words) and their number, by
    whether it is the last of its series, its sign, the digits of its integer part (1 - 3) and
    the decimals written (1 - 12): (2 * 2 * 3 * 13, 4) and (2 * 2 * 3 * 13,)."""
    keep = np.zeros((2, 2, _INTEGER, _FRACTION + 1, 4 * _WORD), dtype=bool)
    for last in range(2):
        for sign in range(2):
            for digits in range(1, _INTEGER + 1):
                for decimals in range(1, _FRACTION + 1):
                    cells = keep[last, sign, digits - 1, decimals]
                    cells[0] = bool(sign)
                    cells[1 + _INTEGER - digits:2 + _INTEGER] = True
                    for g in range(_GROUPS):
                        start = _WORD + 4 * g
                        cells[start:start + min(max(decimals - 3 * g, 0), 3)] = True
                    cells[3 * _WORD:3 * _WORD + separator] = not last
    mask = np.where(keep, np.uint8(255), np.uint8(0)).view(np.uint64).reshape(-1, 4)
    return mask, keep.reshape(len(mask), -1).sum(axis=1)


def _digits(rows: np.ndarray, separator: bytes) -> list[str]:
    """Each row's values (every one a zero or ``1e-4 <= |d| < 1000``) as their ``repr``s
    joined by ``separator`` (at most 8 bytes)."""
    count, length = rows.shape
    three, head, zeros = _tables()
    values = rows.reshape(-1)
    n = np.rint(np.abs(values) * 10.0**_FRACTION)  # an integer below 10**15: exact
    # its six-digit halves in float64, exactly (a quotient by 10**6 of an integer is at least
    # 1e-6 from the next integer, far above its rounding), then three-digit groups in int32
    upper = np.floor(n / 1e6)
    low = (n - upper * 1e6).astype(np.int32)
    integer = np.floor(upper / 1e6)
    high = (upper - integer * 1e6).astype(np.int32)
    integer = integer.astype(np.int32)
    groups = []  # the decimals' groups, the last first
    for half in (low, high):
        above = half // 1000
        groups += [half - above * 1000, above]
    words = np.empty((values.size, 4), dtype=np.uint64)
    words[:, 0] = head[integer]
    quarters = words.view(np.uint32)
    for g, group in enumerate(reversed(groups)):
        quarters[:, 2 + g] = three[group]
    words[:, 3] = np.frombuffer(separator.ljust(_WORD, b"\0"), dtype=np.uint64)[0]
    trailing = zeros[groups[0]]  # the trailing zeros of the decimals
    for k, group in enumerate(groups[1:], start=1):  # a group's, after groups of zeros
        trailing += np.where(trailing == 3 * k, zeros[group], 0)
    decimals = np.maximum(_FRACTION - trailing, 1)
    digits = 1 + (integer >= 10) + (integer >= 100)
    code = (np.signbit(values) * _INTEGER + digits - 1) * (_FRACTION + 1) + decimals
    code.reshape(count, length)[:, -1] += 2 * _INTEGER * (_FRACTION + 1)  # the last: no separator
    mask, sizes = _kept(len(separator))
    words &= mask[code]
    text = words.tobytes().translate(None, b"\0").decode("ascii")
    ends = np.cumsum(sizes[code].reshape(count, length).sum(axis=1)).tolist()
    starts = [0, *ends[:-1]]
    return [text[a:b] for a, b in zip(starts, ends, strict=True)]
