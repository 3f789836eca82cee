"""The estimated state in simulation: sensors, HMM filter, monitors, views, reproducibility."""

from __future__ import annotations

import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.errors import HgdlError
from hgdl.runtime.estimation import Estimation

MACHINE = """machine m "a switching environment"
environment {{
    fuel in {{methane, n2}} = methane
    schedule {{ at 100: fuel = n2 }}
    {chain}
    sensor perfect of fuel {{ methane: [1, 0], n2: [0, 1] }}
    sensor blind of fuel {{ methane: [1, 0], n2: [1, 0] }}
    sensor noisy of fuel {{ methane: [0.9, 0.1], n2: [0.2, 0.8] }}
    {more}
    observed no
}}
{world}
learning {{ forgetting {{ reliability 0.97 algorithm 0.98 production 0.98 }} }}
simulation {{ runs 12 iterations 200 seed 3 }}
event e1 {{ algorithm a11 {{ cost 0 reliability 1 }} }}
event e3 {{ sees fuel
    algorithm a31 {{ cost 0.1 reliability {{ methane: 0.60, n2: 0.80 }} }}
    algorithm a32 {{ cost 0.2 reliability {{ methane: 0.70, n2: 0.50 }} }} }}
event e4 {{ sees fuel
    algorithm a41 {{ cost 0 reliability {{ methane: 0.70, n2: 0.55 }} }} }}
command run {{ S -> e1 e3
               S -> e1 e4 }}
scenario yes {{ environment {{ observed yes }} }}
scenario perfect {{ environment {{ estimate fuel by perfect }} }}
scenario blind {{ environment {{ estimate fuel by blind }} }}
scenario noisy {{ environment {{ estimate fuel by noisy }} }}
{scenarios}
"""


def machine(chain: str = "", more: str = "", world: str = "", scenarios: str = "") -> hgdl.Machine:
    return hgdl.loads(MACHINE.format(chain=chain, more=more, world=world, scenarios=scenarios))


def same(a: hgdl.Results, b: hgdl.Results) -> bool:
    common = set(a.means) & set(b.means)
    return all(np.array_equal(a.means[k], b.means[k]) for k in common) and np.array_equal(
        a.success_rate, b.success_rate)


def test_perfect_sensor_is_observed_yes_and_blind_sensor_is_observed_no() -> None:
    m = machine()
    assert same(m.simulate(scenario="yes"), m.simulate(scenario="perfect"))
    assert same(m.simulate(), m.simulate(scenario="blind"))
    assert not same(m.simulate(scenario="yes"), m.simulate(scenario="noisy"))


def test_noisy_sensor_reads_by_its_table() -> None:
    """Pr{believed = true} is 0.9 before the switch and 0.8 after it; 12 runs x 100 task runs
    per phase: 1200 Bernoulli draws, standard error <= sqrt(0.16/1200) = 0.0115; 4 s.e."""
    res = machine().simulate(scenario="noisy")
    correct = res.means["event_state_correct"]  # (iterations, events)
    assert np.all(correct[:, 0] == 1.0)  # e1 sees nothing: always right
    before, after = correct[:100, 1].mean(), correct[100:, 1].mean()
    assert abs(before - 0.9) < 4 * math.sqrt(0.09 / 1200)
    assert abs(after - 0.8) < 4 * math.sqrt(0.16 / 1200)
    assert np.array_equal(correct[:, 1], correct[:, 2])  # one sensor: e3 and e4 see alike
    doc = res.to_dict()["state_estimation"]
    assert [e["name"] for e in doc["estimators"]] == ["noisy"]
    assert doc["subsets"][0]["believed_true"] == pytest.approx(list(correct[:, 1]), abs=1e-12)


def test_same_results_whatever_jobs() -> None:
    m = machine(chain="chain fuel { methane: [0.98, 0.02], n2: [0.05, 0.95] }",
                more="sensor hmm of fuel { methane: [0.8, 0.2], n2: [0.3, 0.7] } filter",
                scenarios="scenario hmm { environment { estimate fuel by hmm } }")
    for scen in ("noisy", "hmm"):
        a, b = m.simulate(scenario=scen, jobs=1), m.simulate(scenario=scen, jobs=3)
        assert same(a, b) and set(a.means) == set(b.means)


def test_runtime_filter_follows_the_forward_recursion() -> None:
    """Scripted readings through the runtime's estimator equal the two-state recursion."""
    m = machine(more="sensor hmm of fuel { methane: [0.8, 0.2], n2: [0.3, 0.7] } "
                     "filter { methane: [0.95, 0.05], n2: [0.1, 0.9] }",
                scenarios="scenario hmm { environment { estimate fuel by hmm } }")
    prog = m.with_scenario("hmm").program
    est = Estimation(prog, [0])
    k = [e.name for e in est.estimators].index("hmm")
    readings = [1, 1, 0, 1, 1, 1, 0, 0, 1]
    p = 1.0  # Pr{methane}: the machine knows the initial value
    for n, z in enumerate(readings):
        est.observe(k, np.array([z]), n)
        prior = p if n == 0 else 0.95 * p + 0.1 * (1 - p)
        like = (0.8, 0.3) if z == 0 else (0.2, 0.7)
        p = like[0] * prior / (like[0] * prior + like[1] * (1 - prior))
        assert est.belief[k][0, 0] == pytest.approx(p, abs=1e-12)
        assert est.estimate[k, 0] == (0 if p >= 0.5 else 1)


def test_event_and_subset_views() -> None:
    """e3 reads the perfect sensor, e4 the blind one; the subset takes e3's estimate."""
    text = MACHINE.format(chain="", more="", world="", scenarios="").replace(
        "event e4 {{ sees fuel".replace("{{", "{"),
        "event e4 { sees fuel estimate fuel by blind").replace(
        "event e3 { sees fuel", "event e3 { sees fuel estimate fuel by perfect").replace(
        "S -> e1 e4 }", "S -> e1 e4\n estimate S fuel from e3 }")
    res = hgdl.loads(text).simulate()
    correct = res.means["event_state_correct"]
    assert np.all(correct[:, 1] == 1.0)
    assert np.all(correct[:100, 2] == 1.0) and np.all(correct[100:, 2] == 0.0)
    assert np.all(res.means["subset_state_correct"] == 1.0)


MONITORS = types.ModuleType("state_test_monitors")


class _World:
    def __init__(self) -> None:
        self.fuel = "methane"

    def begin_task(self, state: dict[str, str], rng: np.random.Generator) -> None:
        self.fuel = state["fuel"]


def _truthful(world: _World, rng: np.random.Generator) -> str:
    return world.fuel


def _faulty(world: _World, rng: np.random.Generator, *, every: float = 3) -> str:
    if rng.random() < 1 / every:
        raise ValueError("no signal")
    return "steam" if world.fuel == "n2" else world.fuel


def _features(world: _World, rng: np.random.Generator, *, broken: float = 0) -> object:
    """Features of the fuel: its nitrogen share; ``broken``: a list instead, on the mixture."""
    if broken and world.fuel == "n2":
        return [0.2]
    return {"nitrogen": 0.2 if world.fuel == "n2" else 0.0}


def _classify(features: dict[str, float], *, threshold: float = 0.1) -> str:
    return "n2" if features["nitrogen"] > threshold else "methane"


MONITORS.features = _features  # type: ignore[attr-defined]
MONITORS.classify = _classify  # type: ignore[attr-defined]
MONITORS.World = _World  # type: ignore[attr-defined]
MONITORS.truthful = _truthful  # type: ignore[attr-defined]
MONITORS.faulty = _faulty  # type: ignore[attr-defined]


def test_monitors_see_the_world_and_their_errors_are_counted() -> None:
    sys.modules["state_test_monitors"] = MONITORS
    try:
        m = machine(more="monitor eye of fuel state_test_monitors:truthful\n"
                         "monitor bad of fuel state_test_monitors:faulty(every = 4)",
                    world="world state_test_monitors:World",
                    scenarios="scenario eye { environment { estimate fuel by eye } }\n"
                              "scenario bad { environment { estimate fuel by bad } }")
        assert np.all(m.simulate(scenario="eye").means["event_state_correct"] == 1.0)
        res = m.simulate(scenario="bad")
        (entry,) = res.to_dict()["state_estimation"]["estimators"]
        # Pr{raise} = 1/4 per call, 12 x 200 calls: 600 expected, s.e. sqrt(2400 * 3/16) = 21.2
        assert abs(entry["errors"] - 600) < 4 * 21.2
        # after the switch every call that does not raise returns 'steam': 0.75 * 12 * 100
        assert abs(entry["out_of_domain"] - 900) < 4 * math.sqrt(1200 * 3 / 16)
        # the estimate never leaves methane: after the switch the machine is wrong
        assert np.all(res.means["event_state_correct"][100:, 1] == 0.0)
    finally:
        del sys.modules["state_test_monitors"]


def test_monitor_features_go_through_its_classifier() -> None:
    """A monitor that returns features (a mapping) is read by its ``classify`` function; the
    classifier's threshold decides (above 0.2 the mixture is never read); a non-mapping is an
    error counted like a raise; the learner takes features too."""
    sys.modules["state_test_monitors"] = MONITORS
    try:
        text = ("monitor eye of fuel state_test_monitors:features(broken = {b})\n"
                "    classify state_test_monitors:classify(threshold = {t})")
        world = "world state_test_monitors:World"
        scen = "scenario eye { environment { estimate fuel by eye } }"
        m = machine(more=text.format(b=0, t=0.1), world=world, scenarios=scen)
        res = m.simulate(scenario="eye")
        assert np.all(res.means["event_state_correct"] == 1.0)
        blind = machine(more=text.format(b=0, t=0.3), world=world, scenarios=scen)
        assert np.all(blind.simulate(scenario="eye").means["event_state_correct"][100:, 1] == 0.0)
        broken = machine(more=text.format(b=1, t=0.1), world=world, scenarios=scen)
        res = broken.simulate(scenario="eye")
        (entry,) = res.to_dict()["state_estimation"]["estimators"]
        assert entry["errors"] == 12 * 100  # every call on the mixture, counted
        assert np.all(res.means["event_state_correct"][100:, 1] == 0.0)  # estimate kept
        with pytest.raises(HgdlError, match="does not accept parameter 'limit'"):
            machine(more=text.format(b=0, t=0).replace("threshold = 0", "limit = 1"),
                    world=world, scenarios=scen)
        learner = m.with_scenario("eye").learner(seed=1)
        learner.start(state={"fuel": "n2"}, readings={"eye": {"nitrogen": 0.0}})
        assert learner._estimation.estimate[0][0] == 0  # methane, as the features say
        learner = m.with_scenario("eye").learner(seed=1)
        learner.start(state={"fuel": "methane"}, readings={"eye": {"nitrogen": 0.2}})
        assert learner._estimation.estimate[0][0] == 1
        with pytest.raises(HgdlError, match="not features"):
            machine(scenarios="scenario s { environment { estimate fuel by noisy } }"
                    ).with_scenario("s").learner(seed=1).start(readings={"noisy": {"x": 1.0}})
    finally:
        del sys.modules["state_test_monitors"]


def test_results_sections_follow_the_schema() -> None:
    import json
    from pathlib import Path

    import jsonschema

    schema = json.loads((Path(__file__).resolve().parents[1] / "schemas"
                         / "results.schema.json").read_text())
    m = machine(scenarios="scenario both { environment { estimate fuel by noisy } learning { "
                          "detect cusum { threshold 3 } } }")
    doc = m.simulate(scenario="both", runs=3, iterations=150).to_dict()
    jsonschema.validate(doc, schema)
    assert "state_estimation" in doc and "change_detection" in doc


def test_classifier_is_part_of_the_learner_fingerprint(tmp_path: Path) -> None:
    """A state file saved under one classifier (path or parameters), or one way of acting on a
    filter, is refused by a machine with another: the saved estimates were formed by it."""
    sys.modules["state_test_monitors"] = MONITORS
    MONITORS.classify_again = _classify  # type: ignore[attr-defined]
    try:
        text = ("monitor eye of fuel state_test_monitors:features\n"
                "    classify state_test_monitors:{c}(threshold = {t})")
        world = "world state_test_monitors:World"
        scen = "scenario eye { environment { estimate fuel by eye } }"

        def learner_of(c: str = "classify", t: float = 0.1) -> hgdl.Machine:
            m = machine(more=text.format(c=c, t=t), world=world, scenarios=scen)
            return m.with_scenario("eye")

        saved = learner_of().learner(seed=1)
        ep = saved.start(state={"fuel": "n2"})
        for step in ep:
            step.report(success=True)
        ep.finish()
        path = tmp_path / "state.json"
        saved.save(path)
        assert learner_of().restore(path).episodes == 1  # the same classifier: accepted
        for other in (learner_of(t=0.15), learner_of(c="classify_again")):
            with pytest.raises(HgdlError, match="saved from a different machine"):
                other.restore(path)
        hmm = ("sensor hmm of fuel { methane: [0.8, 0.2], n2: [0.3, 0.7] } "
               "filter { methane: [0.95, 0.05], n2: [0.1, 0.9] }")
        filtered = "scenario hmm { environment { estimate fuel by hmm } }"
        by_mode = [machine(more=hmm + act, scenarios=filtered).with_scenario("hmm")
                   for act in ("", " act by belief")]
        by_mode[0].learner(seed=1).save(path)
        with pytest.raises(HgdlError, match="saved from a different machine"):
            by_mode[1].restore(path)
    finally:
        del sys.modules["state_test_monitors"]


def test_results_record_what_each_estimator_returned() -> None:
    """Per iteration, the frequency of each value an estimator returned: the noisy sensor
    reads n2 with probability 0.1 before the switch and 0.8 after it (12 runs x 100 task runs
    per phase, 4 binomial standard errors); the classifying monitor reads the truth."""
    res = machine().simulate(scenario="noisy")
    (entry,) = res.to_dict()["state_estimation"]["estimators"]
    freq = entry["frequency"]
    assert set(freq) == {"methane", "n2"}
    assert np.allclose(np.add(freq["methane"], freq["n2"]), 1.0)
    before, after = np.mean(freq["n2"][:100]), np.mean(freq["n2"][100:])
    assert abs(before - 0.1) < 4 * math.sqrt(0.09 / 1200)
    assert abs(after - 0.8) < 4 * math.sqrt(0.16 / 1200)
    # with one sensor seen by e3, believing the truth is reading the true value
    assert np.allclose(freq["methane"][:100], res.means["event_state_correct"][:100, 1])
    sys.modules["state_test_monitors"] = MONITORS
    try:
        m = machine(more="monitor eye of fuel state_test_monitors:features\n"
                         "    classify state_test_monitors:classify(threshold = 0.1)",
                    world="world state_test_monitors:World",
                    scenarios="scenario eye { environment { estimate fuel by eye } }")
        (entry,) = m.simulate(scenario="eye").to_dict()["state_estimation"]["estimators"]
        assert entry["frequency"]["n2"] == [0.0] * 100 + [1.0] * 100
    finally:
        del sys.modules["state_test_monitors"]


def test_implementations_give_a_monitor_and_its_classifier() -> None:
    """``implementations={"monitor:NAME": f, "classify:NAME": g}`` stands for the import paths
    (as ``"event.algorithm"`` does for algorithms): the paths are never imported, the given
    callables run; a key naming no monitor is an error."""
    calls: list[str] = []

    def eye(world: object, rng: object) -> dict[str, float]:
        calls.append("eye")
        return {"n2": 0.0}

    def classify(features: dict[str, float], threshold: float) -> str:
        calls.append("classify")
        return "n2" if features["n2"] > threshold else "methane"

    text = MACHINE.format(
        chain="", world="",
        more="monitor eye of fuel no_such_package.monitors:eye\n"
             "    classify no_such_package.monitors:classify(threshold = 0.5)",
        scenarios="scenario eye { environment { estimate fuel by eye } }")
    m = hgdl.loads(text, implementations={"monitor:eye": eye, "classify:eye": classify})
    res = m.simulate(scenario="eye", runs=2, iterations=20)
    assert calls.count("eye") == calls.count("classify") == 2 * 20
    assert np.all(res.means["event_state_correct"][:, 1] == 1.0)  # methane all along
    with pytest.raises(HgdlError, match="no monitor 'monitor:ear'"):
        hgdl.loads(text, implementations={"monitor:eye": eye, "classify:eye": classify,
                                          "monitor:ear": eye})
