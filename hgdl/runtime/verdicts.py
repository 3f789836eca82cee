"""An event's specification turned once into nested closures: the monitor of step 5(c).

The execution algorithm (thesis 5.7, step 5(c)) reads each primitive event's outcome
``y in {0, 1}`` from the algorithm's outputs through the event's specification; the executor
does so for every group of runs that executed the event in one task run, hundreds of times per
task run in the robot's case study.  :meth:`CompiledSpecification.evaluate
<hgdl.language.expressions.CompiledSpecification.evaluate>` walks the expression tree and
broadcasts at every call; :func:`verdict_function` walks it once, ahead of the runs, into
closures that call the very numpy functions of
:func:`~hgdl.language.expressions.evaluate` on the same operands in the same order (constants
made arrays once), so a verdict has the same bits as ``specification.evaluate(outputs)``.
Specifications of another kind (the embedding API's own ``Specification`` objects), and outputs
whose shapes differ, go through their ``evaluate``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from hgdl.language import units
from hgdl.language.expressions import (
    _ARITHMETIC,
    _COMPARE,
    Binary,
    Call,
    Compare,
    CompiledSpecification,
    Expr,
    Logic,
    Not,
    Num,
    Ref,
    Unary,
    evaluate,
)
from hgdl.model.machine import Specification

Env = Mapping[str, np.ndarray]
Node = Callable[[Env], np.ndarray]
Verdict = Callable[[Mapping[str, np.ndarray]], np.ndarray]



def _node(expr: Expr) -> Node:
    """The closure computing ``evaluate(expr, env)``, operation for operation."""
    if isinstance(expr, Num):
        constant = np.asarray(expr.value * units.resolve(expr.unit).scale)
        return lambda env: constant
    if isinstance(expr, Ref):
        name = expr.name
        return lambda env: env[name]  # already float arrays (verdict_function's env)
    if isinstance(expr, Unary):
        operand = _node(expr.operand)
        if expr.op == "-":
            return lambda env: -operand(env)
        return operand
    if isinstance(expr, Binary):
        left, right = _node(expr.left), _node(expr.right)
        if expr.op in _ARITHMETIC:
            arithmetic = _ARITHMETIC[expr.op]
            return lambda env: arithmetic(left(env), right(env))
        return lambda env: np.power(np.asarray(left(env), dtype=float), right(env))
    if isinstance(expr, Compare):
        operands = [_node(o) for o in expr.operands]
        pairs = [(getattr(np, _COMPARE[op]), i) for i, op in enumerate(expr.ops)]

        def compare(env: Env) -> np.ndarray:
            values = [o(env) for o in operands]
            result: np.ndarray = np.asarray(True)
            for function, i in pairs:
                result = np.logical_and(result, function(values[i], values[i + 1]))
            return result

        return compare
    if isinstance(expr, Logic):
        left, right = _node(expr.left), _node(expr.right)
        logic = np.logical_and if expr.op == "and" else np.logical_or
        return lambda env: logic(left(env), right(env))
    if isinstance(expr, Not):
        operand = _node(expr.operand)
        return lambda env: np.logical_not(operand(env))
    if isinstance(expr, Call):  # a function call: the tree walk of this subtree
        return lambda env: evaluate(expr, env)
    raise TypeError(f"not an expression node: {expr!r}")  # pragma: no cover


def verdict_function(specification: Specification) -> Verdict:
    """``specification.evaluate`` (True where met, NaN outputs fail), for repeated use.

    For a :class:`~hgdl.language.expressions.CompiledSpecification` the tree is walked once
    here; each call then evaluates it with the same numpy operations and the same NaN test as
    ``CompiledSpecification.evaluate`` (the same bits) whenever every output it reads has the
    same shape ``(runs,)``, the executor's case; other shapes, and other specifications, are
    passed to ``specification.evaluate``.  Floating-point errors (NaN, division by zero,
    overflow) are ignored: they fail the specification.
    """
    if not isinstance(specification, CompiledSpecification):
        def other(outputs: Mapping[str, np.ndarray]) -> np.ndarray:
            with np.errstate(all="ignore"):
                return np.asarray(specification.evaluate(outputs), dtype=bool)

        return other
    root = _node(specification.expr)
    names = specification.outputs

    def other_shapes(outputs: Mapping[str, np.ndarray]) -> np.ndarray:
        with np.errstate(all="ignore"):
            return specification.evaluate(outputs)

    def verdict(outputs: Mapping[str, np.ndarray]) -> np.ndarray:
        env = {name: np.asarray(outputs[name], dtype=float) for name in names}
        shapes = {value.shape for value in env.values()}
        if len(shapes) != 1:
            return other_shapes(outputs)
        with np.errstate(all="ignore"):
            met = np.asarray(root(env), dtype=bool)  # a new array of the outputs' shape
        for value in env.values():
            met &= ~np.isnan(value)
        return met

    return verdict
