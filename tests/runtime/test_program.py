"""Compiling a model: automata per state, and how scenario and local learning settings combine."""

from pathlib import Path

from hgdl.model.bind import analyze_file
from hgdl.runtime.program import compile_machine

GOOD = Path(__file__).resolve().parents[1] / "models" / "good" / "robot.hgd"


def automaton(stage, name):
    return [i for i, n in enumerate(stage.names) if n == name]


def test_scenario_settings_reach_subsets_with_their_own_overrides():
    """A scenario replaces the machine's settings; a subset's own block wins field by field."""
    model = analyze_file(GOOD)
    plain = compile_machine(model)
    (b,) = automaton(plain.top, "grab_strut/B")
    assert plain.top.forgetting_probability[b] == 0.99  # learning B { ... }
    assert not plain.direct[b]
    direct = compile_machine(model, "direct")
    assert direct.direct[b]  # the scenario's reinforcement reaches subset B ...
    assert direct.top.forgetting_probability[b] == 0.99  # ... which keeps its own forgetting
    off = compile_machine(model, "lights_off")
    assert off.top.forgetting_probability[b] == 0.99
    (s_on, s_off) = automaton(off.top, "grab_strut/S")
    assert off.top.forgetting_probability[s_on] == 0.98


def test_one_bottom_automaton_per_state_an_event_sees():
    prog = compile_machine(analyze_file(GOOD))
    assert [prog.bottom.state_labels[i] for i in automaton(prog.bottom, "e3")] == [
        "lights=on", "lights=off"]
    assert [prog.bottom.state_labels[i] for i in automaton(prog.bottom, "e1")] == [None]
    assert [prog.top.state_labels[i] for i in automaton(prog.top, "grab_strut/S")] == [
        "lights=on", "lights=off"]


def test_production_automata_are_the_distinct_automata_of_its_subset_in_order():
    import numpy as np

    prog = compile_machine(analyze_file(GOOD), "lights_off")
    seen = 0
    for pid in range(len(prog.production_subset)):
        row = prog.subset_automaton[prog.production_subset[pid]]
        slot = int(prog.production_slot[pid])
        expected = tuple((int(a), slot) for a in np.unique(row))
        got = prog.production_automata(pid)
        assert got == expected and all(type(a) is int for a, _ in got)
        seen += len(got) > 1
    assert seen  # some production has an automaton per macro-state
