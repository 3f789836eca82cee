"""Parse a valid description without Lark: its LALR tables (:mod:`hgdl.language.tables`),
a contextual lexer and the builder's callbacks applied at each reduction.

This is the parse a ``hgdl check`` pays for: Lark's import, the load of its cached parser and
the regular expressions its contextual lexer compiles for every parser state cost several times
the parse itself.  The result is the :class:`~hgdl.language.syntax.Document` that
``build(parse(text))`` gives, by construction:

* the lexer tries, in every parser state, the terminals Lark's contextual lexer of that state
  tries, in its order (the first that matches wins, as in Lark's alternation), folds keywords
  matched as ``NAME`` the way Lark does, skips the ignored terminals and counts lines with
  Lark's rule;
* each reduction shapes its children as Lark's tree builder does (filtered tokens, ``_rule``
  splicing, ``[x]`` placeholders, ``?rule`` inlining, aliases) and computes the node's position
  as Lark's ``propagate_positions`` does, then calls the builder's method of that rule at once
  (bottom-up, as the transformer would).

Whenever this path cannot give that same document - any lexical or syntax error, a tree deeper
than :data:`~hgdl.language.parse.MAX_DEPTH`, an error raised by the builder, a rule without a
builder method, an input too large - :func:`document` returns None and the caller parses with
Lark, which reports the problem in the usual words.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from hgdl.language import tables as tb

__all__ = ["Meta", "Token", "document"]


class Token(str):
    """A terminal of the text (its value is the string), with Lark's position fields."""

    __slots__ = ("type", "value", "start_pos", "line", "column", "end_line", "end_column",
                 "end_pos")

    type: str
    value: str
    start_pos: int
    line: int
    column: int
    end_line: int
    end_column: int
    end_pos: int


class Meta:
    """A reduced rule (:class:`_Node`) is its own ``meta``: the node's position (what the
    builder reads: ``empty``, ``line`` ... ``end_pos``) and its container's (the span of the
    rule it was inlined from; Lark's ``container_*``)."""

    __slots__ = ("empty", "line", "column", "start_pos", "end_line", "end_column", "end_pos",
                 "c_line", "c_column", "c_start_pos", "c_end_line", "c_end_column", "c_end_pos")

    empty: bool
    line: int | None
    column: int
    start_pos: int
    end_line: int | None
    end_column: int
    end_pos: int
    c_line: int
    c_column: int
    c_start_pos: int
    c_end_line: int
    c_end_column: int
    c_end_pos: int

    def __init__(self) -> None:
        self.empty = True
        self.line = None
        self.end_line = None


class _Node(Meta):
    """A reduced rule: ``value`` is the builder's result; a ``_rule`` keeps its ``children``
    for the parent to splice.  The node is also the position the builder is given."""

    __slots__ = ("value", "children", "height")

    def __init__(self) -> None:
        self.empty = True
        self.line = None
        self.end_line = None
        self.children: list[Any] | None = None
        self.value: Any = None
        self.height = 0


class _Cannot(Exception):
    """This path cannot give Lark's result: parse with Lark."""


#: Tokens a lexer state matches terminal by terminal before its terminals are compiled into
#: one alternation (Lark's own scanner: the same first-match order, one regular-expression
#: call a token).  The compilation costs about a millisecond a state, which a short
#: description would pay in most states it visits for nothing.
COMBINE_AFTER = 256


class _Lexer:
    """One contextual-lexer state: its terminals as (name, literal, pattern) in Lark's order,
    its keywords, and - once it has lexed :data:`COMBINE_AFTER` tokens - the alternation of
    them all with the terminal of each group."""

    __slots__ = ("terminals", "keywords", "uses", "regex", "kinds")

    def __init__(self, terminals: list[tuple[str, str | None, re.Pattern[str] | None]],
                 keywords: dict[str, dict[str, str]]) -> None:
        self.terminals = terminals
        self.keywords = keywords
        self.uses = 0
        self.regex: re.Pattern[str] | None = None
        self.kinds: dict[int, str] = {}

    def combine(self) -> None:
        """Compile the alternation of the terminals (the first that matches wins, as in the
        loop over them)."""
        parts = []
        for i, (_, literal, pattern) in enumerate(self.terminals):
            regex = pattern.pattern if pattern is not None else re.escape(literal or "")
            parts.append(f"(?P<t{i}>{regex})")
        combined = re.compile("|".join(parts))
        self.kinds = {combined.groupindex[f"t{i}"]: name
                      for i, (name, _, _) in enumerate(self.terminals)}
        self.regex = combined


#: How a rule's reduction shapes its children: passed through (an inlined ``?rule`` of one
#: child kept as it is: nothing to do), spliced into the parent (``_rule``), or built.
_PASS, _SPLICE, _BUILD = 0, 1, 2


class _Compiled:
    """A process's view of the tables: the lexer states and each rule with its shaping."""

    def __init__(self, tables: tb.Tables) -> None:
        self.tables = tables
        compiled: dict[str, re.Pattern[str]] = {}
        strings: dict[str, str] = tables["strings"]
        patterns: dict[str, str] = tables["patterns"]

        def entry(name: str) -> tuple[str, str | None, re.Pattern[str] | None]:
            if name in strings:
                return (name, strings[name], None)
            if name not in compiled:
                compiled[name] = re.compile(patterns[name])
            return (name, None, compiled[name])

        self.lexers = [_Lexer([entry(n) for n in names], keywords)
                       for names, keywords in tables["lexers"]]
        self.rules = []
        for origin, length, name, expand1, include, append_none in tables["rules"]:
            if expand1 and length == 1 and include is None and not append_none:
                mode = _PASS
            elif name.startswith("_"):
                mode = _SPLICE
            else:
                mode = _BUILD
            self.rules.append((origin, length, name, expand1, include, append_none, mode))


_COMPILED: dict[int, _Compiled] = {}


def document(text: str, filename: str, builder: Any) -> Any | None:
    """The builder's document of ``text``, or None where Lark must parse it (see above)."""
    from hgdl.language.parse import MAX_DEPTH, MAX_TEXT_CHARS, grammar_text

    if len(text) > MAX_TEXT_CHARS or "\x00" in text:
        return None
    tables = tb.load(grammar_text())
    if tables is None:
        return None
    compiled = _COMPILED.get(id(tables))
    if compiled is None or compiled.tables is not tables:
        compiled = _COMPILED[id(tables)] = _Compiled(tables)
    try:
        return _parse(compiled, text, builder, MAX_DEPTH)
    except _Cannot:
        return None


def _parse(compiled: _Compiled, text: str, builder: Any, max_depth: int) -> Any:
    tables = compiled.tables
    actions: list[dict[str, int]] = tables["actions"]
    rules = compiled.rules
    lexer_of: list[int] = tables["lexer_of"]
    lexers = compiled.lexers
    ignore = frozenset(tables["ignore"])
    newline = frozenset(tables["newline"])
    end_state: int = tables["end"]
    methods: dict[str, Callable[[Meta, list[Any]], Any]] = {}

    def build(name: str, meta: Meta, children: list[Any]) -> Any:
        method = methods.get(name)
        if method is None:
            method = getattr(builder, name, None)
            if method is None or name.startswith("_") or not callable(method):
                raise _Cannot(name)  # Lark would leave a tree: not this path's business
            methods[name] = method
        try:
            return method(meta, children)
        except Exception as exc:  # the builder's own error: Lark's path reports it in order
            raise _Cannot(name) from exc

    states: list[int] = [tables["start"]]
    values: list[Any] = []
    pos, line, line_start, size = 0, 1, 0, len(text)
    while True:
        # ---------------------------------------------------------------- the next terminal
        token: Token | None = None
        lexer = lexers[lexer_of[states[-1]]]
        while pos < size:
            regex = lexer.regex
            if regex is not None:
                found = regex.match(text, pos)
                if found is None:
                    raise _Cannot("no terminal matches")
                value = found.group()
                kind = lexer.kinds[found.lastindex]  # type: ignore[index]
            else:
                lexer.uses += 1
                if lexer.uses == COMBINE_AFTER:
                    lexer.combine()
                for kind, literal, pattern in lexer.terminals:  # noqa: B007 - the one matched
                    if literal is not None:
                        if text.startswith(literal, pos):
                            value = literal
                            break
                    else:
                        assert pattern is not None
                        found = pattern.match(text, pos)
                        if found is not None:
                            value = found.group(0)
                            break
                else:
                    raise _Cannot("no terminal matches")
            start, start_line, start_column = pos, line, pos - line_start + 1
            if kind in newline:
                newlines = value.count("\n")
                if newlines:
                    line += newlines
                    line_start = pos + value.rindex("\n") + 1
            pos += len(value)
            if kind in ignore:
                continue
            token = Token(value)
            keywords = lexer.keywords
            token.type = keywords[kind].get(value, kind) if kind in keywords else kind
            token.value = value
            token.start_pos, token.line, token.column = start, start_line, start_column
            token.end_line, token.end_column, token.end_pos = line, pos - line_start + 1, pos
            break
        kind = "$END" if token is None else token.type
        # ---------------------------------------------------------------- reduce, then shift
        while True:
            action = actions[states[-1]].get(kind)
            if action is None:
                raise _Cannot("syntax error")
            if action >= 0:
                if token is None:  # pragma: no cover - the tables never shift $END
                    raise _Cannot("$END shifted")
                states.append(action)
                values.append(token)
                break
            origin, length, name, expand1, include, append_none, mode = rules[-1 - action]
            if mode == _PASS:  # its one child, whose position is already its container's
                del states[-1]
            else:
                if length:
                    children = values[-length:]
                    del states[-length:]
                    del values[-length:]
                else:
                    children = []
                values.append(_reduce(children, name, expand1, include, append_none,
                                      mode == _SPLICE, build, max_depth))
            goto = actions[states[-1]][origin]
            states.append(goto)
            if token is None and goto == end_state:
                root = values[-1]
                if not isinstance(root, _Node) or root.children is not None:
                    raise _Cannot("no document")  # pragma: no cover
                return root.value


def _reduce(children: list[Any], name: str, expand1: bool,
            include: tuple[tuple[int, bool, int], ...] | None, append_none: int,
            splice: bool, build: Callable[[str, Meta, list[Any]], Any], max_depth: int) -> Any:
    """One reduction: Lark's child filter, single-child inlining and positions, then the
    builder (see the module's docstring)."""
    if include is None:
        kept = children
    else:
        kept = []
        for i, spliced, nones in include:
            if nones:
                kept += [None] * nones
            if spliced:
                inner = children[i]
                if not isinstance(inner, _Node) or inner.children is None:
                    raise _Cannot("splice")  # pragma: no cover
                if kept:
                    kept += inner.children
                else:  # the inner node dies here: its list is extended, not copied
                    kept = inner.children
            else:
                kept.append(children[i])
        if append_none:
            kept += [None] * append_none
    if expand1 and len(kept) == 1:
        result = kept[0]
        if isinstance(result, _Node):
            if result.empty and _first(children) is not None:
                raise _Cannot("positions of an inlined empty node")  # built before they came
            _propagate(result, children)
        return result
    node = _Node()
    _propagate(node, children)
    if splice:
        node.children = kept
        return node
    height = 0
    values = []
    for child in kept:
        if isinstance(child, _Node):
            if child.height > height:
                height = child.height
            values.append(child.value)
        else:
            values.append(child)
    node.height = height + 1
    if node.height > max_depth:
        raise _Cannot("too deep")
    node.value = build(name, node, values)
    return node


def _first(children: Any) -> Token | Meta | None:
    """Lark's ``_pp_get_meta``: the first child that has a position."""
    for child in children:
        kind = type(child)
        if kind is _Node:
            if not child.empty:
                return child  # type: ignore[no-any-return]
        elif kind is Token:
            return child  # type: ignore[no-any-return]
    return None


def _propagate(meta: Meta, children: list[Any]) -> None:
    """Lark's ``PropagatePositions``: a node starts where its first positioned child's container
    starts and ends where its last one's ends."""
    first = _first(children)
    if first is None:
        return  # no child has a position: neither has the last
    if type(first) is Token:
        line, column, start = first.line, first.column, first.start_pos  # type: ignore[union-attr]
    else:
        line, column, start = first.c_line, first.c_column, first.c_start_pos  # type: ignore[union-attr]
    if meta.line is None:
        meta.line, meta.column, meta.start_pos = line, column, start
        meta.empty = False
    meta.c_line, meta.c_column, meta.c_start_pos = line, column, start
    last = children[-1]
    if type(last) is not Token and (type(last) is not _Node or last.empty):
        last = _first(reversed(children))
    if type(last) is Token:
        line, column, end = last.end_line, last.end_column, last.end_pos
    else:
        line, column, end = last.c_end_line, last.c_end_column, last.c_end_pos
    if meta.end_line is None:
        meta.end_line, meta.end_column, meta.end_pos = line, column, end
        meta.empty = False
    meta.c_end_line, meta.c_end_column, meta.c_end_pos = line, column, end
