"""Parse stage: ``.hgd`` text -> Lark parse tree, with every Lark error translated.

The grammar lives in ``grammars/hgd.lark`` (packaged into the wheel as ``hgdl/grammars/hgd.lark``).
The LALR parser is built once per process.  Lark errors never leave this module: they become an
:class:`~hgdl.errors.HgdlSyntaxError` with a :class:`~hgdl.errors.Span` and a message in the
language's own words (``expected '}' to close event 'e1' opened at 12:5``), not a token dump.

Lark is imported on first use: :func:`hgdl.language.build.parse_document` parses a valid
description without it (:mod:`hgdl.language.lalr`) and comes here for everything else.
"""

from __future__ import annotations

import functools
import os
from typing import TYPE_CHECKING

from hgdl.errors import HgdlSyntaxError, Span

if TYPE_CHECKING:
    import lark
    from lark.exceptions import UnexpectedInput, UnexpectedToken

#: Texts longer than this many characters are rejected before parsing.
MAX_TEXT_CHARS = 5_000_000
#: Deepest nesting of the parse tree accepted (expressions, mostly); deeper trees are rejected
#: so that later stages never hit Python's recursion limit.
MAX_DEPTH = 100

__all__ = ["MAX_DEPTH", "MAX_TEXT_CHARS", "grammar_text", "lark_parser", "parse", "parser",
           "precheck"]


@functools.cache
def grammar_text() -> str:
    """The text of ``hgd.lark``: package data in a wheel, ``<repo>/grammars`` in a checkout."""
    package = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
    for folder in (package, os.path.dirname(package)):
        path = os.path.join(folder, "grammars", "hgd.lark")
        if os.path.isfile(path):
            with open(path, encoding="utf-8") as f:
                return f.read()
    import importlib.resources  # pragma: no cover - a package not on the file system

    resource = importlib.resources.files("hgdl").joinpath("grammars/hgd.lark")
    return resource.read_text(encoding="utf-8")  # pragma: no cover


def lark_parser(grammar: str) -> lark.Lark:
    """Lark's LALR parser of ``grammar`` with the language's options.

    Lark also caches the analysed parse tables on disk (in the temporary directory, keyed by a
    hash of the grammar and options), which makes building it two to three times faster.
    """
    import lark

    return lark.Lark(
        grammar,
        parser="lalr",
        lexer="contextual",
        propagate_positions=True,
        maybe_placeholders=True,
        cache=True,
    )


@functools.cache
def parser() -> lark.Lark:
    """The LALR parser of the language (built once per process, then cached)."""
    return lark_parser(grammar_text())


def precheck(text: str, filename: str) -> None:
    """Refuse a text too large to parse or holding a NUL byte (before any parser runs)."""
    if len(text) > MAX_TEXT_CHARS:
        raise HgdlSyntaxError(
            f"description too large ({len(text)} characters; the limit is {MAX_TEXT_CHARS})",
            Span(filename, 1, 1),
        )
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise HgdlSyntaxError("binary data (NUL byte) in the description", Span(filename, line, 1))


def parse(text: str, filename: str = "<string>") -> lark.Tree:
    """Parse a machine description.

    Args:
        text: the whole description.
        filename: the name used in spans and messages.

    Returns:
        The Lark parse tree (positions propagated).

    Raises:
        HgdlSyntaxError: the text is not a well-formed description; one located diagnostic.
    """
    from lark.exceptions import UnexpectedInput

    precheck(text, filename)
    try:
        tree = parser().parse(text)
    except UnexpectedInput as exc:
        raise _translate(exc, text, filename) from None
    _check_depth(tree, filename)
    return tree


# --------------------------------------------------------------------------- error translation

#: Human names of the terminals that are not keywords.
_TERMINALS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "INT": "a whole number",
    "STRING": 'a quoted text "..."',
    "PREMISE": "a production 'A -> ...'",
    "IMPORT_PATH": "an import path 'package.module:name'",
    "$END": "end of file",
}

#: Block keywords -> how a block opened by them is named in messages.
_BLOCKS = {
    "MACHINE": "machine",
    "ENVIRONMENT": "environment",
    "LEARNING": "learning",
    "SIMULATION": "simulation",
    "EVENT": "event",
    "ALGORITHM": "algorithm",
    "COMMAND": "command",
    "SCENARIO": "scenario",
    "SCHEDULE": "schedule",
    "CHAIN": "Markov chain",
    "OUTPUTS": "outputs",
    "PARAMETERS": "parameters",
    "RELIABILITY": "reliability table",
    "FORGETTING": "forgetting",
    "IN": "value set",
}

#: Keywords that begin a top-level item: seeing one inside an open block means a missing '}'.
_TOP_LEVEL = {
    "MACHINE", "OUTCOMES", "WORLD", "ENVIRONMENT", "LEARNING", "SIMULATION", "EVENT",
    "NORMALIZE", "COMMAND", "SCENARIO",
}


def _terminal_text(name: str) -> str:
    import lark

    if name in _TERMINALS:
        return _TERMINALS[name]
    try:
        pattern = parser().get_terminal(name).pattern
    except KeyError:
        return name.lower()
    if isinstance(pattern, lark.lexer.PatternStr):
        return f"'{pattern.value}'"
    return name.lower()


def _token_text(token: lark.Token) -> str:
    if token.type == "$END":
        return "end of file"
    if token.type in ("NAME", "PREMISE"):
        if token.value.upper() in _TOP_LEVEL:
            return f"'{token.value}'"
        return f"name '{token.value}'"
    if token.type in ("NUMBER", "INT"):
        return f"number {token.value}"
    if token.type == "STRING":
        return f"text {token.value}"
    if token.type == "IMPORT_PATH":
        return f"import path '{token.value}'"
    return f"'{token.value}'"


def _open_block(exc: UnexpectedToken) -> tuple[str, lark.Token] | None:
    """The innermost block still open when the parser stopped: (description, its '{' token)."""
    import lark

    ip = getattr(exc, "interactive_parser", None)
    stack = list(getattr(getattr(ip, "parser_state", None), "value_stack", None) or ())
    closers = 0
    for i in range(len(stack) - 1, -1, -1):
        tok = stack[i]
        if isinstance(tok, lark.Token) and tok.type == "RBRACE":
            closers += 1
        if not (isinstance(tok, lark.Token) and tok.type == "LBRACE"):
            continue
        if closers:
            closers -= 1
            continue
        names: list[str] = []
        for j in range(i - 1, -1, -1):
            prev = stack[j]
            if not isinstance(prev, lark.Token):
                continue
            if prev.type == "IN":
                before = stack[j - 1] if j > 0 else None
                name = before.value if isinstance(before, lark.Token) else "?"
                return f"the values of '{name}'", tok
            if prev.type in _BLOCKS:
                kind = _BLOCKS[prev.type]
                if prev.type == "LEARNING" and names:
                    return f"learning of subset '{names[-1]}'", tok
                if names and prev.type in ("EVENT", "ALGORITHM", "COMMAND", "SCENARIO", "CHAIN"):
                    return f"{kind} '{names[-1]}'", tok
                return kind, tok
            if prev.type == "NAME":
                names.append(prev.value)
        return "block", tok
    return None


def _accepted(exc: UnexpectedToken) -> set[str]:
    """The terminals the parser could really take here.

    ``exc.expected`` comes from a merged LALR state and may list terminals of other contexts
    (an algorithm's items after an event's specification); the interactive parser tries each.
    """
    ip = getattr(exc, "interactive_parser", None)
    if ip is not None:
        try:
            return set(ip.accepts())
        except Exception:  # noqa: BLE001 - fall back to Lark's own list  # pragma: no cover
            pass
    return {e for e in (exc.expected or ()) if isinstance(e, str)}


def _context(exc: UnexpectedToken) -> str:
    block = _open_block(exc)
    return f" in {block[0]}" if block else ""


#: At most this many alternatives are listed in "expected ..." messages.
_MAX_LISTED = 12


def _expected(names: set[str] | frozenset[str]) -> str:
    texts = sorted({_terminal_text(n) for n in names if not n.startswith("__IGNORE")})
    words = [t for t in texts if t[1:2].isalpha() or t == "'}'" or not t.startswith("'")]
    if len(texts) > _MAX_LISTED and words:
        texts = words  # after a complete expression: list the items, not every operator
    if len(texts) > _MAX_LISTED:
        texts = texts[:_MAX_LISTED] + ["..."]
    if not texts:
        return ""
    if len(texts) == 1:
        return texts[0]
    lead = "one of " if len(texts) > 2 else ""
    return lead + ", ".join(texts[:-1]) + " or " + texts[-1]


def _eof_span(text: str, filename: str) -> Span:
    stripped = text.rstrip()
    line = stripped.count("\n") + 1
    column = len(stripped) - (stripped.rfind("\n") + 1) + 1
    return Span(filename, line, max(column, 1))


def _translate(exc: UnexpectedInput, text: str, filename: str) -> HgdlSyntaxError:
    from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken

    if isinstance(exc, UnexpectedCharacters):
        span = Span(filename, exc.line, exc.column)
        char = exc.char
        if char == '"':
            return HgdlSyntaxError("unterminated text: a quoted text must end on its line", span)
        shown = repr(char)[1:-1] if char.isprintable() else f"\\x{ord(char):02x}"
        return HgdlSyntaxError(f"unexpected character '{shown}'", span)
    if isinstance(exc, UnexpectedToken):
        token = exc.token
        expected = _accepted(exc)
        block = _open_block(exc)
        at_end = token.type == "$END"
        span = _eof_span(text, filename) if at_end else Span(
            filename, token.line or 1, token.column or 1, token.end_line, token.end_column
        )
        top_level = token.type in _TOP_LEVEL or (
            token.type in ("NAME", "PREMISE") and token.value.upper() in _TOP_LEVEL)
        if block and "RBRACE" in expected and (at_end or top_level):
            desc, brace = block
            found = "" if at_end else f" before {_token_text(token)}"
            return HgdlSyntaxError(
                f"expected '}}' to close {desc} opened at {brace.line}:{brace.column}{found}", span
            )
        message = f"unexpected {_token_text(token)}{_context(exc)}"
        if token.type == "EQUAL" and "COMMA" in expected and block and block[0] == "parameters":
            message += ": missing ',' before the name in front of '='?"
        elif expected:
            message += f": expected {_expected(expected)}"
        return HgdlSyntaxError(message, span)
    if isinstance(exc, UnexpectedEOF):  # pragma: no cover - LALR reports $END as a token
        return HgdlSyntaxError("unexpected end of file", _eof_span(text, filename))
    return HgdlSyntaxError(str(exc).splitlines()[0], Span(filename, 1, 1))  # pragma: no cover


def _check_depth(tree: lark.Tree, filename: str) -> None:
    """Reject trees nested deeper than :data:`MAX_DEPTH` (iteratively: no recursion)."""
    import lark

    stack: list[tuple[lark.Tree, int]] = [(tree, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            meta = node.meta
            line = getattr(meta, "line", 1) if not meta.empty else 1
            column = getattr(meta, "column", 1) if not meta.empty else 1
            raise HgdlSyntaxError(
                f"nested too deeply (more than {MAX_DEPTH} levels)", Span(filename, line, column)
            )
        for child in node.children:
            if isinstance(child, lark.Tree):
                stack.append((child, depth + 1))
