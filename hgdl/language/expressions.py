"""Expression trees of specifications and costs: checked for units, evaluated by hgdl (no ``eval``).

A specification is a boolean expression over an event's outputs (``final_error^2 < 1e-5 m^2``);
a cost is a numeric expression over an algorithm's parameters (``kp * kv * 1e-5``).  Both use the
same nodes.  :func:`check` infers each node's type (condition or number with a
:class:`~hgdl.language.units.Dimension`) and reports unknown names and unit mismatches;
:func:`evaluate` computes a value on numpy arrays (vectorized over runs, SI units);
:class:`CompiledSpecification` implements the :class:`~hgdl.model.machine.Specification` protocol.

Trees are at most :data:`hgdl.language.parse.MAX_DEPTH` deep, so the recursion here is bounded.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping
from fractions import Fraction
from typing import TYPE_CHECKING, Union

from hgdl.errors import Diagnostic, Span
from hgdl.language import units
from hgdl.language.units import DIMENSIONLESS, Dimension, UnitRef
from hgdl.records import frozen

if TYPE_CHECKING:
    import numpy as np

__all__ = [
    "Binary", "Call", "CompiledSpecification", "Compare", "Expr", "FUNCTIONS", "Logic", "Not",
    "Num", "Ref", "Type", "Unary", "check", "describe_dimension", "evaluate", "names_in",
]


@frozen
class Num:
    """A number literal, with an optional unit (``5 mm``)."""

    value: float
    unit: UnitRef | None
    span: Span


@frozen
class Ref:
    """A name: an event output (specifications) or an algorithm parameter (costs)."""

    name: str
    span: Span


@frozen
class Unary:
    """``-x`` or ``+x``."""

    op: str
    operand: Expr
    span: Span


@frozen
class Binary:
    """``a + b``, ``a - b``, ``a * b``, ``a / b``, ``a ^ b``."""

    op: str
    left: Expr
    right: Expr
    span: Span


@frozen
class Compare:
    """``a < b`` or a chain ``a < b <= c`` (meaning ``a < b and b <= c``)."""

    ops: tuple[str, ...]
    operands: tuple[Expr, ...]
    span: Span


@frozen
class Logic:
    """``a and b`` / ``a or b``."""

    op: str
    left: Expr
    right: Expr
    span: Span


@frozen
class Not:
    """``not a``."""

    operand: Expr
    span: Span


@frozen
class Call:
    """``abs(x)``, ``sqrt(x)``, ``min(a, b, ...)``, ``max(a, b, ...)``, ``exp``, ``log``, ..."""

    function: str
    args: tuple[Expr, ...]
    span: Span


Expr = Union[Num, Ref, Unary, Binary, Compare, Logic, Not, Call]  # noqa: UP007


#: function name -> (minimum number of arguments, maximum (None: any)); :func:`evaluate` computes
#: each with the numpy function of the same name (``min``/``max``: ``numpy.minimum``/``maximum``
#: over the arguments).  numpy is imported on first evaluation, not by ``hgdl check``.
FUNCTIONS: dict[str, tuple[int, int | None]] = {
    "abs": (1, 1), "sqrt": (1, 1), "min": (2, None), "max": (2, None), "exp": (1, 1),
    "log": (1, 1), "sin": (1, 1), "cos": (1, 1), "tan": (1, 1),
}


def _call(function: str, args: list[np.ndarray]) -> np.ndarray:
    import numpy as np

    if function in ("min", "max"):
        f = np.minimum if function == "min" else np.maximum
        out = args[0]
        for a in args[1:]:
            out = f(out, a)
        return out
    return getattr(np, function)(*args)  # type: ignore[no-any-return]


# ----------------------------------------------------------------------------- type checking
@frozen
class Type:
    """The type of a node: a condition (``dimension`` None) or a number of some dimension.

    ``known`` is False after an error below this node (to avoid cascades of messages).
    """

    condition: bool
    dimension: Dimension | None = None
    known: bool = True


_UNKNOWN = Type(False, None, known=False)


def describe_dimension(dim: Dimension) -> str:
    """A readable name of a dimension: ``m``, ``N``, ``m^2``, ``no unit``."""
    if dim.dimensionless:
        return "no unit"
    for name, (scale, d) in units.UNITS.items():
        if scale == 1.0 and d == dim:
            return name
    return str(dim)


def _slice(source: str | None, span: Span) -> str:
    """The text of ``span`` in ``source`` (single-line spans), for messages."""
    if source is None or span.end_line != span.line or span.end_column is None:
        return ""
    lines = source.splitlines()
    if not 1 <= span.line <= len(lines):
        return ""
    return lines[span.line - 1][span.column - 1 : span.end_column - 1]


def _quoted(source: str | None, node: Expr) -> str:
    text = _slice(source, node.span)
    return f"'{text}'" if text else "the expression"


def _constant(expr: Expr) -> float | None:
    """The value of an expression without names (SI), or None."""
    if names_in(expr):
        return None
    try:
        value = scalar(expr, {})
    except (units.UnknownUnit, TypeError, ValueError, OverflowError, ZeroDivisionError):
        return None
    return value if math.isfinite(value) else None


class _TypeCheck:
    """The type inference of :func:`check` over one expression's names (methods, not nested
    functions: closures that call each other form reference cycles, left for the collector)."""

    __slots__ = ("names", "diagnostics", "noun", "owner", "source")

    def __init__(self, names: Mapping[str, Dimension], diagnostics: list[Diagnostic],
                 noun: str, owner: str, source: str | None) -> None:
        self.names = names
        self.diagnostics = diagnostics
        self.noun = noun
        self.owner = owner
        self.source = source

    def err(self, message: str, span: Span) -> Type:
        self.diagnostics.append(Diagnostic(message, span))
        return _UNKNOWN

    def number(self, node: Expr, what: str) -> Dimension | None:
        t = self.visit(node)
        if not t.known:
            return None
        if t.condition:
            self.err(f"{what} needs a number, but {_quoted(self.source, node)} is a condition",
                     node.span)
            return None
        return t.dimension

    def condition(self, node: Expr, what: str) -> bool:
        t = self.visit(node)
        if t.known and not t.condition:
            self.err(f"'{what}' needs a condition, but {_quoted(self.source, node)} is a number",
                     node.span)
            return False
        return t.known

    def same(self, a: Expr, da: Dimension, b: Expr, db: Dimension, what: str, span: Span) -> bool:
        if da == db:
            return True
        self.err(
            f"incompatible units in {what}: {_quoted(self.source, a)} is in "
            f"{describe_dimension(da)} but {_quoted(self.source, b)} is in "
            f"{describe_dimension(db)}",
            span,
        )
        return False

    def visit(self, node: Expr) -> Type:
        if isinstance(node, Num):
            try:
                return Type(False, units.dimension_of(node.unit))
            except units.UnknownUnit as exc:
                return self.err(str(exc), node.unit.span if node.unit else node.span)
        if isinstance(node, Ref):
            if node.name in self.names:
                return Type(False, self.names[node.name])
            import difflib  # here: only an error suggests a name

            close = difflib.get_close_matches(node.name, list(self.names), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            where = f" of {self.owner}" if self.owner else ""
            return self.err(f"unknown {self.noun} '{node.name}'{where}{hint}", node.span)
        if isinstance(node, Unary):
            d = self.number(node.operand, f"'{node.op}'")
            return Type(False, d) if d is not None else _UNKNOWN
        if isinstance(node, Binary):
            return self.visit_binary(node)
        if isinstance(node, Compare):
            dims = [self.number(o, "a comparison") for o in node.operands]
            ok = all(d is not None for d in dims)
            for i in range(len(node.ops)):
                da, db = dims[i], dims[i + 1]
                if da is not None and db is not None:
                    ok &= self.same(node.operands[i], da, node.operands[i + 1], db,
                                    "comparison", node.operands[i + 1].span)
            return Type(True) if ok else Type(True, known=False)
        if isinstance(node, Logic):
            ok = self.condition(node.left, node.op) & self.condition(node.right, node.op)
            return Type(True, known=ok)
        if isinstance(node, Not):
            return Type(True, known=self.condition(node.operand, "not"))
        if isinstance(node, Call):
            return self.visit_call(node)
        raise TypeError(f"not an expression node: {node!r}")  # pragma: no cover

    def visit_binary(self, node: Binary) -> Type:
        if node.op == "^":
            base = self.number(node.left, "'^'")
            exp = self.number(node.right, "'^'")
            if base is None or exp is None:
                return _UNKNOWN
            if not exp.dimensionless:
                return self.err(f"the exponent {_quoted(self.source, node.right)} must have no "
                                "unit", node.right.span)
            if base.dimensionless:
                return Type(False, DIMENSIONLESS)
            value = _constant(node.right)
            if value is None:
                return self.err(
                    f"{_quoted(self.source, node.left)} has a unit ({describe_dimension(base)}), "
                    "so its exponent must be a constant number", node.right.span,
                )
            return Type(False, base ** Fraction(value).limit_denominator(1000))
        left = self.number(node.left, f"'{node.op}'")
        right = self.number(node.right, f"'{node.op}'")
        if left is None or right is None:
            return _UNKNOWN
        if node.op in "+-":
            if not self.same(node.left, left, node.right, right, f"'{node.op}'", node.right.span):
                return _UNKNOWN
            return Type(False, left)
        return Type(False, left * right if node.op == "*" else left / right)

    def visit_call(self, node: Call) -> Type:
        spec = FUNCTIONS.get(node.function)
        if spec is None:
            import difflib

            close = difflib.get_close_matches(node.function, list(FUNCTIONS), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            return self.err(f"unknown function '{node.function}'{hint}; known: "
                            + ", ".join(FUNCTIONS), node.span)
        lo, hi = spec
        n = len(node.args)
        if n < lo or (hi is not None and n > hi):
            want = f"{lo}" if hi == lo else f"at least {lo}"
            return self.err(f"'{node.function}' takes {want} argument{'s' if lo > 1 else ''}, "
                            f"not {n}", node.span)
        dims = [self.number(a, f"'{node.function}'") for a in node.args]
        if any(d is None for d in dims):
            return _UNKNOWN
        first = dims[0]
        assert first is not None
        if node.function in ("abs",):
            return Type(False, first)
        if node.function == "sqrt":
            return Type(False, first ** Fraction(1, 2))
        if node.function in ("min", "max"):
            for a, d in zip(node.args[1:], dims[1:], strict=True):
                assert d is not None
                if not self.same(node.args[0], first, a, d, f"'{node.function}'", a.span):
                    return _UNKNOWN
            return Type(False, first)
        if not first.dimensionless:
            return self.err(f"the argument of '{node.function}' must have no unit, but "
                            f"{_quoted(self.source, node.args[0])} is in "
                            f"{describe_dimension(first)}", node.args[0].span)
        return Type(False, DIMENSIONLESS)


def check(
    expr: Expr,
    names: Mapping[str, Dimension],
    diagnostics: list[Diagnostic],
    *,
    noun: str = "name",
    owner: str = "",
    source: str | None = None,
) -> Type:
    """Infer the type of ``expr``, appending a :class:`Diagnostic` for each problem.

    Args:
        expr: the tree.
        names: the names it may use (outputs or parameters) and their dimensions.
        diagnostics: where problems are appended.
        noun: what the names are, for messages (``"output"``, ``"parameter"``).
        owner: whose names they are, for messages (``"event 'e1'"``).
        source: the file's text, to quote sub-expressions in messages.
    """

    return _TypeCheck(names, diagnostics, noun, owner, source).visit(expr)


# ----------------------------------------------------------------------------- evaluation
def names_in(expr: Expr) -> tuple[str, ...]:
    """The names an expression uses, in first-use order."""
    out: list[str] = []
    stack: list[Expr] = [expr]
    while stack:
        node = stack.pop()
        if isinstance(node, Ref):
            if node.name not in out:
                out.append(node.name)
        elif isinstance(node, Unary | Not):
            stack.append(node.operand)
        elif isinstance(node, Binary | Logic):
            stack.extend((node.right, node.left))
        elif isinstance(node, Compare):
            stack.extend(reversed(node.operands))
        elif isinstance(node, Call):
            stack.extend(reversed(node.args))
    return tuple(out)


def scalar(expr: Expr, env: Mapping[str, float]) -> float:
    """``float(evaluate(expr, env))`` with floating-point warnings silenced, for names bound to
    numbers; sums, differences, products and quotients of numbers and names are computed
    without importing numpy (:func:`_plain`: the same value)."""
    plain = _plain(expr, env)
    if plain is not None:
        return plain
    import numpy as np

    with np.errstate(all="ignore"):
        return float(evaluate(expr, env))


def _plain(expr: Expr, env: Mapping[str, float]) -> float | None:
    """``+ - * /`` of numbers and names in Python floats - IEEE double arithmetic rounded as
    numpy's float64 is, so the bits :func:`evaluate` gives - or None where Python's answer is
    not numpy's (a division by zero raises) or the operation is numpy's own (a power, a
    comparison, a function)."""
    if isinstance(expr, Num):
        return float(expr.value * units.resolve(expr.unit).scale)
    if isinstance(expr, Ref):
        return float(env[expr.name])
    if isinstance(expr, Unary):
        x = _plain(expr.operand, env)
        return None if x is None else (-x if expr.op == "-" else x)
    if isinstance(expr, Binary) and expr.op in _ARITHMETIC:
        a = _plain(expr.left, env)
        b = _plain(expr.right, env)
        if a is None or b is None or (expr.op == "/" and b == 0.0):
            return None
        return _ARITHMETIC[expr.op](a, b)
    return None


#: ``+ - * /`` of :func:`evaluate` and :func:`_plain` (on numpy arrays ``/`` is ``np.divide``)
_ARITHMETIC = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}


def evaluate(expr: Expr, env: Mapping[str, np.ndarray | float]) -> np.ndarray:
    """Evaluate a checked expression; names take their values from ``env`` (SI units).

    Values broadcast as numpy arrays do: pass arrays of shape ``(runs,)`` to get ``(runs,)``.
    """
    import numpy as np

    if isinstance(expr, Num):
        return np.asarray(expr.value * units.resolve(expr.unit).scale)
    if isinstance(expr, Ref):
        return np.asarray(env[expr.name], dtype=float)
    if isinstance(expr, Unary):
        x = evaluate(expr.operand, env)
        return -x if expr.op == "-" else x
    if isinstance(expr, Binary):
        a, b = evaluate(expr.left, env), evaluate(expr.right, env)
        if expr.op in _ARITHMETIC:
            return _ARITHMETIC[expr.op](a, b)
        return np.power(np.asarray(a, dtype=float), b)
    if isinstance(expr, Compare):
        values = [evaluate(o, env) for o in expr.operands]
        result: np.ndarray = np.asarray(True)
        for op, a, b in zip(expr.ops, values[:-1], values[1:], strict=True):
            result = np.logical_and(result, getattr(np, _COMPARE[op])(a, b))
        return result
    if isinstance(expr, Logic):
        a, b = evaluate(expr.left, env), evaluate(expr.right, env)
        return np.logical_and(a, b) if expr.op == "and" else np.logical_or(a, b)
    if isinstance(expr, Not):
        return np.logical_not(evaluate(expr.operand, env))
    if isinstance(expr, Call):
        return np.asarray(_call(expr.function, [evaluate(a, env) for a in expr.args]))
    raise TypeError(f"not an expression node: {expr!r}")  # pragma: no cover


#: comparison operator -> the numpy function computing it
_COMPARE: dict[str, str] = {
    "<": "less", "<=": "less_equal", ">": "greater", ">=": "greater_equal",
    "==": "equal", "!=": "not_equal",
}


@frozen
class CompiledSpecification:
    """An event's specification, ready to evaluate (the ``Specification`` protocol of the model).

    Attributes:
        source: the expression as written in the file.
        expr: the checked tree.
        outputs: the outputs it uses, in first-use order.
    """

    source: str
    expr: Expr
    outputs: tuple[str, ...]

    def evaluate(self, outputs: Mapping[str, np.ndarray]) -> np.ndarray:
        """True where the specification is met.

        Args:
            outputs: each output the specification uses, as an array of shape ``(runs,)`` (or a
                scalar) in SI units.

        Returns:
            Boolean array of the broadcast shape.  Runs where any used output is NaN fail.
        """
        import numpy as np

        env = {name: np.asarray(outputs[name], dtype=float) for name in self.outputs}
        with np.errstate(all="ignore"):
            met = np.asarray(evaluate(self.expr, env), dtype=bool)
        shape = np.broadcast_shapes(met.shape, *(v.shape for v in env.values()))
        met = np.broadcast_to(met, shape).copy()
        for value in env.values():
            met &= ~np.isnan(np.broadcast_to(value, shape))
        return met
