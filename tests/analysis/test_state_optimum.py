"""The optimum in the states asked for (StateOptimum) is the whole optimum's, record for record."""

from pathlib import Path

import pytest

import hgdl
from hgdl.analysis.optimum import StateOptimum, optimum
from hgdl.errors import HgdlError
from hgdl.model.states import command_sees, state_keys, subset_sees

from .machines import furnace, robot

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.hgd"))


def _models():
    yield from ((p.stem, lambda p=p: hgdl.load(p).model) for p in EXAMPLES if p.stem != "robot")
    yield "robot-tables", lambda: robot()
    yield "robot-direct", lambda: robot("direct")
    yield "furnace-tables", furnace


def _cases():
    for name, make in _models():
        for scenario in [None, *(s.name for s in make().scenarios)]:
            yield pytest.param(make, scenario, id=f"{name}-{scenario}")


@pytest.mark.parametrize(("make", "scenario"), list(_cases()))
def test_every_state_gives_the_whole_optimums_records(make, scenario):
    model = make()
    try:
        whole = optimum(model, scenario=scenario)
    except HgdlError:
        with pytest.raises(HgdlError):
            StateOptimum(model, scenario=scenario)
        return
    local = StateOptimum(model, scenario=scenario)
    env = model.environment
    checked = 0
    for event in whole.events:
        assert local.event(event.event, event.state) == event
    for command in model.commands:
        variables = command_sees(model, command)
        for key in state_keys(env, variables):
            values = dict(zip(variables, key, strict=True))
            assert local.command(command.name, values) == whole.command(
                command.name, next(c.state for c in whole.commands
                                   if c.command == command.name and c.key == key))
            checked += 1
    for sub in whole.subsets:
        sees = subset_sees(model, sub.command, sub.premise)
        if sub.reinforcement == "direct" and len(sub.key) != len(sees):
            continue  # analysed per state of the command's variables, as is the whole optimum
        if sub.reinforcement == "direct":
            sees = command_sees(model, next(c for c in model.commands if c.name == sub.command))
        values = dict(zip(sees, sub.key, strict=True))
        assert local.subset(sub.command, sub.premise, sees, values) == sub
        checked += 1
    assert checked >= len(model.commands)


def test_derivations_that_underflow_are_not_enumerated():
    """``S -> e0 S [0.5] | e0 [0.5]``: with a small bound every task is listed as without the
    probabilities; with a large one the enumeration stops where 0.5**k underflows (k > 1074)
    and the optimum (S -> e0 alone) gives 0, not at the bound or MAX_TASKS."""
    import sys

    from hgdl.analysis.optimum_grammar import MAX_TASKS, enumerate_tasks, solve_policy
    from hgdl.model.bind import bind_text
    from hgdl.model.settings import effective_settings

    sys.path.insert(0, str(EXAMPLES[0].parents[1] / "bench"))
    import generated

    for bound, longest in ((10, 10), (10000, 1074)):
        machine = bind_text(generated.recursive(bound))
        state = StateOptimum(machine)
        command = machine.commands[0]
        from hgdl.analysis.optimum_grammar import state_grammar

        g = state_grammar(machine, command, state.table, (), ())
        initial = {i: machine.productions[i].probability for i in command.productions}
        learning = {p.premise: effective_settings(machine).subset_learning[(command.name,
                                                                            p.premise)]
                    for p in machine.productions}
        policy, _, _ = solve_policy(g, learning, initial)
        tasks, truncated = enumerate_tasks(g, initial, policy)
        assert max(len(t) for t, _ in tasks) == longest < MAX_TASKS
        assert truncated  # by the bound, or by the underflow
        if bound == 10:
            assert (tasks, truncated) == enumerate_tasks(g)
