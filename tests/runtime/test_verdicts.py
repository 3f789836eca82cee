"""The specification's verdict walked once (hgdl.runtime.verdicts) gives the tree walk's bits."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from hgdl.language import expressions as ex
from hgdl.language.build import parse_document
from hgdl.language.syntax import Event, Spec
from hgdl.runtime.verdicts import verdict_function

SPECIFICATIONS = [
    "depth_disagreement < 5 mm",
    "reachable == 1",
    "final_error^2 < 1e-6 m^2",
    "position_margin > 0 m and orientation_margin > 0 rad and force_error < 0.1 N",
    "-2 mm < dy <= max(1 mm, 2 mm) or sqrt(dy^2) == 1 m",
    "not x > 1 and -x / y != 0.5 or +x * 2 - y >= 3",
    "abs(z1 - z2) < 5 mm and not z1 > 1 m",
    "1 < x < 2 <= y",
    "x / y < 1 or not (y - 2 * x) ^ 3 > 0",
]


def compiled(text: str) -> ex.CompiledSpecification:
    doc = parse_document(f"machine m\nevent e {{ spec {text} }}\n")
    event = next(i for i in doc.items if isinstance(i, Event))
    expr = next(i for i in event.items if isinstance(i, Spec)).expr
    return ex.CompiledSpecification(text, expr, ex.names_in(expr))


def values(rng: np.random.Generator, n: int) -> np.ndarray:
    """Outputs near every constant above, with zeros, NaN and infinities among them."""
    v = rng.choice([0.0, 1.0, 2.0, 0.5, 0.005, 1e-3, -1e-3, 3.0], n) * rng.choice([1.0, -1.0], n)
    v += rng.normal(0.0, 1e-3, n) * (rng.random(n) < 0.5)
    v[rng.random(n) < 0.1] = np.nan
    v[rng.random(n) < 0.05] = np.inf
    v[rng.random(n) < 0.05] = 0.0
    return v


@pytest.mark.parametrize("text", SPECIFICATIONS)
def test_the_same_verdicts_as_the_tree_walk(text: str) -> None:
    spec = compiled(text)
    verdict = verdict_function(spec)
    rng = np.random.default_rng(len(text))
    for n in (1, 2, 7, 200):
        outputs = {name: values(rng, n) for name in spec.outputs}
        expected = spec.evaluate(outputs)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # NaN, inf and 0 inputs: the errors are ignored
            got = verdict(outputs)
        assert got.dtype == bool and got.shape == (n,)
        assert got.tolist() == expected.tolist()
    assert spec.outputs  # every case reads outputs (the compiled path)


def test_nan_fails_even_under_not() -> None:
    verdict = verdict_function(compiled("not x > 1"))
    assert verdict({"x": np.array([np.nan, 0.5, 2.0])}).tolist() == [False, True, False]


def test_outputs_of_different_shapes_take_the_tree_walk() -> None:
    spec = compiled("x < y")
    outputs = {"x": np.array([0.0, 2.0, np.nan]), "y": np.array(1.0)}
    assert verdict_function(spec)(outputs).tolist() == spec.evaluate(outputs).tolist() == [
        True, False, False]


def test_a_specification_of_another_kind_is_evaluated_as_it_is() -> None:
    class Positive:
        source = "x > 0"

        def evaluate(self, outputs: dict[str, np.ndarray]) -> np.ndarray:
            return np.asarray(outputs["x"]) / 0.0 > 0  # a division warning, ignored

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = verdict_function(Positive())({"x": np.array([1.0, -1.0])})
    assert got.tolist() == [True, False]
