"""Change detection in the runtime: restarts from the priors, delays and false alarms."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import hgdl
from hgdl.runtime.detection import Detection
from hgdl.runtime.hlsa import HLSA

TEXT = """machine m "detects the switch"
environment {{
    fuel in {{methane, n2}} = methane
    schedule {{ at 150: fuel = n2 }}
    observed no
}}
learning {{ {learning} }}
simulation {{ runs 40 iterations 300 seed 2 }}
event e3 {{ sees fuel
    algorithm a31 {{ cost 0 reliability {{ methane: 0.95, n2: 0.30 }} prior 0.8 confidence 4 }}
    algorithm a32 {{ cost 0 reliability {{ methane: 0.60, n2: 0.90 }} }} }}
command run {{ S -> e3 }}
"""


def test_alarm_restarts_estimates_and_optionally_probabilities() -> None:
    for restart, probabilities_restart in (("", False), ("restart all", True)):
        m = hgdl.loads(TEXT.format(
            learning="priors yes detect page_hinkley { delta 0 threshold 0.9 } " + restart))
        prog = m.program
        h = HLSA(prog, 2)
        det = Detection(prog, h.bottom, 2)
        runs, a = np.array([0, 1]), np.array([0, 0])
        for y in (1.0, 1.0, 1.0):
            h.update_event(runs, a, np.array([0, 0]), np.array([y, y]))
            det.observe(0, runs, a, np.array([y, y]))
        # run 0 fails twice: running means 3/4 then 3/5, m- = -0.75 then -1.35 (max 0):
        # 0.75 < 0.9, then 1.35 > 0.9, an alarm at the second failure
        for y0 in (0.0, 0.0):
            h.update_event(runs, a, np.array([0, 0]), np.array([y0, 1.0]))
            det.observe(7, runs, a, np.array([y0, 1.0]))
        assert det.alarms[:, 0].tolist() == [1, 0]
        assert h.bottom.state["reliability"][0, 0].tolist() == [0.8, 1.0]  # the priors again
        assert h.bottom.state["observations"][0, 0].tolist() == [0.0, 0.0]
        # run 1 went on: (6.10) with five successes, R0 = 0.8, W = 4
        assert abs(h.bottom.state["reliability"][1, 0, 0] - (5 + 0.8 * 4) / 9) < 1e-12
        assert h.bottom.state["observations"][1, 0, 0] == 5
        if probabilities_restart:
            assert h.bottom.state["p"][0, 0].tolist() == [0.5, 0.5]
            assert h.bottom.state["updates"][0, 0] == 0
        else:
            assert not np.array_equal(h.bottom.state["p"][0, 0], [0.5, 0.5])
            assert h.bottom.state["updates"][0, 0] == 5
        assert det.false_alarms.tolist() == [1, 0]  # before the switch at 150


def test_simulation_reports_delay_and_false_alarms() -> None:
    m = hgdl.loads(TEXT.format(
        learning="detect cusum { delta 0.1 threshold 4 warmup 20 } restart all"))
    res = m.simulate()
    doc = res.to_dict()["change_detection"]
    (switch,) = doc["switches"]
    assert switch["switch"] == 150
    # after the switch the best algorithm's success falls from 0.95 to 0.30: a run misses it
    # only when a false alarm shortly before the switch puts the warm-up (20 outcomes) across
    # it, so the reference mean already mixes both states; with about 3 false alarms per 1000
    # tasks that is a few per cent of the runs
    assert switch["detected_runs"] >= 36
    assert 0 < switch["delay"]["mean"] < 40
    assert doc["false_alarms_per_1000_tasks"] is not None
    assert len(doc["alarms_per_run"]) == 300
    none = hgdl.loads(TEXT.format(learning="")).simulate()
    assert "change_detection" not in none.to_dict()


SUBSETS = """machine m "detects the switch in its productions"
environment {{
    fuel in {{methane, n2}} = methane
    schedule {{ at 150: fuel = n2 }}
    observed no
}}
simulation {{ runs 40 iterations 300 seed 2 }}
event e1 {{ sees fuel algorithm a11 {{ cost 0 reliability {{ methane: 0.95, n2: 0.30 }} }} }}
event e2 {{ sees fuel algorithm a21 {{ cost 0 reliability {{ methane: 0.60, n2: 0.90 }} }} }}
command run {{ S -> e1
               S -> e2
               learning S {{ {learning} }} }}
"""


def test_subset_alarm_restarts_its_automaton() -> None:
    """A detector on the subset's automaton sees each task verdict; on an alarm the
    production's own estimates (direct reinforcement) restart from no observations, and with
    ``restart all`` its probabilities from p(0) and its update count from 0."""
    for restart, probabilities_restart in (("", False), ("restart all", True)):
        m = hgdl.loads(SUBSETS.format(
            learning="reinforcement direct detect page_hinkley { delta 0 threshold 0.9 } "
                     + restart))
        prog = m.program
        h = HLSA(prog, 2)
        bottom = Detection(prog, h.bottom, 2)
        det = Detection(prog, h.top, 2, "top")
        # one detector, for the subset's automaton in each macro-state
        assert not bottom.active and det.active and det.of.tolist() == [0, 0]
        runs, a, k = np.array([0, 1]), np.array([0, 0]), np.array([0, 0])
        for y in (1.0, 1.0, 1.0):
            h.update_subset(runs, a, k, np.array([y, y]))
            det.observe(0, runs, a, np.array([y, y]))
        # the same stream as the events' test: the alarm at run 0's second failure
        for y0 in (0.0, 0.0):
            h.update_subset(runs, a, k, np.array([y0, 1.0]))
            det.observe(160, runs, a, np.array([y0, 1.0]))
        assert det.alarms[:, 0].tolist() == [1, 0]
        assert h.top.state["observations"][0, 0].tolist() == [0.0, 0.0]
        assert h.top.state["observations"][1, 0].tolist() == [5.0, 0.0]
        if probabilities_restart:
            assert h.top.state["p"][0, 0].tolist() == [0.5, 0.5]
            assert h.top.state["updates"][0, 0] == 0
        else:
            assert not np.array_equal(h.top.state["p"][0, 0], [0.5, 0.5])
            assert h.top.state["updates"][0, 0] == 5
        assert det.false_alarms.tolist() == [0, 0] and det.first_alarm[:, 0].tolist() == [160, -1]


def test_subset_detection_in_simulation_and_learner(tmp_path: Path) -> None:
    m = hgdl.loads(SUBSETS.format(
        learning="detect cusum { delta 0.1 threshold 4 warmup 20 } restart all"))
    res = m.simulate()
    doc = res.to_dict()
    assert "change_detection" not in doc  # the events' automata are not watched
    import jsonschema

    schema = json.loads((Path(__file__).resolve().parents[1] / "schemas"
                         / "results.schema.json").read_text())
    jsonschema.validate(doc, schema)
    det = doc["subset_change_detection"]
    (switch,) = det["switches"]
    # task success falls from about 0.95 (the automaton has learned e1) to 0.30 or 0.90:
    # most runs detect it
    assert switch["detected_runs"] >= 30 and 0 < switch["delay"]["mean"] < 60
    assert len(det["alarms_per_run"]) == 300 and det["alarms_per_run"][-1] > 0
    assert res.means["subset_detector_alarms"].shape == (300, 2)  # per top automaton
    assert any("change detection of the subsets' automata" in line
               for line in res.summary().splitlines())
    jobs = m.simulate(jobs=3)
    assert np.array_equal(jobs.means["subset_detector_alarms"],
                          res.means["subset_detector_alarms"])
    # on-line: the task verdicts feed the detector, saved and restored exactly
    def drive(learner: hgdl.Learner, episodes: range) -> None:
        for n in episodes:
            ep = learner.start()
            for step in ep:  # the tasks succeed, then fail from episode 30
                step.report(success=n < 30)
            ep.finish()
    whole = m.learner(seed=3)
    drive(whole, range(80))
    first = m.learner(seed=3)
    drive(first, range(40))
    path = tmp_path / "state.json"
    first.save(path)
    resumed = m.restore(path)
    drive(resumed, range(40, 80))
    assert resumed.snapshot() == whole.snapshot()
    assert np.array_equal(whole._subset_detection.alarms, resumed._subset_detection.alarms)
    assert whole._subset_detection.alarms.sum() > 0


def test_machine_level_detection_watches_the_events_only() -> None:
    m = hgdl.loads(TEXT.format(learning="detect cusum { threshold 4 }"))
    assert Detection(m.program, HLSA(m.program, 1).top, 1, "top").active is False
