"""``hgdl lsp``: the Language Server Protocol server for ``.hgd`` files (pygls over stdio).

Features: diagnostics on open and on every change (syntax errors with recovery, every semantic
problem and warning, with ranges and severities), hover, go to definition, find references,
completion, document symbols, rename (with prepare).  The analysis is :mod:`hgdl.lsp.analysis`,
the names :mod:`hgdl.lsp.index`; this module only speaks the protocol.

Robustness: a request whose parameters do not match the protocol gets an ``InvalidParams`` error
response (pygls alone would log it and never answer); positions outside the document give an
empty result; a handler that fails answers with an error and the server keeps serving.

Settings (``initializationOptions`` or ``workspace/didChangeConfiguration`` under ``hgdl``):
``importImplementations`` (default false) imports the implementation and world-model paths of
the file as ``hgdl check`` does; by default no user code runs.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from lsprotocol import types as lsp
from pygls.exceptions import JsonRpcException, JsonRpcInvalidParams
from pygls.lsp.server import LanguageServer
from pygls.protocol import LanguageServerProtocol
from pygls.workspace import TextDocument

from hgdl import __version__
from hgdl.errors import Diagnostic, Span
from hgdl.lsp.analysis import Analysis, analyze_source
from hgdl.lsp.completion import KEYWORDS, complete
from hgdl.lsp.hover import hover_text
from hgdl.lsp.index import Index, Key, Occurrence, build_index, span_range

__all__ = ["HgdlLanguageServer", "main"]

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_KIND_NAMES = {"variable": "state variable"}
_COMPLETION_KINDS = {
    "keyword": lsp.CompletionItemKind.Keyword,
    "value": lsp.CompletionItemKind.EnumMember,
    "event": lsp.CompletionItemKind.Event,
    "nonterminal": lsp.CompletionItemKind.Class,
    "variable": lsp.CompletionItemKind.Variable,
    "output": lsp.CompletionItemKind.Field,
    "parameter": lsp.CompletionItemKind.Property,
    "function": lsp.CompletionItemKind.Function,
}


@dataclass
class _Open:
    """What the server keeps of one open document."""

    analysis: Analysis
    index: Index


@dataclass
class _Malformed:
    """A request that could not be read as its method's parameters: answered with an error."""

    id: Any
    error: JsonRpcException
    jsonrpc: str = "2.0"


class _Protocol(LanguageServerProtocol):
    """pygls's protocol, answering malformed requests instead of only logging them."""

    def structure_message(self, data: dict[str, Any]) -> Any:
        try:
            return super().structure_message(data)
        except JsonRpcException as exc:
            if isinstance(data, dict) and "id" in data and "method" in data:
                return _Malformed(data["id"], exc)
            raise

    def handle_message(self, message: Any) -> None:
        if isinstance(message, _Malformed):
            error = lsp.ResponseError(code=JsonRpcInvalidParams.CODE,
                                      message=f"invalid parameters: {message.error.message}")
            self._send_response(message.id, error=error)
            return
        super().handle_message(message)


class HgdlLanguageServer(LanguageServer):
    """The hgdl server: one :class:`_Open` per open document, re-analysed on every change."""

    def __init__(self) -> None:
        super().__init__("hgdl", __version__, protocol_cls=_Protocol,
                         text_document_sync_kind=lsp.TextDocumentSyncKind.Incremental)
        self.documents: dict[str, _Open] = {}
        self.import_implementations = False

    # ------------------------------------------------------------------ analysis
    def refresh(self, uri: str) -> None:
        """Analyse a document again and publish its diagnostics."""
        doc = self.workspace.get_text_document(uri)
        try:
            analysis = analyze_source(doc.source, _filename(uri), self.import_implementations)
        except Exception as exc:  # noqa: BLE001 - a bug here must not leave stale diagnostics
            logging.getLogger(__name__).error("analysis of %s failed: %r", uri, exc)
            analysis = Analysis([Diagnostic(
                f"hgdl lsp could not check this text ({type(exc).__name__}: {exc}); "
                "run 'hgdl check' on it", None)])
        index = build_index(analysis.document) if analysis.document is not None else Index()
        self.documents[uri] = _Open(analysis, index)
        diagnostics = [_diagnostic(d, doc) for d in analysis.diagnostics]
        self.text_document_publish_diagnostics(
            lsp.PublishDiagnosticsParams(uri=uri, diagnostics=diagnostics, version=doc.version))

    def lookup(self, uri: str, position: lsp.Position) -> tuple[_Open, Occurrence] | None:
        """The open document and the name at a client position (None outside any name)."""
        state = self.documents.get(uri)
        if state is None:
            return None
        doc = self.workspace.get_text_document(uri)
        point = _server_position(doc, position)
        if point is None:
            return None
        occ = state.index.at(*point)
        return (state, occ) if occ is not None else None


def _filename(uri: str) -> str:
    from pygls.uris import to_fs_path

    return to_fs_path(uri) or uri


def _server_position(doc: TextDocument, position: lsp.Position) -> tuple[int, int] | None:
    """(line, character in code points), or None when the position is outside the document."""
    lines = doc.lines
    if position.line < 0 or position.character < 0 or position.line > len(lines):
        return None
    if position.line == len(lines):
        return None if position.character or not lines else (position.line, 0)
    text = lines[position.line].rstrip("\r\n")
    if position.character > doc.position_codec.client_num_units(text):
        return None
    p = doc.position_codec.position_from_client_units(lines, lsp.Position(
        position.line, position.character))
    return p.line, p.character


def _client_range(doc: TextDocument, rng: tuple[tuple[int, int], tuple[int, int]]) -> lsp.Range:
    (sl, sc), (el, ec) = rng
    lines = doc.lines
    server = lsp.Range(lsp.Position(max(sl, 0), max(sc, 0)), lsp.Position(max(el, 0), max(ec, 0)))
    if not lines or el >= len(lines):
        return server
    return doc.position_codec.range_to_client_units(lines, server)


def _span_range(doc: TextDocument, span: Span | None) -> lsp.Range:
    if span is None:
        return lsp.Range(lsp.Position(0, 0), lsp.Position(0, 0))
    return _client_range(doc, span_range(span))


def _diagnostic(d: Diagnostic, doc: TextDocument) -> lsp.Diagnostic:
    severity = (lsp.DiagnosticSeverity.Warning if d.severity == "warning"
                else lsp.DiagnosticSeverity.Error)
    return lsp.Diagnostic(range=_span_range(doc, d.span), message=d.message, severity=severity,
                          source="hgdl")


def _location(uri: str, doc: TextDocument, span: Span) -> lsp.Location:
    return lsp.Location(uri=uri, range=_span_range(doc, span))


def _symbol_kind(kind: str) -> lsp.SymbolKind:
    return {
        "event": lsp.SymbolKind.Event, "algorithm": lsp.SymbolKind.Method,
        "command": lsp.SymbolKind.Function, "nonterminal": lsp.SymbolKind.Class,
        "scenario": lsp.SymbolKind.Module, "variable": lsp.SymbolKind.Variable,
        "environment": lsp.SymbolKind.Namespace, "estimator": lsp.SymbolKind.Field,
        "path": lsp.SymbolKind.Module,
    }.get(kind, lsp.SymbolKind.Object)


server = HgdlLanguageServer()


def _configure(options: Any) -> None:
    if isinstance(options, dict):
        options = options.get("hgdl", options)
        if isinstance(options, dict) and "importImplementations" in options:
            server.import_implementations = bool(options["importImplementations"])


@server.feature(lsp.INITIALIZE)
def _initialize(ls: HgdlLanguageServer, params: lsp.InitializeParams) -> None:
    _configure(params.initialization_options)


@server.feature(lsp.WORKSPACE_DID_CHANGE_CONFIGURATION)
def _did_change_configuration(ls: HgdlLanguageServer,
                              params: lsp.DidChangeConfigurationParams) -> None:
    _configure(params.settings)
    for uri in list(ls.documents):
        ls.refresh(uri)


@server.feature(lsp.TEXT_DOCUMENT_DID_OPEN)
def _did_open(ls: HgdlLanguageServer, params: lsp.DidOpenTextDocumentParams) -> None:
    ls.refresh(params.text_document.uri)


@server.feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
def _did_change(ls: HgdlLanguageServer, params: lsp.DidChangeTextDocumentParams) -> None:
    ls.refresh(params.text_document.uri)


@server.feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
def _did_close(ls: HgdlLanguageServer, params: lsp.DidCloseTextDocumentParams) -> None:
    ls.documents.pop(params.text_document.uri, None)
    ls.text_document_publish_diagnostics(
        lsp.PublishDiagnosticsParams(uri=params.text_document.uri, diagnostics=[]))


@server.feature(lsp.TEXT_DOCUMENT_HOVER)
def _hover(ls: HgdlLanguageServer, params: lsp.HoverParams) -> lsp.Hover | None:
    found = ls.lookup(params.text_document.uri, params.position)
    if found is None:
        return None
    state, occ = found
    doc = ls.workspace.get_text_document(params.text_document.uri)
    text = hover_text(occ, state.index, state.analysis.machine)
    return lsp.Hover(contents=lsp.MarkupContent(kind=lsp.MarkupKind.Markdown, value=text),
                     range=_client_range(doc, occ.range))


def _locations(ls: HgdlLanguageServer, uri: str, position: lsp.Position,
               spans_of: Callable[[_Open, Occurrence], Iterable[Span]]) -> list[lsp.Location]:
    """The locations of ``spans_of`` the symbol at ``position`` (none where there is none)."""
    found = ls.lookup(uri, position)
    if found is None:
        return []
    state, occ = found
    doc = ls.workspace.get_text_document(uri)
    return [_location(uri, doc, s) for s in spans_of(state, occ)]


@server.feature(lsp.TEXT_DOCUMENT_DEFINITION)
def _definition(ls: HgdlLanguageServer, params: lsp.DefinitionParams) -> list[lsp.Location]:
    return _locations(ls, params.text_document.uri, params.position,
                      lambda state, occ: state.index.symbols[occ.key].declarations)


@server.feature(lsp.TEXT_DOCUMENT_REFERENCES)
def _references(ls: HgdlLanguageServer, params: lsp.ReferenceParams) -> list[lsp.Location]:
    include = params.context.include_declaration
    return _locations(ls, params.text_document.uri, params.position,
                      lambda state, occ: sorted(state.index.spans(occ.key, include)))


@server.feature(lsp.TEXT_DOCUMENT_COMPLETION,
                lsp.CompletionOptions(trigger_characters=[" ", ">", ","]))
def _completion(ls: HgdlLanguageServer, params: lsp.CompletionParams) -> lsp.CompletionList:
    uri = params.text_document.uri
    state = ls.documents.get(uri)
    empty = lsp.CompletionList(is_incomplete=False, items=[])
    if state is None:
        return empty
    doc = ls.workspace.get_text_document(uri)
    point = _server_position(doc, params.position)
    if point is None:
        return empty
    line, character = point
    lines = doc.lines
    before = "".join(lines[:line]) + (lines[line][:character] if line < len(lines) else "")
    has_header = re.search(r"^\s*machine\b", before, re.MULTILINE) is not None
    items = [lsp.CompletionItem(label=c.label, kind=_COMPLETION_KINDS.get(c.kind),
                                detail=c.detail or c.kind)
             for c in complete(before, state.index, has_header)]
    return lsp.CompletionList(is_incomplete=False, items=items)


def _children(state: _Open, doc: TextDocument, kind: str, scope: str) -> list[lsp.DocumentSymbol]:
    out = []
    for key, symbol in state.index.symbols.items():
        if key.kind == kind and key.scope == scope and symbol.declarations:
            rng = _span_range(doc, symbol.declarations[0])
            out.append(lsp.DocumentSymbol(name=key.name, detail=_KIND_NAMES.get(kind, kind),
                                          kind=_symbol_kind(kind), range=rng,
                                          selection_range=rng))
    return sorted(out, key=lambda s: (s.range.start.line, s.range.start.character))


@server.feature(lsp.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
def _document_symbols(ls: HgdlLanguageServer,
                      params: lsp.DocumentSymbolParams) -> list[lsp.DocumentSymbol]:
    from hgdl.language import syntax as sx

    state = ls.documents.get(params.text_document.uri)
    if state is None or state.analysis.document is None:
        return []
    doc = ls.workspace.get_text_document(params.text_document.uri)
    out: list[lsp.DocumentSymbol] = []
    for item in state.analysis.document.items:
        rng = _span_range(doc, item.span)
        if isinstance(item, sx.Environment):
            out.append(lsp.DocumentSymbol(
                name="environment", kind=_symbol_kind("environment"), range=rng,
                selection_range=lsp.Range(rng.start, rng.start),
                children=_children(state, doc, "variable", "")
                + _children(state, doc, "estimator", "")))
        elif isinstance(item, sx.Event | sx.Command | sx.Scenario):
            kind = {sx.Event: "event", sx.Command: "command", sx.Scenario: "scenario"}[type(item)]
            children = (_children(state, doc, "algorithm", item.name.text) if kind == "event"
                        else _children(state, doc, "nonterminal", item.name.text)
                        if kind == "command" else [])
            out.append(lsp.DocumentSymbol(
                name=item.name.text, detail=kind, kind=_symbol_kind(kind), range=rng,
                selection_range=_span_range(doc, item.name.span), children=children))
    return out


def _rename_problem(index: Index, key: Key, new_name: str) -> str | None:
    if key.kind == "path":
        return "an import path names Python code: rename the function there"
    if not _IDENTIFIER.match(new_name):
        return f"'{new_name}' is not a name (letters, digits and _, not starting with a digit)"
    if new_name in KEYWORDS:
        return f"'{new_name}' is a keyword of the language"
    if new_name != key.name and index.symbols.get(Key(key.kind, key.scope, new_name)):
        return f"there is already a {_KIND_NAMES.get(key.kind, key.kind)} '{new_name}'"
    if key.kind == "nonterminal" and index.symbols.get(Key("event", "", new_name)):
        return f"'{new_name}' is an event; a nonterminal may not have the name of an event"
    if key.kind == "event" and any(k.kind == "nonterminal" and k.name == new_name
                                   for k in index.symbols):
        return f"'{new_name}' is a nonterminal; a nonterminal may not have the name of an event"
    return None


@server.feature(lsp.TEXT_DOCUMENT_PREPARE_RENAME)
def _prepare_rename(ls: HgdlLanguageServer,
                    params: lsp.PrepareRenameParams) -> lsp.Range | None:
    found = ls.lookup(params.text_document.uri, params.position)
    if found is None:
        return None
    if found[1].key.kind == "path":  # Python code, not a name of the file
        return None
    doc = ls.workspace.get_text_document(params.text_document.uri)
    return _client_range(doc, found[1].range)


@server.feature(lsp.TEXT_DOCUMENT_RENAME)
def _rename(ls: HgdlLanguageServer, params: lsp.RenameParams) -> lsp.WorkspaceEdit | None:
    found = ls.lookup(params.text_document.uri, params.position)
    if found is None:
        return None
    state, occ = found
    if state.analysis.syntax_errors:  # the broken items are not indexed: renaming would miss uses
        n = state.analysis.syntax_errors
        raise JsonRpcInvalidParams(f"fix the syntax error{'s' if n > 1 else ''} first ({n}): "
                                   "uses inside the broken items would not be renamed")
    problem = _rename_problem(state.index, occ.key, params.new_name)
    if problem is not None:
        raise JsonRpcInvalidParams(problem)
    doc = ls.workspace.get_text_document(params.text_document.uri)
    edits = [lsp.TextEdit(range=_span_range(doc, s), new_text=params.new_name)
             for s in sorted(state.index.spans(occ.key))]
    return lsp.WorkspaceEdit(changes={params.text_document.uri: edits})


class _OneLine(logging.Formatter):
    """Log records as one line each: the message, never a traceback."""

    def formatException(self, ei: Any) -> str:  # noqa: N802 - logging's name
        return ""

    def formatStack(self, stack_info: str) -> str:  # noqa: N802 - logging's name
        return ""


def main() -> int:
    """Serve on stdin/stdout until the client sends ``exit`` (or closes the stream)."""
    handler = logging.StreamHandler()  # stderr: the editor's log of the server
    handler.setFormatter(_OneLine("hgdl lsp: %(levelname)s: %(message)s"))
    logging.basicConfig(level=logging.ERROR, handlers=[handler])
    server.start_io()
    return 0
