"""Sensors, filters, monitors, estimates and detectors in the language: bound and checked."""

from __future__ import annotations

import pytest

from hgdl.errors import HgdlSemanticError
from hgdl.model.bind import bind_text
from hgdl.model.observation import Monitor, Sensor

BASE = """machine m "a machine"
environment {{
    lights in {{on, off}} = on
    {chain}
    {env}
}}
{learning}
event e1 {{ sees lights {event} algorithm a {{ cost 0.1 reliability {{ on: 0.9, off: 0.5 }} }}
           algorithm b {{ cost 0.2 reliability 0.7 }} }}
event e2 {{ algorithm c {{ cost 0 reliability 0.9 }} }}
command c {{ S -> e1 A
             A -> e2
             {command} }}
{scenario}
"""


def text(env: str = "", chain: str = "", event: str = "", command: str = "",
         learning: str = "", scenario: str = "") -> str:
    return BASE.format(env=env, chain=chain, event=event, command=command, learning=learning,
                       scenario=scenario)


def errors(source: str) -> list[str]:
    with pytest.raises(HgdlSemanticError) as info:
        bind_text(source, "m.hgd")
    return [f"{d.span.line}:{d.span.column}: {d.message}" if d.span else d.message
            for d in info.value.diagnostics]


SENSOR = "sensor camera of lights { on: [0.9, 0.1], off: [0.2, 0.8] }"


def test_sensor_filter_and_estimates_are_bound() -> None:
    chain = "chain lights { on: [0.99, 0.01], off: [0.0, 1.0] }"
    env = (SENSOR + "\n sensor hmm of lights { on: [0.9, 0.1], off: [0.2, 0.8] } filter"
           "\n sensor own of lights { on: [1, 0], off: [0, 1] } filter { on: [0.9, 0.1], "
           "off: [0.1, 0.9] }\n estimate lights by camera")
    machine = bind_text(text(env, chain, event="estimate lights by hmm",
                             command="estimate S lights from e1",
                             scenario="scenario s { environment { estimate lights by own } }"),
                        "m.hgd")
    env_ = machine.environment
    camera, hmm, own = env_.estimators
    assert isinstance(camera, Sensor) and camera.confusion == ((0.9, 0.1), (0.2, 0.8))
    assert camera.model is None and not camera.perfect
    assert hmm.model == ((0.99, 0.01), (0.0, 1.0))  # the variable's declared chain
    assert isinstance(own, Sensor) and own.model == ((0.9, 0.1), (0.1, 0.9)) and own.perfect
    assert env_.estimates == (("lights", "camera"),)
    assert machine.event("e1").estimates == {"lights": "hmm"}
    assert machine.subset_estimates == {("c", "S"): {"lights": "e1"}}
    assert machine.scenario("s").estimates == (("lights", "own"),)


def test_monitor_is_resolved() -> None:
    env = "monitor eye of lights hgdl.plants.robot.monitors:spot_level(threshold = 3)"
    machine = bind_text(text(env), "m.hgd")
    (eye,) = machine.environment.estimators
    assert isinstance(eye, Monitor) and eye.parameters == {"threshold": 3.0}


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"env": "sensor s of lights { on: [0.9, 0.2], off: [0.2, 0.8] }"},
         "5:26: row 'on' of the confusion table of sensor 's' sums to 1.1, not 1"),
        ({"env": "sensor s of lights { on: [0.9, 0.1], dark: [0.2, 0.8] }"},
         "5:42: 'dark' is not a value of 'lights'"),
        ({"env": "sensor s of lights { on: [0.9, 0.1] }"},
         "5:5: the confusion table of sensor 's' is not square: no row for 'off'"),
        ({"env": "sensor s of lights { on: [0.9, 0.1], off: [0.2, 0.8] } filter"},
         "5:5: sensor 's' filters 'lights', which has no Markov chain: declare 'chain lights"),
        ({"env": SENSOR + " act by belief"},
         "5:72: sensor 'camera' acts by its belief, but it keeps none: 'act by belief' needs "
         "'filter'"),
        ({"env": SENSOR + " filter { on: [0.9, 0.1], off: [0.1, 0.9] } act by beleif"},
         "act by must be 'most_probable' or 'belief', not 'beleif' (did you mean 'belief'?)"),
        ({"env": "sensor s of light { on: [0.9, 0.1], off: [0.2, 0.8] }"},
         "5:17: unknown state variable 'light' (did you mean 'lights'?)"),
        ({"env": SENSOR + " estimate lights by camra"},
         "5:84: unknown estimator 'camra' (did you mean 'camera'?)"),
        ({"env": SENSOR, "event": "estimate lights by cam"},
         "8:43: unknown estimator 'cam' (did you mean 'camera'?)"),
        ({"env": "monitor eye of lights hgdl.plants.robot.monitors:no_such"},
         "5:27: 'hgdl.plants.robot.monitors:no_such': module 'hgdl.plants.robot.monitors' "
         "has no attribute 'no_such'"),
        ({"env": SENSOR, "command": "estimate A lights from e2"},
         "event 'e2' does not see 'lights'"),
        ({"env": SENSOR, "command": "estimate A lights from e1"},
         "event 'e1' is not in the productions of subset 'A' (its events: e2)"),
        ({"env": SENSOR, "scenario": "scenario x { environment { " + SENSOR + " } }"},
         "a scenario cannot declare estimators ('camera')"),
        ({"learning": "learning { detect page_hinkly { threshold 3 } }"},
         "unknown change detector 'page_hinkly' (did you mean 'page_hinkley'?)"),
        ({"learning": "learning { detect cusum { delta 0.1 } }"},
         "detector cusum needs a 'threshold' (the alarm level)"),
        ({"learning": "learning { detect page_hinkley { threshold 3 warmup 4 } }"},
         "detector page_hinkley has no parameter 'warmup'"),
        ({"learning": "learning { detect cusum { threshold -1 } }"},
         "parameter 'threshold' of detector cusum must be > 0 and finite, not -1"),
        ({"learning": "learning { detect cusum { threshold 2 } restart some }"},
         "'some'"),
    ],
)
def test_bad_estimation_is_located(kwargs: dict[str, str], message: str) -> None:
    found = errors(text(**kwargs))
    assert any(message in f for f in found), found


def test_event_must_see_what_it_estimates() -> None:
    source = text(SENSOR).replace("event e2 {", "event e2 { estimate lights by camera")
    assert any("event 'e2' does not see 'lights'" in f for f in errors(source))


def test_detector_is_bound_per_event() -> None:
    machine = bind_text(text(learning="learning { detect cusum { delta 0.05 threshold 4 "
                                      "warmup 10 } restart all }"), "m.hgd")
    det = machine.learning.detector
    assert det is not None and (det.method, det.delta, det.threshold, det.warmup) == (
        "cusum", 0.05, 4.0, 10)
    assert det.reset_probabilities


def test_sensor_acts_by_what_the_file_says() -> None:
    model = " filter { on: [0.9, 0.1], off: [0.1, 0.9] }"
    for clause, act in (("", "most_probable"), (" act by most_probable", "most_probable"),
                        (" act by belief", "belief")):
        machine = bind_text(text(SENSOR + model + clause), "m.hgd")
        (camera,) = machine.environment.estimators
        assert isinstance(camera, Sensor) and camera.act == act


def test_subset_detector_must_restart_something() -> None:
    """Under indirect reinforcement a subset's productions have no estimates of their own
    (5.23): ``detect`` there must restart its probabilities (or the subset reinforce
    directly), under every scenario."""
    detect = "learning A {{ {r} detect cusum {{ threshold 4 }} {a} }}"
    found = errors(text(command=detect.format(r="", a="")))
    assert any("detect in subset 'A' of command 'c' restarts its estimates, "
               "but under indirect reinforcement its productions' estimates are its events'"
               in f for f in found), found
    assert found[0].startswith("13:28:"), found  # at the subset's detect
    for ok in (detect.format(r="", a="restart all"),
               detect.format(r="reinforcement direct", a="")):
        machine = bind_text(text(command=ok), "m.hgd")
        assert machine.subset_learning_overrides[("c", "A")]["detector"].threshold == 4.0
    scenario = "scenario s { learning { reinforcement indirect } }"
    found = errors(text(command=detect.format(r="", a=""), scenario=scenario,
                        learning="learning { reinforcement direct }"))
    assert any("under indirect reinforcement under scenario 's'" in f for f in found), found
