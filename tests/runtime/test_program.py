"""Compiling a model: automata per state, and how scenario and local learning settings combine."""

from pathlib import Path

import pytest

from hgdl.model.bind import analyze_file
from hgdl.runtime.program import compile_machine
from tests.runtime.test_subset_series import CHAINS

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


EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.hgd"))
# the machine of tests/runtime/test_subset_series.py (six variables, events seeing one or two,
# productions of one to three events) with its variables seen in another order
PERMUTED = CHAINS.replace("sees v1, v3", "sees v3, v1").replace("sees v2, v4", "sees v4, v2")


@pytest.mark.parametrize("source", [*EXAMPLES, PERMUTED],
                         ids=lambda s: getattr(s, "name", "chains"))
def test_top_event_automata_are_each_production_s_events_in_the_automaton_s_state(source):
    """(5.1)-(5.5): slot k, position l of top automaton a reads the event automaton of the
    l-th event of its k-th production in a full state of a's macro-state (the first one found
    by enumerating the full states), -1 past the production's events or slots; the rows made
    for some automata (as a wide machine's are) are the whole table's."""
    import numpy as np

    from hgdl.model.bind import bind_file, bind_text

    program = compile_machine(bind_file(source) if isinstance(source, Path) else bind_text(source))
    at, kt = program.top.mask.shape
    expected = np.full((at, kt, program.production_events.shape[1]), -1)
    for nt, row in enumerate(program.subset_automaton):
        for state, a in enumerate(row.tolist()):
            if a < 0 or (expected[a] != -1).any():
                continue
            for k, pid in enumerate(program.subset_productions[nt].tolist()):
                for l, e in enumerate(program.production_events[pid].tolist() if pid >= 0 else []):
                    if e >= 0:
                        expected[a, k, l] = program.event_automaton[e, state]
    np.testing.assert_array_equal(program.top_event_automata, expected)
    some = np.arange(at)[::-2]
    program.__dict__["_top_events_small"] = False  # made for the automata asked, not looked up
    np.testing.assert_array_equal(program.top_event_automata_of(some), expected[some])
    np.testing.assert_array_equal(program.top_event_automata_of(int(some[0])), expected[some[0]])
    np.testing.assert_array_equal(program.top_event_automata_of(np.array(some[0])),
                                  expected[some[0]])  # a 0-d array: one automaton too
    np.testing.assert_array_equal(program.top_event_automata_of(slice(1, None)), expected[1:])
