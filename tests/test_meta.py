"""Meta-test: every setting key of the language, every registered scheme and every environment
block changes a simulation (after python-control's kwargs_test): nothing is accepted and ignored.

The keys are read from the grammar itself, so a key added to ``grammars/hgd.lark`` without a
variant here fails :func:`test_every_grammar_key_has_a_variant`.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import hgdl
from hgdl.schemes import registry

GRAMMAR = (Path(__file__).resolve().parents[1] / "grammars" / "hgd.lark").read_text()

BASE = """
machine meta
environment {{
    light in {{bright, dim}} = bright
    {env}
}}
learning {{ {learning} }}
simulation {{ {sim} }}
event find f {{
    sees light
    algorithm a1 {{ cost 0.1  reliability {{ bright: 0.9, dim: 0.5 }}  prior 0.6 confidence 3 }}
    algorithm a2 {{ cost 0.2  reliability {{ bright: 0.8, dim: 0.85 }}  prior 0.9 confidence 3 }}
}}
event pick p {{
    algorithm b1 {{ cost 0  reliability 0.7 }}
    algorithm b2 {{ cost 0  reliability 0.9 }}
}}
command c {{
    S -> find A  [0.5]
    S -> A       [0.5]
    A -> pick    [0.5]
    A ->         [0.5]
    {command}
}}
{world}
{scenario}
"""

SCHEDULE = "schedule { at 20: light = dim }"
DETECTOR = "page_hinkley { delta 0.05 threshold 1 }"
SENSOR = "sensor s of light { bright: [0.8, 0.2], dim: [0.2, 0.8] }"
WORLD = "world tests.meta_monitors:World"
MONITOR = "monitor eye of light tests.meta_monitors:truthful"
FILTERED = SENSOR + " filter { bright: [0.9, 0.1], dim: [0.1, 0.9] }"

#: key -> (base fields, variant fields): the variant differs from its base by that key alone
VARIANTS: dict[str, tuple[dict[str, str], dict[str, str]]] = {
    "reinforcement": ({}, {"learning": "reinforcement direct"}),
    "acceleration": ({}, {"learning": "acceleration fu"}),
    "priors": ({}, {"learning": "priors yes"}),
    "empty_reliability": ({}, {"learning": "empty_reliability 0.05"}),
    "forgetting.reliability": ({}, {"learning": "forgetting { reliability 0.9 }"}),
    "forgetting.algorithm": ({}, {"learning": "forgetting { algorithm 0.9 }"}),
    # forgetting acts only when the winner changes (a constant delta gives the same weighted
    # mean whatever lambda): here the empty production (R 0.9) overtakes `pick` as pick's
    # estimate falls from 1 to about 0.8
    "forgetting.production": (
        {"learning": "empty_reliability 0.9"},
        {"learning": "empty_reliability 0.9  forgetting { production 0.9 }"},
    ),
    "runs": ({}, {"sim": "runs 5  iterations 60  seed 1"}),
    "iterations": ({}, {"sim": "runs 4  iterations 61  seed 1"}),
    "seed": ({}, {"sim": "runs 4  iterations 60  seed 2"}),
    "scheme": ({}, {"learning": "scheme ucb1"}),
    "bottom_scheme": ({}, {"learning": "bottom_scheme ucb1"}),
    "top_scheme": ({}, {"learning": "top_scheme ucb1"}),
    "environment.schedule": ({}, {"env": SCHEDULE}),
    "environment.chain": ({}, {"env": "chain light { bright: [0.7, 0.3], dim: [0.4, 0.6] }"}),
    "environment.observed": ({"env": SCHEDULE}, {"env": SCHEDULE + "  observed yes"}),
    # change detection: an alarm restarts the automaton's estimates (restart all: also its
    # probabilities)
    "detect": ({"env": SCHEDULE}, {"env": SCHEDULE, "learning": f"detect {DETECTOR}"}),
    "detect.restart": ({"env": SCHEDULE, "learning": f"detect {DETECTOR}"},
                       {"env": SCHEDULE, "learning": f"detect {DETECTOR} restart all"}),
    # a production subset's own detector (its task verdicts; restart all: (5.23) takes the
    # events' estimates under indirect reinforcement)
    "subset.detect": ({"env": SCHEDULE},
                      {"env": SCHEDULE,
                       "command": f"learning S {{ detect {DETECTOR} restart all }}"}),
    # acting by the filter's belief instead of its most probable value
    "environment.sensor.act": ({"env": f"{SCHEDULE}  {FILTERED}  estimate light by s"},
                               {"env": f"{SCHEDULE}  {FILTERED} act by belief  "
                                       "estimate light by s"}),
    "environment.sensor": ({"env": SCHEDULE},
                           {"env": f"{SCHEDULE}  {SENSOR}  estimate light by s"}),
    "environment.estimate": ({"env": f"{SCHEDULE}  {SENSOR}"},
                             {"env": f"{SCHEDULE}  {SENSOR}  estimate light by s"}),
    "environment.monitor": ({"env": SCHEDULE, "world": WORLD},
                            {"env": f"{SCHEDULE}  {MONITOR}  estimate light by eye",
                             "world": WORLD}),
    "environment.initial": (
        {"scenario": "scenario s { simulation { seed 1 } }"},
        {"scenario": "scenario s { environment { initial light = dim } }"},
    ),
}


def _grammar_keys() -> set[str]:
    keys: set[str] = set()
    for rule, prefix in (("setting_key", ""), ("forgetting_key", "forgetting."),
                         ("simulation_key", ""), ("scheme_key", "")):
        body = re.search(rf"^!{rule}: (.*)$", GRAMMAR, re.M)
        assert body, rule
        keys.update(prefix + k for k in re.findall(r'"(\w+)"', body.group(1)))
    learning = re.search(r"^_learning_item: (.*)$", GRAMMAR, re.M)
    assert learning
    keys.update(k for k in learning.group(1).replace(" ", "").split("|")
                if k not in ("setting", "forgetting", "scheme_setting"))
    if re.search(r'^detect: .*"restart"', GRAMMAR, re.M):
        keys.add("detect.restart")
    if re.search(r"^subset_learning: ", GRAMMAR, re.M) and "detect" in keys:
        keys.add("subset.detect")
    if re.search(r"^sensor_act: ", GRAMMAR, re.M):
        keys.add("environment.sensor.act")
    env = re.search(r"^_env_item: (.*)$", GRAMMAR, re.M)
    assert env
    keys.update(f"environment.{k}" for k in env.group(1).replace(" ", "").split("|")
                if k != "variable")
    return keys


def _results(fields: dict[str, str]) -> dict[str, object]:
    values = {"env": "", "learning": "", "sim": "runs 4  iterations 60  seed 1",
              "scenario": "", "world": "", "command": ""} | fields
    machine = hgdl.loads(BASE.format(**values), scenario="s" if values["scenario"] else None)
    doc = machine.simulate().to_dict()
    return {k: doc[k] for k in ("runs", "iterations", "seed", "productions", "algorithms",
                                "success_rate", "task_cost_function", "tasks")}


def test_every_grammar_key_has_a_variant() -> None:
    assert _grammar_keys() == set(VARIANTS)


@pytest.mark.parametrize("key", sorted(VARIANTS))
def test_the_key_changes_the_simulation(key: str) -> None:
    base, variant = VARIANTS[key]
    assert _results(variant) != _results(base)


def test_schemes_other_than_the_default_are_registered() -> None:
    assert len(registry.names()) > 1  # the next test must not be empty


@pytest.mark.parametrize("name", [n for n in registry.names() if n != registry.DEFAULT])
def test_every_registered_scheme_changes_the_simulation(name: str) -> None:
    for key in ("bottom_scheme", "top_scheme"):
        assert _results({"learning": f"{key} {name}"}) != _results({})
