"""Property: whatever text comes in, analyze_text either returns a Machine or raises HgdlError.

Inputs are mutations of the example files (deleted, inserted and swapped tokens and
characters, random bytes) and texts generated from the language's own tokens.
"""

from __future__ import annotations

import re

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hgdl.errors import HgdlError
from hgdl.model import Machine, analyze_text
from tests.conftest import EXAMPLES, MODELS

SOURCES = [p.read_text(encoding="utf-8") for p in (
    EXAMPLES / "furnace.hgd", EXAMPLES / "four_algorithms.hgd", MODELS / "good" / "robot.hgd")]

TOKENS = [
    "machine", "event", "algorithm", "command", "scenario", "environment", "learning",
    "simulation", "schedule", "chain", "sees", "outputs", "spec", "cost", "reliability",
    "implementation", "world", "prior", "confidence", "probability", "normalize", "over",
    "bound", "start", "at", "in", "on", "failure", "observed", "initial", "outcomes",
    "forgetting", "runs", "iterations", "seed", "{", "}", "(", ")", "[", "]", ",", ":", "=",
    "->", "<", "<=", "and", "or", "not", "+", "-", "*", "/", "^", "0", "1", "0.5", "-3",
    "1e-5", "1e400", "mm", "m^2", "N", "S", "A", "e1", "a1", "x", '"text"', "#", "\n",
    "hgdl.testing:always_ok", "hgdl.testing:NoisyWorld", "no.such:thing", "abs", "sqrt",
]


def check(text: str) -> None:
    try:
        result = analyze_text(text, "fuzz.hgd")
    except HgdlError as err:
        assert err.diagnostics, "an HgdlError must carry at least one diagnostic"
        return
    assert isinstance(result, Machine)


def tokens_of(text: str) -> list[str]:
    return re.findall(r"\s+|\w+|[^\w\s]", text)


@st.composite
def mutated(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(SOURCES))
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["delete", "insert", "swap", "bytes", "token"]))
        n = len(text)
        i = draw(st.integers(0, n))
        if kind == "delete":
            j = draw(st.integers(i, min(n, i + 40)))
            text = text[:i] + text[j:]
        elif kind == "insert":
            text = text[:i] + draw(st.sampled_from(TOKENS)) + " " + text[i:]
        elif kind == "bytes":
            junk = draw(st.binary(min_size=1, max_size=8)).decode("latin-1")
            text = text[:i] + junk + text[i:]
        else:
            toks = tokens_of(text)
            a = draw(st.integers(0, len(toks) - 1))
            if kind == "swap":
                b = draw(st.integers(0, len(toks) - 1))
                toks[a], toks[b] = toks[b], toks[a]
            else:
                toks[a] = draw(st.sampled_from(TOKENS))
            text = "".join(toks)
    return text


FAST = settings(max_examples=250, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@FAST
@given(mutated())
def test_mutated_examples_never_crash(text: str) -> None:
    check(text)


@FAST
@given(st.lists(st.sampled_from(TOKENS), max_size=60))
def test_generated_token_soup_never_crashes(tokens: list[str]) -> None:
    check("machine m\n" + " ".join(tokens))


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text_never_crashes(text: str) -> None:
    check(text)
