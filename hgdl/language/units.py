"""Units and dimensions: every number with a unit is converted to SI.

A dimension is a tuple of rational exponents over the SI base units (m, kg, s, A, K, mol, cd).
Angles (``rad``, ``deg``) are dimensionless, as in SI.  A unit written in a file is a
:class:`UnitRef` (a product of named factors with integer exponents, e.g. ``m^2`` or ``[N*m/s]``);
:func:`resolve` turns it into a scale factor to SI and a dimension.

>>> resolve_factors((("mm", 1),))
Resolved(scale=0.001, dimension=Dimension(m=1))
>>> resolve_factors((("N", 1), ("m", -1))).dimension
Dimension(kg=1, s=-2)
"""

from __future__ import annotations

import functools
import math
from fractions import Fraction
from typing import NamedTuple

from hgdl.errors import Span
from hgdl.records import frozen

BASE = ("m", "kg", "s", "A", "K", "mol", "cd")

__all__ = [
    "BASE", "DIMENSIONLESS", "Dimension", "Resolved", "UnitRef", "UNITS", "UnknownUnit",
    "dimension_of", "resolve", "resolve_factors", "suggest_unit",
]


class Dimension(tuple):  # type: ignore[type-arg]
    """Exponents over :data:`BASE` (Fractions); supports ``*``, ``/`` and ``**``."""

    def __new__(cls, exps: tuple[Fraction, ...] | None = None) -> Dimension:
        return super().__new__(cls, exps if exps is not None else (Fraction(0),) * len(BASE))

    def __mul__(self, other: object) -> Dimension:  # type: ignore[override]
        assert isinstance(other, Dimension)
        return Dimension(tuple(a + b for a, b in zip(self, other, strict=True)))

    def __truediv__(self, other: Dimension) -> Dimension:
        return Dimension(tuple(a - b for a, b in zip(self, other, strict=True)))

    def __pow__(self, power: Fraction | int) -> Dimension:
        return Dimension(tuple(a * Fraction(power) for a in self))

    @property
    def dimensionless(self) -> bool:
        return not any(self)  # every exponent zero (a Fraction is false exactly when 0)

    def __str__(self) -> str:
        parts = []
        for name, exp in zip(BASE, self, strict=True):
            if exp == 1:
                parts.append(name)
            elif exp != 0:
                parts.append(f"{name}^{exp}")
        return "*".join(parts) if parts else "1 (no unit)"

    def __repr__(self) -> str:
        inner = ", ".join(f"{n}={e}" for n, e in zip(BASE, self, strict=True) if e != 0)
        return f"Dimension({inner})"


DIMENSIONLESS = Dimension()


def _dim(**exps: int) -> Dimension:
    return Dimension(tuple(Fraction(exps.get(b, 0)) for b in BASE))


_M, _KG, _S, _A, _K = _dim(m=1), _dim(kg=1), _dim(s=1), _dim(A=1), _dim(K=1)
_N = _dim(kg=1, m=1, s=-2)
_J = _dim(kg=1, m=2, s=-2)
_W = _dim(kg=1, m=2, s=-3)
_PA = _dim(kg=1, m=-1, s=-2)
_V = _dim(kg=1, m=2, s=-3, A=-1)

#: name -> (scale to SI, dimension)
UNITS: dict[str, tuple[float, Dimension]] = {
    "m": (1.0, _M), "km": (1e3, _M), "cm": (1e-2, _M), "mm": (1e-3, _M), "um": (1e-6, _M),
    "nm": (1e-9, _M),
    "kg": (1.0, _KG), "g": (1e-3, _KG),
    "s": (1.0, _S), "ms": (1e-3, _S), "us": (1e-6, _S), "min": (60.0, _S), "h": (3600.0, _S),
    "Hz": (1.0, _S ** -1),
    "N": (1.0, _N), "kN": (1e3, _N), "mN": (1e-3, _N),
    "J": (1.0, _J), "kJ": (1e3, _J), "MJ": (1e6, _J),
    "W": (1.0, _W), "kW": (1e3, _W), "MW": (1e6, _W),
    "Pa": (1.0, _PA), "kPa": (1e3, _PA), "bar": (1e5, _PA),
    "A": (1.0, _A), "V": (1.0, _V), "K": (1.0, _K), "mol": (1.0, _dim(mol=1)),
    "rad": (1.0, DIMENSIONLESS), "deg": (math.pi / 180.0, DIMENSIONLESS),
    "percent": (1e-2, DIMENSIONLESS), "ppm": (1e-6, DIMENSIONLESS),
}


@frozen
class UnitRef:
    """A unit as written: factors ``(name, exponent)``; ``text`` as in the file."""

    factors: tuple[tuple[str, int], ...]
    text: str
    span: Span


class Resolved(NamedTuple):
    """A resolved unit: multiply a number by ``scale`` to get SI; ``dimension`` of the result."""

    scale: float
    dimension: Dimension


class UnknownUnit(ValueError):
    """A unit name not in :data:`UNITS`."""

    def __init__(self, name: str) -> None:
        self.name = name
        super().__init__(f"unknown unit '{name}'{suggest_unit(name)}")


def suggest_unit(name: str) -> str:
    """`` (did you mean 'mm'?)`` or the empty string."""
    import difflib  # here: only an error suggests a unit

    close = difflib.get_close_matches(name, list(UNITS), n=1)
    if not close and name.lower() in {u.lower() for u in UNITS}:
        close = [u for u in UNITS if u.lower() == name.lower()][:1]
    return f" (did you mean '{close[0]}'?)" if close else ""


@functools.lru_cache(maxsize=1024)
def resolve_factors(factors: tuple[tuple[str, int], ...]) -> Resolved:
    """Scale and dimension of a product of unit factors; raises :class:`UnknownUnit`.

    Cached: a file names few units, and the rational dimension arithmetic is most of the time
    an analysis takes (the language server re-analyses on every keystroke).
    """
    scale, dim = 1.0, DIMENSIONLESS
    for name, exp in factors:
        if name == "1":
            continue
        if name not in UNITS:
            raise UnknownUnit(name)
        s, d = UNITS[name]
        scale *= s**exp
        dim = dim * d**exp
    return Resolved(scale, dim)


def resolve(unit: UnitRef | None) -> Resolved:
    """Scale and dimension of ``unit`` (``None``: a plain number)."""
    if unit is None:
        return Resolved(1.0, DIMENSIONLESS)
    return resolve_factors(unit.factors)


def dimension_of(unit: UnitRef | None) -> Dimension:
    """The dimension of ``unit``; raises :class:`UnknownUnit`."""
    return resolve(unit).dimension
