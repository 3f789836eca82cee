"""``hgdl.records.frozen`` gives the classes ``dataclass(frozen=True)`` gives."""

from __future__ import annotations

import dataclasses
import pickle
import types
from typing import Any, ClassVar

import pytest

from hgdl import records
from hgdl.records import frozen


@frozen
class Point:
    """A point."""

    x: float
    y: float = 0.0
    tags: tuple[str, ...] = ()
    notes: dict[str, str] = dataclasses.field(default_factory=dict, compare=False, repr=False)


@dataclasses.dataclass(frozen=True)
class Reference:
    x: float
    y: float = 0.0
    tags: tuple[str, ...] = ()
    notes: dict[str, str] = dataclasses.field(default_factory=dict, compare=False, repr=False)


def test_same_construction_repr_equality_and_hash_as_a_frozen_dataclass() -> None:
    for args, kwargs in [((1.0,), {}), ((1.0, 2.0), {}), ((), {"x": 3.0, "tags": ("a",)}),
                         ((1.0,), {"y": 5.0, "notes": {"k": "v"}})]:
        ours, ref = Point(*args, **kwargs), Reference(*args, **kwargs)
        assert repr(ours).replace("Point", "Reference") == repr(ref)
        assert hash(ours) == hash(ref)
        assert dataclasses.astuple(ours) == dataclasses.astuple(ref)
    assert Point(1.0, notes={"a": "b"}) == Point(1.0)  # compare=False is honoured
    assert Point(1.0) != Point(2.0)
    assert Point(1.0) != Reference(1.0)
    assert Point(1.0).notes is not Point(1.0).notes  # a new default per instance


def test_frozen_fields_and_replace() -> None:
    p = Point(1.0, 2.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.x = 3.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        del p.y  # type: ignore[misc]
    assert [f.name for f in dataclasses.fields(Point)] == ["x", "y", "tags", "notes"]
    assert dataclasses.replace(p, y=7.0) == Point(1.0, 7.0)
    assert dataclasses.asdict(p) == {"x": 1.0, "y": 2.0, "tags": (), "notes": {}}
    assert Point.__match_args__ == ("x", "y", "tags", "notes")
    assert pickle.loads(pickle.dumps(p)) == p


def test_wrong_arguments_are_type_errors() -> None:
    with pytest.raises(TypeError, match="missing 1 required positional argument: 'x'"):
        Point()  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="unexpected keyword argument 'z'"):
        Point(1.0, z=2)  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="multiple values for argument 'x'"):
        Point(1.0, x=2.0)  # type: ignore[misc]
    with pytest.raises(TypeError, match="positional arguments"):
        Point(1.0, 2.0, (), {}, 5)  # type: ignore[call-arg]


def _fields_of(cls: type) -> list[tuple[object, ...]]:
    return [(f.name, f.type, f.default, f.default_factory, f.init, f.repr, f.compare, f.hash,
             f.kw_only, f._field_type)  # type: ignore[attr-defined]
            for f in dataclasses.fields(cls)]


def test_fields_found_without_the_string_tests_are_dataclasses_own() -> None:
    """Classes whose string annotations name no ClassVar, InitVar or KW_ONLY get their fields
    through a placeholder type (records._fields_found): the same fields, types, options, order
    and ``__match_args__`` as ``dataclasses.dataclass`` finds, also over a dataclass base."""

    def body(ns: dict[str, object]) -> None:
        ns["__annotations__"] = {"a": "int", "b": "list[str] | None", "c": "tuple[int, ...]",
                                 "d": "float"}
        ns["b"] = None
        ns["c"] = dataclasses.field(default=(), repr=False, compare=False)
        ns["d"] = dataclasses.field(default_factory=float, init=False, hash=True)

    made = records.frozen(types.new_class("Made", (), exec_body=body))
    reference = dataclasses.dataclass(init=False, repr=False, eq=False)(
        types.new_class("Made", (), exec_body=body))
    assert _fields_of(made) == _fields_of(reference)
    assert made.__annotations__ == reference.__annotations__
    assert made.__match_args__ == reference.__match_args__ == ("a", "b", "c")
    assert made(1).d == 0.0 and repr(made(1, ["x"])) == "Made(a=1, b=['x'], d=0.0)"

    def child(ns: dict[str, object]) -> None:
        ns["__annotations__"] = {"e": "str", "a": "bool"}
        ns["e"] = "x"

    sub = records.frozen(types.new_class("Sub", (made,), exec_body=child))
    sub_reference = dataclasses.dataclass(init=False, repr=False, eq=False)(
        types.new_class("Sub", (reference,), exec_body=child))
    assert _fields_of(sub) == _fields_of(sub_reference)
    assert [f.type for f in dataclasses.fields(sub)][:2] == ["bool", "list[str] | None"]


def test_a_class_variable_is_no_field() -> None:
    """An annotation naming ClassVar goes through dataclasses' own tests (no field)."""

    @records.frozen
    class WithClassVar:
        limit: ClassVar[int] = 3
        value: int = 0

    assert [f.name for f in dataclasses.fields(WithClassVar)] == ["value"]
    assert WithClassVar().limit == 3 and WithClassVar.__annotations__["limit"] == "ClassVar[int]"


def test_a_field_outside_init_with_a_plain_default_is_left_to_the_class() -> None:
    """As ``dataclass(frozen=True)``: a ``field(init=False)`` with a plain default is read from
    the class attribute (the instance stores none); one with a default factory is stored."""

    @frozen
    class Outside:
        x: int
        limit: int = dataclasses.field(default=5, init=False)
        seen: tuple[int, ...] = dataclasses.field(default_factory=tuple, init=False)

    @dataclasses.dataclass(frozen=True)
    class OutsideReference:
        x: int
        limit: int = dataclasses.field(default=5, init=False)
        seen: tuple[int, ...] = dataclasses.field(default_factory=tuple, init=False)

    made, reference = Outside(1), OutsideReference(1)
    assert made.limit == reference.limit == 5 and made.seen == reference.seen == ()
    assert vars(made) == vars(reference) == {"x": 1, "seen": ()}
    assert repr(made) == repr(reference).replace("OutsideReference", "Outside")
    assert made == Outside(1) and hash(made) == hash(reference)


def _plain_body(ns: dict[str, object]) -> None:
    """A mutable record's body that counts the assignments to its fields."""
    ns["__module__"] = __name__  # found by name when unpickled
    ns["__annotations__"] = {"x": "float", "y": "list[int]", "seen": "int"}
    ns["y"] = dataclasses.field(default_factory=list)
    ns["seen"] = dataclasses.field(default=0, init=False, repr=False, compare=False)

    def __setattr__(self: object, name: str, value: object) -> None:
        object.__setattr__(self, name, value)
        if name != "seen":
            object.__setattr__(self, "seen", getattr(self, "seen", 0) + 1)

    ns["__setattr__"] = __setattr__


Plain: Any = records.record(types.new_class("Plain", (), exec_body=_plain_body))
PlainReference: Any = dataclasses.dataclass(
    types.new_class("PlainReference", (), exec_body=_plain_body))


def test_record_is_a_plain_dataclass() -> None:
    """``@record`` gives what ``@dataclass`` gives: construction (the fields set through the
    class's ``__setattr__``), repr, equality, no hash, assignment, replace, asdict, pickle."""
    for args, kwargs in (((1.0,), {}), ((2.0, [3]), {}), ((), {"x": 4.0, "y": [5]})):
        made, ref = Plain(*args, **kwargs), PlainReference(*args, **kwargs)
        assert repr(made) == repr(ref).replace("PlainReference", "Plain")
        assert (made.x, made.y, made.seen) == (ref.x, ref.y, ref.seen)
        assert made == Plain(*args, **kwargs) and made != Plain(-1.0)
        assert dataclasses.asdict(made) == dataclasses.asdict(ref)
        assert dataclasses.replace(made, x=9.0).x == dataclasses.replace(ref, x=9.0).x
        assert pickle.loads(pickle.dumps(made)) == made
    assert Plain.__hash__ is None and PlainReference.__hash__ is None
    with pytest.raises(TypeError):
        hash(Plain(1.0))
    point = Plain(1.0)
    point.x = 2.0
    assert point.x == 2.0 and point.seen == 3
    assert Plain(1.0).y is not Plain(1.0).y
    assert [f.name for f in dataclasses.fields(Plain)] == ["x", "y", "seen"]
    with pytest.raises(TypeError):
        Plain()
    with pytest.raises(TypeError):
        Plain(1.0, [], 3)


def test_ordered_compares_as_dataclass_order() -> None:
    """``@ordered`` gives ``dataclass(frozen=True, order=True)``'s comparisons: tuples of
    the compared fields, instances of the very same class only; Span is such a record."""
    from hgdl.errors import Span

    @dataclasses.dataclass(frozen=True, order=True)
    class SpanReference:
        file: str
        line: int
        column: int
        end_line: int | None = None
        end_column: int | None = None

    places = [("b.hgd", 3, 1, None, None), ("a.hgd", 3, 1), ("a.hgd", 2, 9), ("a.hgd", 2, 9, 4, 1),
              ("a.hgd", 2, 9, 3, 7), ("b.hgd", 1, 1)]
    spans = [Span(*p) for p in places]
    references = [SpanReference(*p) for p in places]
    ends = [0, 3, 4, 5]  # those whose end positions are all given or all None
    assert [dataclasses.astuple(spans[i]) for i in sorted(ends, key=spans.__getitem__)] == [
        dataclasses.astuple(references[i]) for i in sorted(ends, key=references.__getitem__)]
    for a, ra in zip(spans, references, strict=True):
        for b, rb in zip(spans, references, strict=True):
            for test in ("__lt__", "__le__", "__gt__", "__ge__"):
                mine = records_outcome(getattr(a, test), b)
                theirs = records_outcome(getattr(ra, test), rb)
                assert mine == theirs, (a, b, test)  # (None against a number: TypeError)
    assert Span("a", 1, 1).__lt__(SpanReference("a", 1, 1)) is NotImplemented
    with pytest.raises(TypeError):
        _ = Span("a", 1, 1) < ("a", 1, 1)
    assert hash(Span("a", 1, 2)) == hash(Span("a", 1, 2)) and Span("a", 1, 2) == Span("a", 1, 2)
    with pytest.raises(TypeError, match="cannot overwrite attribute __lt__"):
        @records.ordered
        class Own:
            x: int

            def __lt__(self, other: object) -> bool:
                return True


def records_outcome(call, *args):
    """What ``call(*args)`` gives, or the type of the exception it raises."""
    try:
        return call(*args)
    except Exception as error:  # noqa: BLE001 - compared, not swallowed
        return type(error)


def test_a_class_of_many_instances_gets_its_own_init_with_the_same_behaviour() -> None:
    from hgdl.records import SPECIALIZE_AFTER

    @frozen
    class Many:
        x: float
        y: float = 0.0
        notes: dict[str, str] = dataclasses.field(default_factory=dict, compare=False)
        size: int = dataclasses.field(init=False, default=0)

        def __post_init__(self) -> None:
            object.__setattr__(self, "size", len(self.notes))

    shared = Many.__init__
    for _ in range(SPECIALIZE_AFTER - 1):
        Many(1.0, 2.0, {})
    assert Many.__init__ is shared
    Many(1.0, 2.0, {})
    assert Many.__init__ is not shared  # compiled for its fields
    assert (Many.__init__.__qualname__, Many.__init__.__module__) == (
        shared.__qualname__, shared.__module__)
    made = [Many(1.0, 2.0, {"a": "b"}), Many(x=1.0, y=2.0, notes={"a": "b"}),
            Many(1.0, notes={"a": "b"}, y=2.0), Many(notes={"a": "b"}, x=1.0, y=2.0)]
    for m in made:
        assert (m.x, m.y, m.notes, m.size) == (1.0, 2.0, {"a": "b"}, 1)
    assert Many(3.0) == Many(3.0, 0.0, {}) and Many(3.0).notes is not Many(3.0).notes
    with pytest.raises(TypeError, match="unexpected keyword argument 'size'"):
        Many(x=3.0, y=1.0, size=2)  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="unexpected keyword argument 'z'"):
        Many(x=3.0, y=1.0, z={})  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="missing 1 required positional argument: 'x'"):
        Many()  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="multiple values for argument 'x'"):
        Many(1.0, 2.0, x=2.0)  # type: ignore[misc]
    with pytest.raises(TypeError, match="positional arguments"):
        Many(1.0, 2.0, {}, 5)  # type: ignore[call-arg]
    with pytest.raises(dataclasses.FrozenInstanceError):
        made[0].x = 2.0  # type: ignore[misc]


def test_keywords_with_defaults_after_the_compiled_init() -> None:
    from hgdl.records import SPECIALIZE_AFTER

    @frozen
    class Keyed:
        name: str
        size: int = 1
        items: list[int] = dataclasses.field(default_factory=list)

    shared = Keyed.__init__
    for _ in range(SPECIALIZE_AFTER):
        Keyed(name="a")  # keyword calls count too
    assert Keyed.__init__ is not shared
    assert Keyed(name="b") == Keyed("b", 1, [])
    assert Keyed(items=[2], name="c").items == [2] and Keyed(name="d").items is not Keyed(
        name="d").items
    assert Keyed(size=3, name="e") == Keyed("e", 3)
    assert Keyed("f", items=[1]) == Keyed("f", 1, [1])  # mixed: the shared path
    with pytest.raises(TypeError, match="missing 1 required positional argument: 'name'"):
        Keyed(size=2)  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="unexpected keyword argument 'colour'"):
        Keyed(name="g", colour=2)  # type: ignore[call-arg]


def test_a_plain_record_of_many_instances_keeps_its_setattr() -> None:
    """``@record``'s compiled ``__init__`` (after SPECIALIZE_AFTER instances) still sets the
    fields through the class's own ``__setattr__``, as the shared one and ``@dataclass`` do."""
    from hgdl.records import SPECIALIZE_AFTER

    @records.record
    class Counted(Plain):
        pass

    shared = Counted.__init__
    for _ in range(SPECIALIZE_AFTER):
        Counted(1.0)
    assert Counted.__init__ is not shared
    for made in (Counted(1.0, [2]), Counted(x=1.0, y=[2])):
        reference = PlainReference(1.0, [2])
        assert (made.x, made.y, made.seen) == (reference.x, reference.y, reference.seen) == (
            1.0, [2], 2)
