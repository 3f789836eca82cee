"""``hgdl.records.frozen`` gives the classes ``dataclass(frozen=True)`` gives."""

from __future__ import annotations

import dataclasses
import pickle

import pytest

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
    assert Many.__init__.__qualname__ == shared.__qualname__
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
