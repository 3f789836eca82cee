"""The optimum's records and the compiled program's classes, made with :func:`hgdl.records.frozen`,
behave as the frozen dataclasses they replaced: same fields, construction, ``repr``, equality,
hash, immutability, ``dataclasses.replace``/``asdict`` and pickling (a twin of each class made
by ``dataclasses.dataclass(frozen=True)`` from the same fields is the reference)."""

from __future__ import annotations

import dataclasses
import functools
import pickle
from pathlib import Path
from typing import Any

import pytest

from hgdl.analysis import optimum_grammar, optimum_results
from hgdl.analysis.optimum import StateOptimum, optimum
from hgdl.model.bind import analyze_file
from hgdl.model.states import command_sees
from hgdl.runtime import program

FURNACE = Path(__file__).resolve().parents[1] / "examples" / "furnace.hgd"

OPTIMUM_RECORDS = (
    optimum_results.AlgorithmValue, optimum_results.EventOptimum,
    optimum_results.ProductionValue, optimum_results.SubsetOptimum, optimum_results.TaskValue,
    optimum_results.CommandOptimum, optimum_results.EntropyTerms, optimum_results.Optimum,
)


def twin(cls: type) -> type:
    """``cls`` as ``dataclasses.dataclass(frozen=True)`` makes it: same fields (options kept),
    same properties, cached properties and ``__post_init__``."""
    specs = [(f.name, f.type, dataclasses.field(default=f.default,
                                                default_factory=f.default_factory, init=f.init,
                                                repr=f.repr, hash=f.hash, compare=f.compare))
             for f in dataclasses.fields(cls)]
    kept = {k: v for k, v in vars(cls).items()
            if isinstance(v, property | functools.cached_property) or k == "__post_init__"}
    made = dataclasses.make_dataclass(cls.__name__, specs, frozen=True, namespace=kept)
    made.__qualname__ = cls.__qualname__
    return made


def arguments(obj: Any) -> dict[str, Any]:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.init}


def outcome(call: Any) -> Any:
    """What ``call()`` gives, or the type of the exception it raises."""
    try:
        return call()
    except Exception as error:  # noqa: BLE001 - compared, not swallowed
        return type(error)


def assert_behaves_as_its_dataclass(obj: Any, *, arrays: bool = False) -> None:
    cls = type(obj)
    ref_cls = twin(cls)
    ref = ref_cls(**arguments(obj))
    assert "__init__" not in vars(cls) or vars(cls)["__init__"].__module__ == "hgdl.records"
    assert [f.name for f in dataclasses.fields(cls)] == [f.name for f in dataclasses.fields(ref)]
    assert cls.__match_args__ == ref_cls.__match_args__
    assert repr(obj) == repr(ref)
    # a copy with the same field objects is equal; another class never is
    same, ref_same = dataclasses.replace(obj), dataclasses.replace(ref)
    assert type(same) is cls and same is not obj
    assert (same == obj) is (ref_same == ref) is True
    assert (obj == ref) is False and (obj != ref) is True
    assert outcome(lambda: hash(obj)) == outcome(lambda: hash(ref))
    first = dataclasses.fields(obj)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj, first, None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        delattr(obj, first)
    if not arrays:  # a record holding arrays compares them element-wise (as a dataclass does)
        assert dataclasses.asdict(obj) == dataclasses.asdict(ref)
    back = pickle.loads(pickle.dumps(obj))
    assert type(back) is cls and repr(back) == repr(obj)
    if not arrays:
        assert back == obj
        assert outcome(lambda: hash(back)) == outcome(lambda: hash(obj))


@pytest.fixture(scope="module")
def machine() -> Any:
    return analyze_file(FURNACE)


def test_the_records_of_the_optimum_behave_as_frozen_dataclasses(machine: Any) -> None:
    o = optimum(machine, scenario="thesis")
    event, subset, command = o.events[0], o.subsets[0], o.commands[0]
    assert command.optimal_task is not None
    records = [o, event, event.algorithms[0], subset, subset.productions[0], command,
               command.tasks[0], command.optimal_task, *o.machine_entropy]
    assert {type(r) for r in records} == set(OPTIMUM_RECORDS)
    for record in records:
        assert_behaves_as_its_dataclass(record)
    assert o.machine_entropy[0].total == twin(optimum_results.EntropyTerms)(
        **arguments(o.machine_entropy[0])).total
    # to_json reads them through dataclasses.asdict
    assert o.to_json()["events"][0]["event"] == event.event


def test_the_grammar_of_one_state_behaves_as_a_frozen_dataclass(machine: Any) -> None:
    states = StateOptimum(machine, "thesis")
    command = machine.commands[0]
    variables = command_sees(machine, command)
    key = tuple(machine.environment.variable(v).values[0] for v in variables)
    grammar = optimum_grammar.state_grammar(machine, command, states.table, variables, key)
    assert grammar.index == {p.id: p for p in grammar.productions}  # made by __post_init__
    assert_behaves_as_its_dataclass(grammar)
    assert_behaves_as_its_dataclass(states.table)


def test_the_compiled_program_and_its_stages_behave_as_frozen_dataclasses(machine: Any) -> None:
    prog = program.compile_machine(machine, "thesis")
    owner = program._Owner("e1", (), prog.settings.learning, ((0.0, 1.0, 0.5, 1.0),))
    assert_behaves_as_its_dataclass(owner)
    for obj in (prog, prog.bottom, prog.top):
        assert_behaves_as_its_dataclass(obj, arrays=True)
    # cached properties are computed once and survive pickling; replace starts afresh
    assert prog.bottom.actions is prog.bottom.actions
    start = prog.initial_state
    again = pickle.loads(pickle.dumps(prog))
    assert list(vars(again)["initial_state"]) == list(start)  # pickled with the instance
    assert list(vars(again.bottom)["actions"]) == list(prog.bottom.actions)
    reseeded = prog.with_seed(7)
    assert reseeded.seed == 7 and prog.seed != 7 and reseeded.bottom is prog.bottom
    assert "actions" not in vars(program.Stage(**arguments(prog.bottom)))
