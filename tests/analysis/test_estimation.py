"""Monte Carlo reliabilities of implemented algorithms, inside whole tasks."""

from __future__ import annotations

import math

import pytest

from hgdl.analysis.estimation import as_reliabilities, estimate_reliabilities, needs_estimate
from hgdl.analysis.optimum import optimum
from hgdl.errors import HgdlUsageError
from hgdl.model.machine import (
    Algorithm,
    Command,
    Environment,
    Implementation,
    Machine,
    PrimitiveEvent,
    Production,
    StateVariable,
)

from .machines import algorithm

#: true reliability of the implemented algorithms per lights value
TRUE = {"b1": {"on": 0.9, "off": 0.6}, "b2": {"on": 0.7, "off": 0.8}}


def bernoulli(run, *, on: float, off: float) -> dict[str, float]:
    """An implementation that meets its specification with a state-dependent probability."""
    r = on if run.state["lights"] == "on" else off
    return {"success": float(run.rng.random() < r)}


def implemented(name: str) -> Algorithm:
    impl = Implementation("tests:bernoulli", bernoulli, False, dict(TRUE[name]))
    return Algorithm(name=name, cost=0.1, raw_cost=0.1, probability=0.5, implementation=impl)


def machine() -> Machine:
    lights = StateVariable("lights", ("on", "off"), "on")
    e1 = PrimitiveEvent("e1", (implemented("b1"), implemented("b2")), sees=("lights",))
    e2 = PrimitiveEvent("e2", (algorithm("a1", 0.0, {(): 0.5}, 1.0),))
    return Machine(
        name="mc", description="", file="mc.hgd", environment=Environment(variables=(lights,)),
        events=(e1, e2), commands=(Command("c", "S", (0,)),),
        productions=(Production(0, "c", "S", ("e2", "e1"), None, 1.0),),
    )


def test_only_implemented_algorithms_are_estimated() -> None:
    assert needs_estimate(machine(), "implementation") == {("e1", "b1"), ("e1", "b2")}


def test_estimates_are_within_bernoulli_standard_errors() -> None:
    n = 400
    est = estimate_reliabilities(machine(), n, seed=11)
    assert set(est) == {(("e1", a, (s,))) for a in ("b1", "b2") for s in ("on", "off")}
    for (_, alg, (state,)), e in est.items():
        assert e.trials >= n
        r = TRUE[alg][state]
        # 4 standard errors of a Bernoulli mean: fails by chance with probability ~6e-5
        assert abs(e.reliability - r) < 4 * math.sqrt(r * (1 - r) / e.trials)
        assert e.state == f"lights={state}"
        low, high = e.interval
        assert 0.0 <= low < e.reliability < high <= 1.0
        # Wilson's interval is close to R +- 1.96 SE for n of several hundred
        assert abs((high - low) / 2 - 1.96 * e.standard_error) < 0.1 * e.standard_error


def test_wilson_interval_by_hand() -> None:
    from hgdl.analysis.estimation import Estimate

    e = Estimate("e", "a", (), None, successes=8, trials=10)
    low, high = e.interval  # Wilson 95 % for 8/10: [0.4902, 0.9433] (tabulated)
    assert low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)
    assert Estimate("e", "a", (), None, successes=10, trials=10).interval[1] == pytest.approx(1.0)


def test_same_seed_same_estimates_and_seed_matters() -> None:
    a = estimate_reliabilities(machine(), 30, seed=5)
    b = estimate_reliabilities(machine(), 30, seed=5)
    c = estimate_reliabilities(machine(), 30, seed=6)
    assert a == b
    assert a != c


def test_estimates_feed_the_optimum() -> None:
    est = estimate_reliabilities(machine(), 300, seed=2)
    o = optimum(machine(), reliabilities=as_reliabilities(est))
    assert o.event("e1", "lights=on").optimal == ("b1",)
    assert o.event("e1", "lights=off").optimal == ("b2",)
    assert o.event("e1", "lights=on").algorithms[0].source == "estimate"


def test_bad_sample_count() -> None:
    with pytest.raises(HgdlUsageError, match="--samples needs N >= 1"):
        estimate_reliabilities(machine(), 0)
