"""``@frozen`` and ``@record``: a frozen (or plain) dataclass whose methods are shared functions,
not generated source.

``dataclasses.dataclass(frozen=True)`` writes the source of ``__init__``, ``__repr__``,
``__eq__``, ``__hash__``, ``__setattr__`` and ``__delattr__`` for every class and compiles it
with ``exec``: about 1-2 ms a class on a quiet machine, a large part of the start-up of
``hgdl check`` for the front end's hundred-odd node and model classes.  :func:`frozen` gives the
same classes (``dataclasses.fields``, ``replace``, ``asdict`` and ``__match_args__`` work as
for a dataclass, since the class *is* a dataclass without generated methods) with the methods
below, written once: same arguments (positional or keyword, defaults and default factories),
same ``repr``, equality and hash over the fields (honouring ``field(repr=..., compare=...,
hash=...)``), and :class:`dataclasses.FrozenInstanceError` on assignment.  :func:`record` is
the same for a plain ``@dataclass`` (``eq``, no hash, assignment allowed), and :func:`ordered`
for ``@dataclass(frozen=True, order=True)`` (the comparisons too).

A class that has made :data:`SPECIALIZE_AFTER` instances (a large description's syntax nodes,
spans and model records: hundreds of thousands) gets an ``__init__`` compiled for its fields:
every field given positionally, or fields given by keyword (the others' defaults), are stored
field by field with no loop (about a third fewer instructions than the shared loop); any other
call, and every wrong one, goes on to the shared ``__init__`` (the same defaults and errors).
Compiling costs a fraction of a millisecond, which the few instances of a small description's
classes never pay.

The fields are found without ``dataclasses``' string tests where no annotation names
``ClassVar``, ``InitVar`` or ``KW_ONLY`` (:func:`_fields_found`): string annotations are
matched by those names, so an alias of one of them (``CV = ClassVar``, then ``x: CV[int]``),
which ``dataclasses`` resolves through the module, is not recognised and makes a field; write
the names themselves.
"""

from __future__ import annotations

import dataclasses
import operator
from dataclasses import MISSING, FrozenInstanceError
from typing import Any, TypeVar, dataclass_transform

T = TypeVar("T")

#: Instances a class makes through the shared ``__init__`` before its own is compiled.
SPECIALIZE_AFTER = 2048


#: Names whose presence in a string annotation makes :func:`dataclasses.dataclass` look at it
#: (``ClassVar[...]``, ``InitVar[...]``, ``KW_ONLY``)
_MARKERS = ("ClassVar", "InitVar", "KW_ONLY")


def _fields_found(cls: type[T]) -> type[T]:
    """``dataclasses.dataclass(init=False, repr=False, eq=False)(cls)``.

    Under ``from __future__ import annotations`` every annotation is a string, and the
    dataclass machinery matches each against ``ClassVar``, ``InitVar`` and ``KW_ONLY`` with a
    regular expression and module look-ups (three a field).  Where no annotation of the class
    names any of them, the fields are found with a placeholder type instead (which none of
    those tests can match, as none of the strings could), then given their annotations back:
    the same fields, in the same order, with the same types."""
    own = cls.__dict__.get("__annotations__")
    if not own or not all(isinstance(a, str) and not any(m in a for m in _MARKERS)
                          for a in own.values()):
        return dataclasses.dataclass(init=False, repr=False, eq=False)(cls)
    cls.__annotations__ = dict.fromkeys(own, object)
    try:
        cls = dataclasses.dataclass(init=False, repr=False, eq=False)(cls)
    finally:
        cls.__annotations__ = own
    found = cls.__dataclass_fields__  # type: ignore[attr-defined]
    for name, annotation in own.items():
        found[name].type = annotation
    return cls


@dataclass_transform(frozen_default=True, field_specifiers=(dataclasses.field,))
def frozen(cls: type[T]) -> type[T]:
    """Make ``cls`` a frozen dataclass (see the module docstring)."""
    return _made(cls, frozen=True)


@dataclass_transform(frozen_default=True, order_default=True,
                     field_specifiers=(dataclasses.field,))
def ordered(cls: type[T]) -> type[T]:
    """Make ``cls`` a frozen dataclass with the comparisons ``dataclass(frozen=True,
    order=True)`` gives: ``<``, ``<=``, ``>``, ``>=`` between instances of the very same class
    compare the tuples of their compared fields (else ``NotImplemented``)."""
    return _made(cls, frozen=True, order=True)


@dataclass_transform(field_specifiers=(dataclasses.field,))
def record(cls: type[T]) -> type[T]:
    """Make ``cls`` a (mutable) dataclass, as ``dataclasses.dataclass`` does with its defaults,
    with the shared methods of :func:`frozen`: fields set through the class's ``__setattr__``,
    and unhashable unless the class defines ``__hash__`` (as a dataclass with ``eq``)."""
    return _made(cls, frozen=False)


def _made(cls: type[T], frozen: bool, order: bool = False) -> type[T]:
    cls = _fields_found(cls)
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    spec = tuple((f.name, f.default, f.default_factory) for f in fields if f.init)
    # (a dataclass, frozen or not, leaves a field outside __init__ with a plain default to the
    # class attribute)
    later = tuple((f.name, f.default_factory) for f in fields
                  if not f.init and f.default_factory is not MISSING)
    shown = tuple(f.name for f in fields if f.repr)
    compared = tuple(f.name for f in fields if f.compare)
    hashed = tuple(f.name for f in fields if (f.compare if f.hash is None else f.hash))
    post_init = getattr(cls, "__post_init__", None)
    setter = object.__setattr__ if frozen else setattr
    name = cls.__name__
    count = len(spec)
    names = tuple(f for f, _, _ in spec)
    made = [0]  # calls of the shared __init__

    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        made[0] += 1
        if made[0] == SPECIALIZE_AFTER and cls.__dict__.get("__init__") is __init__:
            fast = _specialized(spec, setter, _finish if later or post_init else None, __init__)
            cls.__init__ = fast  # type: ignore[method-assign]
        if not kwargs and len(args) == count:
            for field, value in zip(names, args, strict=True):
                setter(self, field, value)
            if later or post_init is not None:
                _finish(self)
            return
        if len(args) > len(spec):
            raise TypeError(f"{name}.__init__() takes {len(spec) + 1} positional arguments "
                            f"but {len(args) + 1} were given")
        for i, (field, default, factory) in enumerate(spec):
            if i < len(args):
                if field in kwargs:
                    raise TypeError(f"{name}.__init__() got multiple values for argument "
                                    f"'{field}'")
                value = args[i]
            elif field in kwargs:
                value = kwargs.pop(field)
            elif default is not MISSING:
                value = default
            elif factory is not MISSING:
                value = factory()
            else:
                raise TypeError(f"{name}.__init__() missing 1 required positional argument: "
                                f"'{field}'")
            setter(self, field, value)
        if kwargs:
            raise TypeError(f"{name}.__init__() got an unexpected keyword argument "
                            f"'{next(iter(kwargs))}'")
        _finish(self)

    def _finish(self: Any) -> None:
        for field, factory in later:
            setter(self, field, factory())
        if post_init is not None:
            post_init(self)

    def __repr__(self: Any) -> str:
        inner = ", ".join(f"{f}={getattr(self, f)!r}" for f in shown)
        return f"{type(self).__qualname__}({inner})"

    def __eq__(self: Any, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return tuple([getattr(self, f) for f in compared]) == tuple(
            [getattr(other, f) for f in compared])

    def __hash__(self: Any) -> int:
        return hash(tuple(getattr(self, f) for f in hashed))

    def __setattr__(self: Any, field: str, value: Any) -> None:
        raise FrozenInstanceError(f"cannot assign to field {field!r}")

    def __delattr__(self: Any, field: str) -> None:
        raise FrozenInstanceError(f"cannot delete field {field!r}")

    own = cls.__dict__
    explicit_hash = "__hash__" in own and not (own["__hash__"] is None and "__eq__" in own)
    if not frozen and not explicit_hash:
        cls.__hash__ = None  # type: ignore[assignment]
    for method in (__init__, __repr__, __eq__) + (
            (__hash__, __setattr__, __delattr__) if frozen else ()) + (
            _comparisons(compared) if order else ()):
        if method.__name__ in _NOT_OVERWRITTEN and method.__name__ in own:
            raise TypeError(f"cannot overwrite attribute {method.__name__} in class {name}")
        if method.__name__ in own and (method.__name__ != "__hash__" or explicit_hash):
            continue  # written in the class body (as dataclass keeps it)
        method.__qualname__ = f"{cls.__qualname__}.{method.__name__}"
        setattr(cls, method.__name__, method)
    return cls


#: Methods a class body may not define itself (``dataclass`` raises the same TypeError)
_NOT_OVERWRITTEN = ("__setattr__", "__delattr__", "__lt__", "__le__", "__gt__", "__ge__")


def _comparisons(compared: tuple[str, ...]) -> tuple[Any, ...]:
    """``__lt__``, ``__le__``, ``__gt__`` and ``__ge__`` over the tuples of the ``compared``
    fields, between instances of the very same class (as ``dataclass(order=True)``)."""

    def comparison(name: str, test: Any) -> Any:
        def compare(self: Any, other: object) -> bool:
            if other.__class__ is not self.__class__:
                return NotImplemented
            return test(tuple([getattr(self, f) for f in compared]),  # type: ignore[no-any-return]
                        tuple([getattr(other, f) for f in compared]))

        compare.__name__ = name
        return compare

    return tuple(comparison(name, test) for name, test in (
        ("__lt__", operator.lt), ("__le__", operator.le), ("__gt__", operator.gt),
        ("__ge__", operator.ge)))


def _specialized(spec: tuple[tuple[str, Any, Any], ...], setter: Any, finish: Any,
                 general: Any) -> Any:
    """An ``__init__`` that stores the fields of ``spec`` (name, default, default factory)
    given all positionally, or by keyword with the defaults of those not given, with no loop,
    and hands every other call (and every error) to ``general`` (see the module docstring)."""
    values = [f"_{i}" for i in range(len(spec))]
    stores = "".join(f"        setter(self, {n!r}, {v})\n"
                     for (n, _, _), v in zip(spec, values, strict=True))
    fetched = []
    for i, ((n, default, factory), v) in enumerate(zip(spec, values, strict=True)):
        fetched.append(f"        if {n!r} in kwargs:\n            {v} = kwargs[{n!r}]\n"
                       "            given += 1\n")
        if default is not MISSING:
            fetched.append(f"        else:\n            {v} = defaults[{i}]\n")
        elif factory is not MISSING:
            fetched.append(f"        else:\n            {v} = defaults[{i}]()\n")
        else:  # required: the shared __init__ says which is missing
            fetched.append("        else:\n            return general(self, **kwargs)\n")
    done = "        finish(self)\n" if finish is not None else ""
    unpack = f"        {', '.join(values)}, = args\n" if spec else ""
    source = (
        "def __init__(self, *args, **kwargs):\n"
        f"    if not kwargs and len(args) == {len(spec)}:\n"
        f"{unpack}{stores}{done}"
        "        return\n"
        "    if not args:\n"
        "        given = 0\n"
        f"{''.join(fetched)}"
        "        if given != len(kwargs):  # an unknown keyword\n"
        "            return general(self, **kwargs)\n"
        f"{stores}{done}"
        "        return\n"
        "    general(self, *args, **kwargs)\n"
    )
    scope = {"setter": setter, "finish": finish, "general": general,
             "defaults": tuple(d if d is not MISSING else f for _, d, f in spec)}
    exec(source, scope)  # noqa: S102 - the text above, from the class's own field names
    made = scope["__init__"]
    made.__qualname__, made.__module__ = general.__qualname__, general.__module__
    made.__doc__ = general.__doc__
    return made
