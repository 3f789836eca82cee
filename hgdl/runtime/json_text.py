"""JSON text of a results document: exactly ``json.dumps(doc, indent=indent)``, faster.

With an indent, the standard library encodes in pure Python, one generator step per value; a
wide machine's ``hgdl.results/1`` document holds tens of millions of numbers (278-455 MB of
text at 16 binary state variables), which took most of a minute.  :func:`dumps` writes the same
text: the same separators (``","`` between items, ``": "`` after keys), the same indentation,
strings as ``json`` escapes them (ASCII), floats as ``float.__repr__`` with ``NaN``,
``Infinity`` and ``-Infinity``, and the same ``TypeError`` for what JSON cannot hold; but a
list whose items are all floats (or all ints) - every series - is written by one ``join`` of
the items' ``repr``s, a :class:`Text` (a value already in text, such as an entry of
:mod:`hgdl.runtime.json_entries`) is written as it is, and :class:`Entries` makes its items
only as they are written.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

__all__ = ["Entries", "Text", "dump", "dumps", "dumps_at", "floats_text", "object_text"]

_SPECIAL = {"nan": "NaN", "inf": "Infinity", "-inf": "-Infinity"}
_encode_string = json.encoder.encode_basestring_ascii  # json's (the C one where it exists)


class Text(str):
    """A value already in ``json``'s text at the level it is written (written as it is)."""

    __slots__ = ()


class Entries:
    """A list of ``count`` items written as ``json`` writes a list of them, item j made by
    ``make(j)`` only when the writer reaches it (so the items are never all held)."""

    def __init__(self, count: int, make: Callable[[int], Any]) -> None:
        self.count, self.make = count, make

    def __len__(self) -> int:
        return self.count

    def __iter__(self) -> Iterator[Any]:
        return map(self.make, range(self.count))


def _float(x: float) -> str:
    """``json``'s text of one float."""
    text = float.__repr__(x)
    return _SPECIAL.get(text, text)


def floats_text(values: Sequence[float], separator: str) -> str:
    """The floats of ``values`` as ``json`` writes them, joined by ``separator``: their
    ``repr``s, unless one is ``nan`` or ``inf`` (the only ``repr`` of a float with an "n")."""
    text = separator.join(map(float.__repr__, values))
    return separator.join(map(_float, values)) if "n" in text else text


def _key(key: Any) -> str:
    if isinstance(key, str):
        return _encode_string(key)
    if isinstance(key, float):
        return '"' + _float(key) + '"'
    if key is True:
        return '"true"'
    if key is False:
        return '"false"'
    if key is None:
        return '"null"'
    if isinstance(key, int):
        return '"' + int.__repr__(key) + '"'
    raise TypeError(f"keys must be str, int, float, bool or None, not {key.__class__.__name__}")


def _bool(value: bool) -> str:
    return "true" if value else "false"


def _null(value: None) -> str:
    return "null"


#: the text of a value of exactly one of these types (subclasses take :func:`_write`'s path)
_SCALARS: dict[type, Callable[[Any], str]] = {
    Text: str.__str__, str: _encode_string, float: _float, int: int.__repr__, bool: _bool,
    type(None): _null}


def _write(value: Any, level: int, indent: int, out: Callable[[str], object]) -> None:
    if type(value) is Text:
        out(value)
    elif isinstance(value, str):
        out(_encode_string(value))
    elif value is None:
        out("null")
    elif value is True:
        out("true")
    elif value is False:
        out("false")
    elif isinstance(value, int):
        out(int.__repr__(value))
    elif isinstance(value, float):
        out(_float(value))
    elif type(value) is Entries:  # items made one at a time
        inner = "\n" + " " * (indent * (level + 1))
        out("[" + inner if len(value) else "[]")
        for i, item in enumerate(value):
            if i:
                out("," + inner)
            _write(item, level + 1, indent, out)
        if len(value):
            out("\n" + " " * (indent * level) + "]")
    elif isinstance(value, (list, tuple)):
        if not value:
            out("[]")
            return
        inner = "\n" + " " * (indent * (level + 1))
        out("[" + inner)
        if (kinds := set(map(type, value))) == {float}:
            out(floats_text(value, "," + inner))
        elif kinds == {int}:
            out(("," + inner).join(map(int.__repr__, value)))
        else:
            scalars = _SCALARS
            for i, item in enumerate(value):
                text = scalars.get(type(item))
                separator = "," + inner if i else ""
                if text is not None:
                    out(separator + text(item))
                else:
                    if separator:
                        out(separator)
                    _write(item, level + 1, indent, out)
        out("\n" + " " * (indent * level) + "]")
    elif isinstance(value, dict):
        if not value:
            out("{}")
            return
        inner = "\n" + " " * (indent * (level + 1))
        out("{" + inner)
        scalars = _SCALARS
        for i, (key, item) in enumerate(value.items()):
            name = _encode_string(key) if type(key) is str else _key(key)
            text = scalars.get(type(item))
            if text is not None:
                out(("," + inner if i else "") + name + ": " + text(item))
            else:
                out(("," + inner if i else "") + name + ": ")
                _write(item, level + 1, indent, out)
        out("\n" + " " * (indent * level) + "}")
    else:
        raise TypeError(f"Object of type {value.__class__.__name__} is not JSON serializable")


def dumps(document: Any, indent: int = 1) -> str:
    """``json.dumps(document, indent=indent)`` (default settings otherwise), the same text."""
    out: list[str] = []
    _write(document, 0, indent, out.append)
    return "".join(out)


def dumps_at(value: Any, level: int, indent: int = 1) -> str:
    """The text of ``value`` as :func:`dumps` writes it inside a document, ``level`` deep."""
    out: list[str] = []
    _write(value, level, indent, out.append)
    return "".join(out)


def object_text(items: Iterable[tuple[str, Any]], level: int, indent: int = 1) -> Text:
    """The text of the dict of ``items`` (string keys, in order) as :func:`dumps` writes it
    ``level`` deep: in one piece, each :class:`Text` value as it is."""
    inner = "\n" + " " * (indent * (level + 1))
    parts = []
    for key, value in items:
        text = _SCALARS.get(type(value))
        parts.append(_encode_string(key) + ": " + (
            text(value) if text is not None else dumps_at(value, level + 1, indent)))
    if not parts:
        return Text("{}")
    return Text("{" + inner + ("," + inner).join(parts) + "\n" + " " * (indent * level) + "}")


def dump(document: Any, write: Callable[[str], object], indent: int = 1) -> None:
    """:func:`dumps`'s text passed to ``write`` in pieces of about a thousand values, so the
    whole text never exists at once."""
    pieces: list[str] = []
    add = pieces.append

    def out(text: str) -> None:
        add(text)
        if len(pieces) >= 1024:
            write("".join(pieces))
            pieces.clear()

    _write(document, 0, indent, out)
    if pieces:
        write("".join(pieces))
