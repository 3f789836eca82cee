"""The semantic checks of ``hgdl check``: each one a small named function.

Every check takes what it needs (syntax nodes, resolved names, numbers) and a
:class:`Diagnostics` collector; it reports each problem at the offending node's span and returns
a usable value where it can, so that :func:`hgdl.model.bind.analyze` reports *all* problems of
a file in one run.
"""

from __future__ import annotations

import importlib
import inspect
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import field
from typing import Any, TypeVar

from hgdl.errors import Diagnostic, Span
from hgdl.language import syntax as sx
from hgdl.model.machine import SchemeChoice
from hgdl.records import record

T = TypeVar("T")

#: Tolerance of "sums to 1" checks (probabilities, Markov rows).
SUM_TOLERANCE = 1e-9
#: Largest accepted recursion bound (productions in one derivation).
MAX_BOUND = 10_000

__all__ = [
    "Diagnostics", "MAX_BOUND", "SUM_TOLERANCE", "check_bound",
    "check_choice", "check_count", "check_forgetting", "check_fraction", "check_keywords",
    "check_markov_rows", "check_normalized_costs", "check_probabilities", "check_productive",
    "check_reachable", "check_recursion", "check_regular", "check_reliability_table",
    "check_scheme", "scheme_name_problem", "scheme_parameter_problem",
    "check_single", "check_supplied", "check_unique", "import_callable", "suggest",
    "warn_unused", "warn_unused_parameters",
]


@record
class Diagnostics:
    """Collects the problems of one file."""

    items: list[Diagnostic] = field(default_factory=list)

    def error(self, message: str, span: Span | None) -> None:
        self.items.append(Diagnostic(message, span))

    def warning(self, message: str, span: Span | None) -> None:
        """Something legal that is probably a mistake; it does not make the file invalid."""
        self.items.append(Diagnostic(message, span, "warning"))

    @property
    def warnings(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.sorted() if d.severity == "warning")

    def __bool__(self) -> bool:
        return any(d.severity == "error" for d in self.items)

    def sorted(self) -> list[Diagnostic]:
        """By position (diagnostics without a span first), stable."""
        return sorted(self.items, key=lambda d: (d.span.line, d.span.column) if d.span else (0, 0))


def warn_unused(machine: Any, spans: dict[str, Span | None], d: Diagnostics) -> None:
    """Warn about events no production uses and state variables no event sees.

    Neither is an error - a file can hold events for later - but both usually mean a typo or a
    forgotten ``sees``: an unused event never runs, and a variable no event sees changes nothing
    the machine learns.
    """
    used = {e for p in machine.productions for e in p.events}
    for event in machine.events:
        if event.name not in used:
            d.warning(f"event '{event.name}' is used by no production: it never runs", event.span)
    seen = {v for e in machine.events for v in e.sees}
    for variable in machine.environment.variables:
        if variable.name not in seen:
            d.warning(f"state variable '{variable.name}' is seen by no event: it changes no "
                      f"reliability the machine learns", spans.get(variable.name, variable.span))


def suggest(name: str, known: Iterable[str]) -> str:
    """`` (did you mean 'e3'?)`` for the closest known name, or the empty string."""
    import difflib  # here: only an error suggests a name

    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _at(span: Span) -> str:
    return f"{span.line}:{span.column}"


# ----------------------------------------------------------------------------- names
def check_unique(names: Iterable[sx.Name], what: str, diags: Diagnostics,
                 owner: str = "") -> dict[str, sx.Name]:
    """Report a name declared twice (``duplicate event 'e1' (first declared at 3:7)``).

    Returns the first declaration of each name, in declaration order.
    """
    first: dict[str, sx.Name] = {}
    for n in names:
        if n.text in first:
            at = _at(first[n.text].span)
            where = f" in {owner}" if owner else ""
            diags.error(f"duplicate {what} '{n.text}'{where} (first declared at {at})", n.span)
        else:
            first[n.text] = n
    return first


def check_single(items: Sequence[Any], cls: type[T], what: str, owner: str,
                 diags: Diagnostics) -> T | None:
    """The one item of class ``cls`` among ``items``; a second one is an error."""
    found = [i for i in items if isinstance(i, cls)]
    for extra in found[1:]:
        diags.error(f"duplicate '{what}' in {owner} (first at {_at(found[0].span)})", extra.span)  # type: ignore[attr-defined]
    return found[0] if found else None


#: For each ``kinds`` :func:`check_singles` was given: the indices of its classes an item of
#: each type seen is an instance of.
_KINDS_OF_TYPE: dict[tuple[tuple[type, str], ...], dict[type, tuple[int, ...]]] = {}


def check_singles(items: Sequence[Any], kinds: Sequence[tuple[type, str]], owner: str,
                  diags: Diagnostics) -> list[Any]:
    """:func:`check_single` of each ``(cls, what)`` of ``kinds``, in that order (the same
    diagnostics in the same order), over one pass through ``items``."""
    found: list[list[Any]] = [[] for _ in kinds]
    matched = _KINDS_OF_TYPE.setdefault(tuple(kinds), {})  # a tuple is its own tuple
    for item in items:
        of_type = matched.get(type(item))
        if of_type is None:  # the kinds an item of this type is an instance of, found once
            of_type = matched[type(item)] = tuple(
                k for k, (cls, _) in enumerate(kinds) if isinstance(item, cls))
        for k in of_type:
            found[k].append(item)
    for (_, what), of_kind in zip(kinds, found, strict=True):
        for extra in of_kind[1:]:
            diags.error(f"duplicate '{what}' in {owner} (first at {_at(of_kind[0].span)})",
                        extra.span)
    return [of_kind[0] if of_kind else None for of_kind in found]


def check_choice(name: sx.Name, allowed: Sequence[str], what: str,
                 diags: Diagnostics) -> str | None:
    """A keyword value among ``allowed`` (``observed yes|no``)."""
    if name.text in allowed:
        return name.text
    options = " or ".join(f"'{a}'" for a in allowed)
    diags.error(f"{what} must be {options}, not '{name.text}'{suggest(name.text, allowed)}",
                name.span)
    return None


def scheme_name_problem(name: str) -> str | None:
    """Why ``name`` is not a registered learning scheme (with did-you-mean), or None."""
    from hgdl.schemes import registry  # the scheme classes (and numpy): only when one is named

    known = registry.names()
    if name in known:
        return None
    return (f"unknown learning scheme '{name}'{suggest(name, known)} "
            f"(registered: {', '.join(known)})")


def scheme_parameter_problem(scheme: str, key: str, value: float,
                             seen: Iterable[str] = ()) -> str | None:
    """Why ``key value`` is not a parameter of the registered ``scheme`` (unknown, given twice
    or out of its declared range), or None.  The file's ``scheme NAME { key value }`` and the
    command line's ``--scheme NAME:key=value`` say the same."""
    from hgdl.schemes import registry

    declared = {p.name: p for p in registry.scheme_class(scheme).parameters}
    if key not in declared:
        which = ", ".join(declared) or "none"
        return (f"scheme {scheme} has no parameter '{key}'{suggest(key, declared)} "
                f"(its parameters: {which})")
    if key in seen:
        return f"duplicate parameter '{key}' of scheme {scheme}"
    why = declared[key].problem(value)
    return None if why is None else f"parameter '{key}' of scheme {scheme} {why}"


def check_scheme(setting: sx.Setting, diags: Diagnostics) -> SchemeChoice | None:
    """A registered scheme name (did-you-mean otherwise) with parameters its class declares,
    each once and in its declared range."""
    from hgdl.schemes import registry  # the scheme classes (and numpy): only when one is named

    name = setting.value
    assert isinstance(name, sx.Name)
    if (why := scheme_name_problem(name.text)) is not None:
        diags.error(why, name.span)
        return None
    values: dict[str, float] = {}
    ok = True
    for p in setting.parameters:
        assert isinstance(p.value, sx.Number)
        why = scheme_parameter_problem(name.text, p.key, p.value.value, values)
        if why is not None:
            known = p.key in {q.name for q in registry.scheme_class(name.text).parameters}
            span = p.value.span if known and p.key not in values else p.span
            diags.error(why, span)
            ok = False
        else:
            values[p.key] = p.value.value
    if not ok:
        return None
    return SchemeChoice(name.text, tuple(values.items()))


def check_keywords(settings: Sequence[sx.Setting], owner: str, diags: Diagnostics) -> None:
    """A setting given twice in one block."""
    seen: dict[str, sx.Setting] = {}
    for s in settings:
        if s.key in seen:
            key = s.key.replace("forgetting.", "forgetting ")
            diags.error(f"duplicate '{key}' in {owner} (first at {_at(seen[s.key].span)})", s.span)
        else:
            seen[s.key] = s


# ----------------------------------------------------------------------------- numbers
def check_fraction(number: sx.Number, what: str, diags: Diagnostics) -> float | None:
    """A value in [0, 1] (reliabilities, probabilities, priors)."""
    if 0.0 <= number.value <= 1.0:
        return number.value
    diags.error(f"{what} must be in [0, 1], not {number.text}", number.span)
    return None


def check_forgetting(number: sx.Number, what: str, diags: Diagnostics) -> float | None:
    """A forgetting factor lambda in (0, 1] (eq. 7.1; 1 = no forgetting)."""
    if 0.0 < number.value <= 1.0:
        return number.value
    diags.error(f"forgetting factor for {what} must be in (0, 1] (1 means no forgetting), "
                f"not {number.text}", number.span)
    return None


def check_count(number: sx.Number, what: str, minimum: int, diags: Diagnostics) -> int | None:
    """A whole number >= ``minimum`` (runs, iterations, seed, switch iterations)."""
    v = number.value
    if not math.isfinite(v) or v != int(v):
        diags.error(f"{what} must be a whole number, not {number.text}", number.span)
        return None
    if v < minimum:
        diags.error(f"{what} must be at least {minimum}, not {number.text}", number.span)
        return None
    return int(v)


def check_bound(number: sx.Number, diags: Diagnostics) -> int | None:
    """A recursion bound in [1, MAX_BOUND]."""
    n = check_count(number, "the recursion bound", 1, diags)
    if n is not None and n > MAX_BOUND:
        diags.error(f"the recursion bound {n} is larger than {MAX_BOUND}", number.span)
        return None
    return n


def check_probabilities(
    given: Sequence[float | None], spans: Sequence[Span], what: str, span: Span,
    diags: Diagnostics,
) -> tuple[float, ...] | None:
    """Initial probabilities of one automaton: the given ones, the rest sharing the remainder.

    When every probability is given they must sum to 1 (within :data:`SUM_TOLERANCE`); when some
    are missing, those share ``1 - sum(given)`` equally (Jaynes' principle), which must not be
    negative; when none are given all are equal.
    """
    known = [p for p in given if p is not None]
    total = math.fsum(known)
    missing = len(given) - len(known)
    if missing == 0:
        if abs(total - 1.0) > SUM_TOLERANCE:
            diags.error(f"the probabilities of {what} sum to {total:.10g}, not 1", span)
            return None
        return tuple(float(p) for p in known)
    if total > 1.0 + SUM_TOLERANCE:
        diags.error(f"the given probabilities of {what} sum to {total:.10g}, more than 1", span)
        return None
    share = max(0.0, 1.0 - total) / missing
    return tuple(share if p is None else float(p) for p in given)


def check_markov_rows(chain: sx.ChainDecl, values: Sequence[str], diags: Diagnostics,
                      what: str | None = None, entry: str = "transition probability",
                      ) -> tuple[tuple[float, ...], ...] | None:
    """A transition matrix: one row per value of the variable, each a distribution.

    ``what`` names the table in messages (default: the Markov chain of the variable); a
    sensor's confusion table has the same shape and is checked here too.
    """
    table = what or f"the Markov chain of '{chain.variable.text}'"
    rows: dict[str, sx.ChainRow] = {}
    ok = True
    for row in chain.rows:
        if row.value.text not in values:
            diags.error(f"'{row.value.text}' is not a value of '{chain.variable.text}'"
                        f"{suggest(row.value.text, values)}", row.value.span)
            ok = False
        elif row.value.text in rows:
            diags.error(f"duplicate row '{row.value.text}' in {table}", row.value.span)
            ok = False
        else:
            rows[row.value.text] = row
    missing = [v for v in values if v not in rows]
    if missing and ok:
        diags.error(f"{table} is not square: no row for "
                    + ", ".join(f"'{m}'" for m in missing), chain.span)
        ok = False
    for row in rows.values():
        if len(row.entries) != len(values):
            diags.error(f"row '{row.value.text}' has {len(row.entries)} entries but "
                        f"'{chain.variable.text}' has {len(values)} values", row.span)
            ok = False
            continue
        for e in row.entries:
            ok &= check_fraction(e, entry, diags) is not None
        total = math.fsum(e.value for e in row.entries)
        if abs(total - 1.0) > SUM_TOLERANCE:
            diags.error(f"row '{row.value.text}' of {what or 'the Markov chain'} sums to "
                        f"{total:.10g}, not 1", row.span)
            ok = False
    if not ok:
        return None
    return tuple(tuple(e.value for e in rows[v].entries) for v in values)


# ----------------------------------------------------------------------------- reliability
def check_reliability_table(
    rel: sx.Reliability, sees: Sequence[str], domains: Mapping[str, Sequence[str]], owner: str,
    diags: Diagnostics,
) -> dict[tuple[str, ...], float] | None:
    """A reliability table keyed by the values of the event's ``sees`` variables, in order.

    ``reliability R`` gives every state the same R.  Every state must be listed once, with no
    unknown one, and every value must lie in [0, 1].
    """
    from itertools import product

    states = list(product(*(domains[v] for v in sees)))
    if rel.entries is None:
        assert rel.value is not None
        r = check_fraction(rel.value, f"reliability of {owner}", diags)
        return None if r is None else {s: r for s in states}
    if not sees:
        diags.error(f"{owner} belongs to an event that sees no state variable: write "
                    "'reliability R' instead of a table", rel.span)
        return None
    table: dict[tuple[str, ...], float] = {}
    ok = True
    for entry in rel.entries:
        key = tuple(n.text for n in entry.key)
        if len(key) != len(sees):
            diags.error(f"state ({', '.join(key)}) has {len(key)} value{'s' * (len(key) != 1)} "
                        f"but the event sees {len(sees)} variable{'s' * (len(sees) != 1)} "
                        f"({', '.join(sees)})", entry.span)
            ok = False
            continue
        bad = False
        for name, var in zip(entry.key, sees, strict=True):
            if name.text not in domains[var]:
                diags.error(f"'{name.text}' is not a value of '{var}'"
                            f"{suggest(name.text, domains[var])}", name.span)
                bad = True
        if bad:
            ok = False
            continue
        if key in table:
            diags.error(f"state ({', '.join(key)}) listed twice in the reliability table of "
                        f"{owner}", entry.span)
            ok = False
            continue
        r = check_fraction(entry.value, f"reliability of {owner}", diags)
        if r is None:
            ok = False
            continue
        table[key] = r
    missing = [s for s in states if s not in table]
    if missing and ok:
        listed = ", ".join("(" + ", ".join(s) + ")" if len(s) > 1 else s[0] for s in missing)
        diags.error(f"the reliability table of {owner} has no entry for state {listed}", rel.span)
        ok = False
    return table if ok else None


def check_normalized_costs(costs: Mapping[str, float], spans: Mapping[str, Span],
                           diags: Diagnostics, hint: str = "") -> bool:
    """Normalized costs C must lie in [0, 1] (the cost function J = 1 - R + C, eq. 4.7)."""
    ok = True
    for name, c in costs.items():
        if not (math.isfinite(c) and 0.0 <= c <= 1.0):
            diags.error(f"cost {c:.6g} of algorithm {name} is outside [0, 1]{hint}", spans[name])
            ok = False
    return ok


# ----------------------------------------------------------------------------- grammars
def check_regular(symbols: Sequence[sx.Name], kinds: Sequence[str], diags: Diagnostics) -> bool:
    """A production ``A -> alpha B``: at most one nonterminal, and only at the end (Def. 3.2.1)."""
    ok = True
    for i, (sym, kind) in enumerate(zip(symbols, kinds, strict=True)):
        if kind == "nonterminal" and i != len(symbols) - 1:
            diags.error(f"production is not regular: nonterminal '{sym.text}' must be the last "
                        "symbol (A -> e1 e2 B)", sym.span)
            ok = False
    return ok


def check_reachable(start: str, edges: Mapping[str, set[str]], first: Mapping[str, Span],
                    command: str, diags: Diagnostics) -> set[str]:
    """Nonterminals that cannot be reached from the command's start symbol."""
    seen = {start}
    stack = [start]
    while stack:
        for nxt in edges.get(stack.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                stack.append(nxt)
    for nt, span in first.items():
        if nt not in seen:
            diags.error(f"nonterminal '{nt}' cannot be reached from the start symbol '{start}' "
                        f"of command '{command}'", span)
    return seen


def check_productive(productions: Sequence[tuple[str, str | None]], first: Mapping[str, Span],
                     diags: Diagnostics) -> set[str]:
    """Nonterminals from which no finite task can be derived (every derivation loops)."""
    productive: set[str] = set()
    changed = True
    while changed:
        changed = False
        for premise, nxt in productions:
            if premise not in productive and (nxt is None or nxt in productive):
                productive.add(premise)
                changed = True
    for nt, span in first.items():
        if nt not in productive:
            diags.error(f"no finite task can be derived from '{nt}': every production of it "
                        "leads back to it", span)
    return productive


def check_recursion(edges: Mapping[str, set[str]], order: Sequence[str]) -> list[str] | None:
    """A cycle of nonterminals (``['A', 'B', 'A']``) or None when the grammar is not recursive."""
    color: dict[str, int] = {}
    for root in order:
        if color.get(root):
            continue
        path: list[str] = [root]
        iters = [iter(sorted(edges.get(root, ())))]
        color[root] = 1
        while iters:
            nxt = next(iters[-1], None)
            if nxt is None:
                color[path.pop()] = 2
                iters.pop()
                continue
            if color.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if not color.get(nxt):
                color[nxt] = 1
                path.append(nxt)
                iters.append(iter(sorted(edges.get(nxt, ()))))
    return None


# ----------------------------------------------------------------------------- imports
def _import_beside(module_name: str, description: str) -> Any:
    """Import ``module_name``; a module not found on the import path is looked up in the folder
    of the description naming it (that folder is then appended to ``sys.path``)."""
    import os
    import sys

    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        folder = os.path.dirname(os.path.abspath(description))
        top = module_name.split(".")[0]
        if exc.name != top or not os.path.isfile(description) or folder in sys.path:
            raise
        sys.path.append(folder)
        return importlib.import_module(module_name)


def warn_unused_parameters(parameters: sx.Parameters, cost: sx.Cost | None,
                           implementation: sx.ImportRef | None, owner: str,
                           diags: Diagnostics) -> None:
    """Warn about an algorithm's parameters that neither its cost nor its implementation's
    arguments use: nothing at run time reads them."""
    from hgdl.language.expressions import names_in

    used: set[str] = set(names_in(cost.expr)) if cost is not None else set()
    for arg in implementation.arguments if implementation is not None else ():
        used.update([arg.name.text] if arg.value is None else names_in(arg.value))
    for p in parameters.parameters:
        if p.name.text not in used:
            diags.warning(f"parameter '{p.name.text}' of algorithm {owner} is used by neither "
                          "its cost nor its implementation's arguments: it changes nothing",
                          p.name.span)


def check_supplied(key: str, ref: sx.ImportRef, table: bool, diags: Diagnostics) -> None:
    """A path-less ``implementation (args)`` (or ``world (args)``) whose callable was not given
    from Python (``implementations={key: ...}``, which the command line cannot do).

    With a reliability table the algorithm still runs - the table gives its outcomes - but the
    declared arguments reach nothing: a warning.  Without one (and always for the world model,
    which the events' implementations rely on) nothing can run: an error.
    """
    if key == "world":
        what, thing = "the world model", "class"
    else:
        what, thing = f"the implementation of algorithm '{key}'", "callable"
    how = f"hgdl.load(..., implementations={{'{key}': ...}})"
    if table:
        diags.warning(f"{what} has no path and no {thing} was given from Python ({how}): its "
                      "reliability table gives the outcomes, its arguments go unused", ref.span)
    else:
        diags.error(f"{what} has no path and no {thing} was given from Python: give it as "
                    f"{how}, or write its path (package.module:name)", ref.span)


def import_callable(path: str, span: Span, diags: Diagnostics) -> Callable[..., Any] | None:
    """Resolve ``package.module:name`` (``name`` may be dotted) to a callable.

    Problems (the module does not import, the name is missing, it is not callable) are reported
    at ``span`` with the Python exception's message.
    """
    module_name, _, attr = path.partition(":")
    try:
        obj: Any = _import_beside(module_name, span.file)
    except BaseException as exc:  # noqa: BLE001 - any failure of user code is the file's problem
        if isinstance(exc, KeyboardInterrupt):
            raise
        diags.error(f"cannot import '{module_name}' for '{path}': "
                    f"{type(exc).__name__}: {exc}", span)
        return None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            known = [n for n in dir(obj) if not n.startswith("_")]
            diags.error(f"'{path}': module '{module_name}' has no attribute '{part}'"
                        f"{suggest(part, known)}", span)
            return None
    if not callable(obj):
        diags.error(f"'{path}' is not callable (it is a {type(obj).__name__})", span)
        return None
    return obj  # type: ignore[no-any-return]


def check_signature(function: Callable[..., Any], kwargs: Mapping[str, float], positional: int,
                    path: str, span: Span, diags: Diagnostics) -> bool:
    """The callable accepts these keyword parameters (and needs no others); ``**kwargs`` is fine.

    ``positional`` placeholders stand for the arguments the runtime passes (the ``Batch`` or
    ``Run`` of an implementation; none for a world-model class).
    """
    try:
        sig = inspect.signature(function)
    except (TypeError, ValueError):
        return True  # builtins without a signature: nothing to check
    try:
        sig.bind(*([None] * positional), **kwargs)
    except TypeError as exc:
        accepted = [p.name for p in sig.parameters.values()
                    if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)][positional:]
        extra = [k for k in kwargs if k not in accepted]
        takes = [p for p in sig.parameters.values()
                 if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.VAR_POSITIONAL)]
        if positional and not takes:
            diags.error(f"'{path}' takes no positional argument, but an implementation receives "
                        "the Run (or Batch) it runs for as its first argument", span)
        elif extra and not any(p.kind == p.VAR_KEYWORD for p in sig.parameters.values()):
            diags.error(f"'{path}' does not accept parameter '{extra[0]}'"
                        f"{suggest(extra[0], accepted)}; it accepts: "
                        + (", ".join(accepted) or "none"), span)
        else:
            diags.error(f"'{path}' cannot be called with these parameters: {exc}", span)
        return False
    return True
