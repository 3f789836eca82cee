"""An index of the names of one document: where each is declared and where it is used.

Built from the syntax (:mod:`hgdl.language.syntax`, every name with its span), so it exists as soon
as the text parses - also while the file has semantic errors, and for the items the parser could
recover while it has syntax errors.  Names and their scopes follow the language:

* events, commands, scenarios and state variables are global;
* algorithms are local to their event (``e1.a11``), nonterminals to their command;
* an event is used in productions, ``normalize`` lines and a subset's ``estimate``; a state
  variable in ``sees``, schedules, ``chain``, ``initial``, sensors, monitors and ``estimate``;
  a nonterminal as a premise (its declaration), at the end
  of a consequent, in ``start`` and in a subset's ``learning``;
* an estimator (a ``sensor`` or ``monitor``, docs/state.md) is global, used in ``estimate
  VARIABLE by NAME`` (environment, scenario, event);
* the import paths of monitors and their classifiers (``monitor ... package.module:function``,
  ``classify package.module:function``) are indexed as ``path`` names: every use of the same
  path is a reference to it (it is declared in Python, not in the file, so it has no
  declaration here and is not renamed).

Positions are 0-based (line, character in code points); the server converts them for the client.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

from hgdl.errors import Span
from hgdl.language import syntax as sx

__all__ = ["Index", "Occurrence", "Symbol", "build_index", "span_range"]

#: ((line, character), (line, character)), 0-based, end exclusive.
Range = tuple[tuple[int, int], tuple[int, int]]

#: Kinds of names, as shown in hovers and symbols.
KINDS = ("event", "algorithm", "nonterminal", "variable", "scenario", "command", "estimator",
         "path")


def span_range(span: Span) -> Range:
    """The 0-based range of a span (a point span covers one character)."""
    start = (span.line - 1, span.column - 1)
    if span.end_line is None or span.end_column is None:
        return start, (start[0], start[1] + 1)
    return start, (span.end_line - 1, span.end_column - 1)


@dataclass(frozen=True)
class Key:
    """A name in its scope: ``("algorithm", "e1", "a11")``, ``("event", "", "e1")``."""

    kind: str
    scope: str
    name: str


@dataclass
class Symbol:
    """One declared (or only used) name: its declarations first, then its uses."""

    key: Key
    declarations: list[Span] = field(default_factory=list)
    references: list[Span] = field(default_factory=list)
    #: the syntax item that declares it (Event, Algorithm, Command, Scenario, Variable)
    item: object | None = None


@dataclass(frozen=True)
class Occurrence:
    """One written name, pointing at its symbol."""

    range: Range
    key: Key
    declaration: bool
    #: the production whose premise this is (premises only), for production hovers
    production: sx.Production | None = None


@dataclass
class Index:
    """Every occurrence of every name of a document, sorted by position."""

    symbols: dict[Key, Symbol] = field(default_factory=dict)
    occurrences: list[Occurrence] = field(default_factory=list)
    _starts: list[tuple[int, int]] = field(default_factory=list)

    def add(self, kind: str, scope: str, name: sx.Name, declaration: bool,
            item: object | None = None, production: sx.Production | None = None) -> None:
        key = Key(kind, scope, name.text)
        symbol = self.symbols.setdefault(key, Symbol(key))
        (symbol.declarations if declaration else symbol.references).append(name.span)
        if declaration and symbol.item is None:
            symbol.item = item
        self.occurrences.append(Occurrence(span_range(name.span), key, declaration, production))

    def finish(self) -> Index:
        self.occurrences.sort(key=lambda o: o.range)
        self._starts = [o.range[0] for o in self.occurrences]
        return self

    def at(self, line: int, character: int) -> Occurrence | None:
        """The occurrence under (or just after, as editors place the cursor) a position."""
        i = bisect.bisect_right(self._starts, (line, character)) - 1
        if 0 <= i < len(self.occurrences):
            occ = self.occurrences[i]
            (sl, sc), (el, ec) = occ.range
            if (sl, sc) <= (line, character) <= (el, ec):
                return occ
        return None

    def names(self, kind: str, scope: str = "") -> list[str]:
        """Declared names of a kind (in one scope), in file order."""
        found = [(s.declarations[0], k.name) for k, s in self.symbols.items()
                 if k.kind == kind and k.scope == scope and s.declarations]
        return [n for _, n in sorted(found)]

    def spans(self, key: Key, include_declaration: bool = True) -> list[Span]:
        symbol = self.symbols.get(key)
        if symbol is None:
            return []
        return (symbol.declarations if include_declaration else []) + symbol.references


def _environment(index: Index, env: sx.Environment, declares: bool) -> None:
    for item in env.items:
        if isinstance(item, sx.Variable):
            index.add("variable", "", item.name, declares, item)
        elif isinstance(item, sx.Schedule):
            for switch in item.switches:
                for a in switch.assignments:
                    index.add("variable", "", a.variable, False)
        elif isinstance(item, sx.ChainDecl):
            index.add("variable", "", item.variable, False)
        elif isinstance(item, sx.Initial):
            for a in item.assignments:
                index.add("variable", "", a.variable, False)
        elif isinstance(item, sx.Sensor | sx.Monitor | sx.Estimate):  # docs/state.md
            index.add("variable", "", item.variable, False)
            if isinstance(item, sx.Estimate):
                index.add("estimator", "", item.estimator, False)
            else:
                index.add("estimator", "", item.name, declares, item)
            if isinstance(item, sx.Monitor):
                for ref in (item.ref, item.classify):
                    if ref is not None and ref.path is not None:
                        index.add("path", "", sx.Name(ref.path, _path_span(ref)), False)


def _path_span(ref: sx.ImportRef) -> Span:
    """The span of a monitor's or classifier's import path (its token: one line)."""
    span = ref.span
    return Span(span.file, span.line, span.column, span.line, span.column + len(ref.path or ""))


def _command(index: Index, command: sx.Command, events: set[str]) -> None:
    scope = command.name.text
    premises = {p.premise.text for p in command.items if isinstance(p, sx.Production)}
    for item in command.items:
        if isinstance(item, sx.Production):
            index.add("nonterminal", scope, item.premise, True, item, production=item)
            for i, symbol in enumerate(item.symbols):
                last = i == len(item.symbols) - 1
                if last and (symbol.text in premises or symbol.text not in events):
                    index.add("nonterminal", scope, symbol, False)
                else:
                    index.add("event", "", symbol, False)
        elif isinstance(item, sx.StartSymbol):
            index.add("nonterminal", scope, item.name, False)
        elif isinstance(item, sx.SubsetLearning):
            index.add("nonterminal", scope, item.premise, False)
        elif isinstance(item, sx.SubsetEstimate):
            index.add("nonterminal", scope, item.premise, False)
            index.add("variable", "", item.variable, False)
            index.add("event", "", item.event, False)


def build_index(document: sx.Document) -> Index:
    """The index of a (possibly recovered) document."""
    index = Index()
    events = {i.name.text for i in document.items if isinstance(i, sx.Event)}
    for item in document.items:
        if isinstance(item, sx.Environment):
            _environment(index, item, True)
        elif isinstance(item, sx.Event):
            index.add("event", "", item.name, True, item)
            for e in item.items:
                if isinstance(e, sx.Sees):
                    for v in e.variables:
                        index.add("variable", "", v, False)
                elif isinstance(e, sx.Estimate):
                    index.add("variable", "", e.variable, False)
                    index.add("estimator", "", e.estimator, False)
                elif isinstance(e, sx.Algorithm):
                    index.add("algorithm", item.name.text, e.name, True, e)
        elif isinstance(item, sx.Normalize):
            for n in item.events:
                index.add("event", "", n, False)
        elif isinstance(item, sx.Command):
            index.add("command", "", item.name, True, item)
            _command(index, item, events)
        elif isinstance(item, sx.Scenario):
            index.add("scenario", "", item.name, True, item)
            for s in item.items:
                if isinstance(s, sx.Environment):
                    _environment(index, s, False)
    return index.finish()
