"""What the language server knows about one open text: its diagnostics and its syntax.

:func:`analyze_source` runs the same stages as ``hgdl check`` (parse, build, analyze) on an
editor's buffer and never raises for bad input:

* **Several syntax errors per file.**  Lark's LALR parser stops at the first error.  The
  server parses each top-level item (``event``, ``command``, ``scenario``, ... written at column
  1) on its own, as if the items before it were fine, and reports the first error of the whole
  text (exactly ``hgdl check``'s) followed by the first error of each broken item after it: one
  per broken item, at most :data:`MAX_SYNTAX_ERRORS`.  Top-level items are independent in the
  grammar (``start: header _item*``), so this recovery point cannot cause the cascades that
  resuming inside a block does (Lark's ``on_error`` skips a token and goes on in the middle of
  the block, then reports every later token of it).  The items that parse form the document,
  so navigation keeps working while the file has syntax errors; semantic checks wait until the
  syntax is right (as ``hgdl check`` does).  The same pieces make edits cheap: an unchanged item
  is not parsed again.  A text that does not start with its header is recovered by blanking the
  item holding each error (every newline kept, so spans stay exact) and parsing again.
* **No user code runs.**  Implementations and the world model are given to the analysis as
  stand-ins that accept any arguments, so their import paths are checked only by the grammar
  (and their top-level package by :func:`importlib.util.find_spec`, which runs nothing).  With
  ``import_implementations`` the file's paths are imported as ``hgdl check`` does.
"""

from __future__ import annotations

import importlib.util
import re
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from hgdl.errors import Diagnostic, HgdlError, HgdlSyntaxError, Span
from hgdl.language import build, parse
from hgdl.language import syntax as sx
from hgdl.language.parse import MAX_TEXT_CHARS

__all__ = ["MAX_LIVE_CHARS", "MAX_SYNTAX_ERRORS", "Analysis", "analyze_source",
           "top_level_starts"]

#: At most this many syntax errors are reported per text (then the rest is not re-parsed).
MAX_SYNTAX_ERRORS = 20
#: Texts longer than this are not checked as they are typed (``hgdl check`` takes up to
#: :data:`~hgdl.language.parse.MAX_TEXT_CHARS`): parsing them would hold the server for seconds
#: at every keystroke.  Real descriptions are a few thousand characters.
MAX_LIVE_CHARS = 200_000

#: Keywords that start a top-level item: the recovery points of the parser.
TOP_LEVEL_KEYWORDS = ("machine", "outcomes", "world", "environment", "learning", "simulation",
                      "event", "normalize", "command", "commands", "scenario")
_TOP_LEVEL = re.compile(r"^(?:" + "|".join(TOP_LEVEL_KEYWORDS) + r")\b", re.MULTILINE)
_NOT_NEWLINE = re.compile(r"[^\n]")


@dataclass
class Analysis:
    """The result for one text: diagnostics in file order, the (recovered) syntax, the machine.

    ``document`` is None only when not even the header could be parsed; ``machine`` is the
    checked model (``hgdl.model.Machine``) when the text has no error, else None.
    """

    diagnostics: list[Diagnostic] = field(default_factory=list)
    document: sx.Document | None = None
    machine: Any | None = None
    syntax_errors: int = 0


def top_level_starts(text: str) -> list[int]:
    """Offsets of the lines that start with a top-level keyword at column 1."""
    return [m.start() for m in _TOP_LEVEL.finditer(text)]


def _offset(text: str, line_starts: list[int], span: Span) -> int:
    line = min(max(span.line, 1), len(line_starts))
    return min(line_starts[line - 1] + max(span.column, 1) - 1, len(text))


def _line_starts(text: str) -> list[int]:
    starts = [0]
    starts.extend(m.end() for m in re.finditer("\n", text))
    return starts


def _recovery_region(text: str, starts: list[int], error_at: int) -> tuple[int, int]:
    """The characters to blank so that parsing resumes after the item holding ``error_at``."""
    before = [s for s in starts if s < error_at]
    after = [s for s in starts if s > error_at]
    end = after[0] if after else len(text)
    if error_at in starts:  # at the start of an item: the previous one was left open
        return (before[-1] if before else error_at), error_at
    if not before or text.startswith("machine", before[-1]) and before[-1] == starts[0]:
        return error_at, end  # inside the header: drop the rest of it only
    return before[-1], end


# --------------------------------------------------------------------------- item by item
@dataclass(frozen=True)
class _Piece:
    """One top-level item (the header with what precedes the next item, for the first) as
    parsed on its own: its items, or the first syntax error in it."""

    header: sx.Header | None
    items: tuple[sx.Item, ...]
    error: Diagnostic | None
    start: int
    end: int


#: Parsed pieces by (file, first line, text): an edit re-parses only the items it touches.
_PIECES: OrderedDict[tuple[str, int, str], tuple[sx.Header | None, tuple[sx.Item, ...],
                                                 Diagnostic | None]] = OrderedDict()
_MAX_CACHED_PIECES = 4096


def _parse_pieces(text: str, filename: str) -> list[_Piece] | None:
    """The text's top-level items, each parsed on its own; parses of unchanged ones are reused.

    Items start at a top-level keyword in column 1 and cannot share a token (tokens do not span
    lines), so when every piece parses, the grammar's ``header _item*`` parses the whole text to
    the same tree.  Each piece is parsed on the line where it stands (after a stand-in header
    and newlines), so its spans are those of the whole text.  None when the text does not start
    with the header.
    """
    starts = top_level_starts(text)
    if not starts or not text.startswith("machine", starts[0]) or not _only_comments(
            text[:starts[0]]):
        return None
    bounds = [0] + starts[1:] + [len(text)]
    pieces: list[_Piece] = []
    line = 1
    for i in range(len(bounds) - 1):
        piece = text[bounds[i]:bounds[i + 1]]
        key = (filename, line, piece)
        parsed = _PIECES.get(key)
        if parsed is None:
            # a piece after the header is parsed after a stand-in header on line 1
            padded = piece if i == 0 else "machine _" + "\n" * (line - 1) + piece
            try:
                node = build(parse(padded, filename), padded, filename)
                parsed = (node.header if i == 0 else None, node.items, None)
            except HgdlError as err:
                parsed = (None, (), err.diagnostics[0])
            _PIECES[key] = parsed
            if len(_PIECES) > _MAX_CACHED_PIECES:
                _PIECES.popitem(last=False)
        else:
            _PIECES.move_to_end(key)
        pieces.append(_Piece(*parsed, start=bounds[i], end=bounds[i + 1]))
        line += piece.count("\n")
    return pieces


def _only_comments(text: str) -> bool:
    return all(not ln.strip() or ln.lstrip().startswith("#") for ln in text.splitlines())


def _document(filename: str, header: sx.Header | None, pieces: list[_Piece]) -> sx.Document:
    """The document of the pieces (with a stand-in header when the header did not parse)."""
    at = Span(filename, 1, 1)
    return sx.Document(filename, header or sx.Header(sx.Name("", at), "", at),
                       tuple(i for p in pieces for i in p.items))


def _parse_recovering(text: str, filename: str) -> tuple[list[Diagnostic], sx.Document | None]:
    """Every syntax error (one per broken top-level item) and the document of the others.

    The first error is the whole text's (``hgdl check``'s); the later ones are those of the
    broken items after it, each parsed on its own.
    """
    if len(text) > MAX_TEXT_CHARS or "\x00" in text:
        try:
            parse(text, filename)
        except HgdlSyntaxError as err:
            return list(err.diagnostics), None
    pieces = _parse_pieces(text, filename)
    if pieces is not None and not any(p.error for p in pieces):
        return [], _document(filename, pieces[0].header, pieces)
    try:
        return [], build(parse(text, filename), text, filename)
    except HgdlSyntaxError as err:
        first = err.diagnostics[0]
    if pieces is None or first.span is None:
        return _reparse_recovering(text, filename, first)
    at = _offset(text, _line_starts(text), first.span)
    blamed = next(i for i, p in enumerate(pieces) if p.start <= at < p.end or i == len(pieces) - 1)
    if at == pieces[blamed].start and blamed > 0:  # at an item's start: the previous one is open
        blamed -= 1
    later = [p.error for p in pieces[blamed + 1:] if p.error is not None and p.error != first]
    kept = [p for i, p in enumerate(pieces) if i != blamed and p.error is None]
    return [first, *later][:MAX_SYNTAX_ERRORS], _document(filename, pieces[0].header, kept)


def _reparse_recovering(text: str, filename: str,
                        first: Diagnostic) -> tuple[list[Diagnostic], sx.Document | None]:
    """Recovery without item pieces (the text does not start with its header): blank the item
    holding each error and parse the whole text again."""
    diagnostics = [first]
    line_starts = _line_starts(text)
    current = text
    last_error = -1
    error = first
    while True:
        span = error.span
        if span is None or len(diagnostics) >= MAX_SYNTAX_ERRORS:
            return diagnostics, None
        at = _offset(current, line_starts, span)
        start, end = _recovery_region(current, top_level_starts(current), at)
        if end <= start or at == last_error:
            return diagnostics, None
        last_error = at
        current = current[:start] + _NOT_NEWLINE.sub(" ", current[start:end]) + current[end:]
        try:
            return diagnostics, build(parse(current, filename), current, filename)
        except HgdlSyntaxError as err:
            error = err.diagnostics[0]
            diagnostics.append(error)


def _accept_anything(*args: object, **kwargs: object) -> None:
    """Stands for an implementation or world model the editor does not import."""


def _stand_ins(document: sx.Document) -> dict[str, Callable[..., Any]]:
    out: dict[str, Callable[..., Any]] = {}
    for item in document.items:
        if isinstance(item, sx.ImportRef):
            out["world"] = _accept_anything
        elif isinstance(item, sx.Environment):  # monitors and their classifiers
            for m in item.items:
                if isinstance(m, sx.Monitor):
                    out[f"monitor:{m.name.text}"] = _accept_anything
                    if m.classify is not None:
                        out[f"classify:{m.name.text}"] = _accept_anything
        elif isinstance(item, sx.Event):
            for a in item.items:
                if isinstance(a, sx.Algorithm) and any(
                        isinstance(i, sx.ImportRef) for i in a.items):
                    out[f"{item.name.text}.{a.name.text}"] = _accept_anything
    return out


def import_refs(document: sx.Document) -> list[sx.ImportRef]:
    """Every ``world``, ``implementation``, monitor and classifier path of the document, in
    file order."""
    refs: list[sx.ImportRef] = []
    for item in document.items:
        if isinstance(item, sx.ImportRef):
            refs.append(item)
        elif isinstance(item, sx.Environment):
            for m in item.items:
                if isinstance(m, sx.Monitor):
                    refs.extend(r for r in (m.ref, m.classify) if r is not None)
        elif isinstance(item, sx.Event):
            for a in item.items:
                if isinstance(a, sx.Algorithm):
                    refs.extend(i for i in a.items if isinstance(i, sx.ImportRef))
    return refs


def _package_warnings(document: sx.Document) -> list[Diagnostic]:
    """A warning for each import path whose top-level package cannot be found (runs no code)."""
    out: list[Diagnostic] = []
    found: dict[str, bool] = {}
    for ref in import_refs(document):
        if ref.path is None:  # given from Python: nothing to find here
            continue
        package = ref.path.partition(":")[0].split(".")[0]
        if package not in found:
            try:
                found[package] = importlib.util.find_spec(package) is not None
            except (ImportError, ValueError):
                found[package] = False
        if not found[package]:
            out.append(Diagnostic(
                f"no package '{package}' for '{ref.path}' in the editor's Python (implementations "
                "are not imported here; 'hgdl check' imports them)", ref.span, "warning"))
    return out


def analyze_source(text: str, filename: str, import_implementations: bool = False) -> Analysis:
    """Diagnostics, syntax and machine of one editor buffer (never raises for bad input)."""
    from hgdl.model import analyze  # the model's public build function

    result = Analysis()
    if MAX_LIVE_CHARS < len(text) <= MAX_TEXT_CHARS and "\x00" not in text:
        result.diagnostics = [Diagnostic(
            f"too large to check while editing ({len(text)} characters; the editor checks up to "
            f"{MAX_LIVE_CHARS}): run 'hgdl check' on the file", Span(filename, 1, 1), "warning")]
        return result
    syntax_errors, document = _parse_recovering(text, filename)
    result.document = document
    result.syntax_errors = len(syntax_errors)
    if syntax_errors or document is None:
        result.diagnostics = syntax_errors
        return result
    implementations = None if import_implementations else _stand_ins(document)
    diagnostics: list[Diagnostic] = []
    try:
        machine = analyze(document, implementations, source=text)
    except HgdlError as err:
        diagnostics.extend(err.diagnostics)
    except RecursionError:  # pragma: no cover - the parser's depth limit comes first
        diagnostics.append(Diagnostic("description nested too deeply", Span(filename, 1, 1)))
    else:
        result.machine = machine
        diagnostics.extend(machine.warnings)
    if not import_implementations:
        diagnostics.extend(_package_warnings(document))
    result.diagnostics = sorted(diagnostics, key=lambda d: (
        (d.span.line, d.span.column) if d.span else (0, 0)))
    return result
