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
