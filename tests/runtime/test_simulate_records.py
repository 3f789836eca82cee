"""The records a simulation makes, with :func:`hgdl.records.record` (``Results``, ``Partial``,
``GroupsOutcome``) and :func:`hgdl.records.frozen` (the kernel's ``Library``), behave as the
dataclasses they replaced: same fields, construction, ``repr``, equality, hash (none for the
plain ones), assignment, ``dataclasses.replace`` and pickling (a twin of each class made by
``dataclasses.dataclass`` from the same fields is the reference)."""

from __future__ import annotations

import dataclasses
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hgdl
from hgdl.runtime import kernel, workers
from hgdl.runtime.accumulation import Partial
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.results import Results

FURNACE = Path(__file__).resolve().parents[2] / "examples" / "furnace.hgd"


def twin(cls: type, frozen: bool) -> type:
    """``cls`` as ``dataclasses.dataclass(frozen=frozen)`` makes it from the same fields, with
    the methods written in its body (its namespace but what the record machinery added)."""
    specs = [(f.name, f.type, dataclasses.field(default=f.default,
                                                default_factory=f.default_factory, init=f.init,
                                                repr=f.repr, hash=f.hash, compare=f.compare))
             for f in dataclasses.fields(cls)]
    made_by_class = {"__dict__", "__weakref__", "__dataclass_fields__", "__dataclass_params__",
                     "__match_args__"}
    kept = {k: v for k, v in vars(cls).items()
            if k not in made_by_class and getattr(v, "__module__", "") != "hgdl.records"
            and not (k == "__hash__" and v is None)}
    made = dataclasses.make_dataclass(cls.__name__, specs, frozen=frozen, namespace=kept)
    made.__qualname__ = cls.__qualname__
    return made


def outcome(call: Any) -> Any:
    """What ``call()`` gives, or the type of the exception it raises."""
    try:
        return call()
    except Exception as error:  # noqa: BLE001 - compared, not swallowed
        return type(error)


def assert_behaves_as_its_dataclass(obj: Any, frozen: bool) -> None:
    cls = type(obj)
    ref_cls = twin(cls, frozen)
    values = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.init}
    ref = ref_cls(**values)
    assert vars(cls)["__init__"].__module__ == "hgdl.records"  # not generated source
    assert [f.name for f in dataclasses.fields(cls)] == [f.name for f in dataclasses.fields(ref)]
    assert cls.__match_args__ == ref_cls.__match_args__
    assert repr(obj) == repr(ref)
    # by position as by keyword; a copy of the same field objects is equal, another class never
    positional = cls(*values.values())
    assert repr(positional) == repr(obj)
    assert outcome(lambda: positional == obj) == outcome(lambda: ref_cls(*values.values()) == ref)
    same, ref_same = dataclasses.replace(obj), dataclasses.replace(ref)
    assert type(same) is cls and same is not obj
    assert outcome(lambda: same == obj) == outcome(lambda: ref_same == ref)
    assert (obj == ref) is False and (obj != ref) is True
    assert outcome(lambda: hash(obj)) == outcome(lambda: hash(ref))
    assert (cls.__hash__ is None) is (not frozen)
    first = dataclasses.fields(obj)[0].name
    kept = getattr(obj, first)
    assert outcome(lambda: setattr(obj, first, kept)) == outcome(lambda: setattr(ref, first, kept))
    back = pickle.loads(pickle.dumps(obj))
    assert type(back) is cls and repr(back) == repr(obj)
    with pytest.raises(TypeError, match="missing 1 required positional argument"):
        cls()


@pytest.fixture(scope="module")
def machine() -> Any:
    return hgdl.load(FURNACE, scenario="thesis")


def test_the_results_and_the_partial_behave_as_plain_dataclasses(machine: Any) -> None:
    partial = Lockstep(machine.program, np.arange(2)).run(4)
    assert isinstance(partial, Partial) and partial.iterations == 4
    assert_behaves_as_its_dataclass(partial, frozen=False)
    assert Partial(**{f.name: getattr(partial, f.name) for f in dataclasses.fields(partial)
                      if f.name not in ("per_run", "reduced")}).per_run == {}  # the factory
    results = machine.simulate(runs=2, iterations=4, spread=False)
    assert isinstance(results, Results)
    assert_behaves_as_its_dataclass(results, frozen=False)
    assert results.extra is not Results(**{
        f.name: getattr(results, f.name) for f in dataclasses.fields(results)
        if f.name not in ("extra", "spread", "samples", "fixed_task")}).extra
    results.elapsed = 1.5  # assignable, as a plain dataclass
    assert results.elapsed == 1.5


def test_the_groups_outcome_behaves_as_a_plain_dataclass(machine: Any) -> None:
    partial = Lockstep(machine.program, np.arange(2)).run(3)
    assert_behaves_as_its_dataclass(workers.GroupsOutcome(partial, False, 0), frozen=False)
    assert_behaves_as_its_dataclass(workers.GroupsOutcome(None, True, 2), frozen=False)


def test_the_kernel_library_behaves_as_a_frozen_dataclass() -> None:
    library = kernel.Library(len, abs, min, round, max, sum)  # stand-ins for the C functions
    assert_behaves_as_its_dataclass(library, frozen=True)
    with pytest.raises(dataclasses.FrozenInstanceError):
        library.task_run = max  # type: ignore[misc]
