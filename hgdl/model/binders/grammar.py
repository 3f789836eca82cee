"""Binding of commands: their regular grammars (productions, start symbol, bound), checked for
reachability, productivity and recursion, the default production probabilities, the subsets'
learning, and the longest derivation and task."""

from __future__ import annotations

from typing import Any

from hgdl.errors import Span
from hgdl.language import syntax as sx
from hgdl.model import checks as ck
from hgdl.model import machine as m
from hgdl.model.binders.blocks import SettingsBinder
from hgdl.model.binders.context import Binder


class GrammarBinder(Binder):
    """Binds the commands of a machine whose events are ``event_names``; ``machine_span`` is
    where "the machine has no command" is reported.  ``subset_learning``: (command, premise) ->
    the learning overrides of that subset."""

    def __init__(self, d: ck.Diagnostics, source: str | None, event_names: list[str],
                 settings: SettingsBinder, machine_span: Span) -> None:
        super().__init__(d, source)
        self.event_names = event_names
        self.events = frozenset(event_names)  # membership; the list orders the suggestions
        self.settings = settings
        self.machine_span = machine_span
        self.subset_learning: dict[tuple[str, str], dict[str, Any]] = {}

    def commands(self, items: list[sx.Command]) -> tuple[
            list[m.Command], list[m.Production], int, int]:
        ck.check_unique((c.name for c in items), "command", self.d)
        commands: list[m.Command] = []
        productions: list[m.Production] = []
        steps = length = 0
        seen: set[str] = set()
        for c in items:
            if c.name.text in seen:
                continue
            seen.add(c.name.text)
            result = self._command(c, len(productions))
            if result is None:
                continue
            command, prods, s, n = result
            commands.append(command)
            productions.extend(prods)
            steps, length = max(steps, s), max(length, n)
        if not items:
            self.d.error("the machine has no command", self.machine_span)
        return commands, productions, steps, length

    def _command(self, c: sx.Command, first_id: int,
                 ) -> tuple[m.Command, list[m.Production], int, int] | None:
        name = c.name.text
        owner = f"command '{name}'"
        prods = [i for i in c.items if isinstance(i, sx.Production)]
        start_item = ck.check_single(c.items, sx.StartSymbol, "start", owner, self.d)
        bound_item = ck.check_single(c.items, sx.Bound, "bound", owner, self.d)
        if not prods:
            self.d.error(f"{owner} has no production", c.name.span)
            return None
        first: dict[str, Span] = {}
        for p in prods:
            first.setdefault(p.premise.text, p.premise.span)
        ok = True
        for nt, span in first.items():
            if nt in self.events:
                self.d.error(f"nonterminal '{nt}' has the name of an event", span)
                ok = False
        resolved: list[tuple[sx.Production, tuple[str, ...], str | None]] = []
        edges: dict[str, set[str]] = {nt: set() for nt in first}
        for p in prods:
            kinds = []
            for i, sym in enumerate(p.symbols):
                if sym.text in self.events:
                    kinds.append("event")
                elif sym.text in first:
                    kinds.append("nonterminal")
                else:
                    kinds.append("unknown")
                    as_event = ck.suggest(sym.text, self.event_names)
                    if i == len(p.symbols) - 1 and not as_event:
                        self.d.error(f"'{sym.text}' is neither an event nor a nonterminal of "
                                     f"{owner} (no production has premise '{sym.text}')"
                                     f"{ck.suggest(sym.text, first)}", sym.span)
                    else:
                        self.d.error(f"unknown event '{sym.text}'{as_event}", sym.span)
                    ok = False
            ok &= ck.check_regular(p.symbols, kinds, self.d)
            events = tuple(s.text for s, k in zip(p.symbols, kinds, strict=True) if k == "event")
            nxt = p.symbols[-1].text if kinds and kinds[-1] == "nonterminal" else None
            if nxt is not None:
                edges[p.premise.text].add(nxt)
            resolved.append((p, events, nxt))
        start = prods[0].premise.text
        if start_item is not None:
            start = start_item.name.text
            if start not in first:
                self.d.error(f"start symbol '{start}' of {owner} has no production"
                             f"{ck.suggest(start, first)}", start_item.name.span)
                ok = False
        if ok:
            ck.check_reachable(start, edges, first, name, self.d)
            productive = ck.check_productive([(p.premise.text, n) for p, _, n in resolved],
                                             first, self.d)
            ok = len(productive) == len(first)
        bound = ck.check_bound(bound_item.value, self.d) if bound_item is not None else None
        cycle = ck.check_recursion(edges, list(first)) if ok else None
        if cycle is not None and bound is None and bound_item is None:
            self.d.error(f"{owner} is recursive ({' -> '.join(cycle)}) and can derive tasks of "
                         "any length: declare 'bound N' (at most N productions per derivation)",
                         c.name.span)
            ok = False
        # probabilities, subset by subset
        out: list[m.Production] = []
        probs: dict[int, float] = {}
        subsets: dict[str, list[tuple[int, sx.Production]]] = {nt: [] for nt in first}
        for i, (p, _, _) in enumerate(resolved):
            subsets[p.premise.text].append((i, p))
        for nt, members in subsets.items():
            given = [p.probability for _, p in members]
            values = [ck.check_fraction(g, f"probability of a production of '{nt}'", self.d)
                      if g is not None else None for g in given]
            if any(g is not None and v is None for g, v in zip(given, values, strict=True)):
                continue
            filled = ck.check_probabilities(values, [], f"the productions of '{nt}' in {owner}",
                                            first[nt], self.d)
            if filled is not None:
                probs.update({i: v for (i, _), v in zip(members, filled, strict=True)})
        for i, (p, events, nxt) in enumerate(resolved):
            out.append(m.Production(first_id + i, name, p.premise.text, events, nxt,
                                    probs.get(i, 0.0), p.span))
        sl_items = [i for i in c.items if isinstance(i, sx.SubsetLearning)]
        ck.check_unique((s.premise for s in sl_items), "learning for subset", self.d, owner)
        for s in sl_items:
            if s.premise.text not in first:
                self.d.error(f"'{s.premise.text}' is not a nonterminal of {owner}"
                             f"{ck.suggest(s.premise.text, first)}", s.premise.span)
            else:
                chosen = self.settings.learning_values(s.learning, f"subset '{s.premise.text}'",
                                               ("top",))
                self.subset_learning[(name, s.premise.text)] = chosen
        command = m.Command(name, start, tuple(p.id for p in out), c.name.span)
        if not ok:
            return command, out, 0, 0
        if cycle is not None and bound is None:  # an invalid bound, already reported
            return command, out, 0, 0
        steps, length = _derivation_bounds(start, resolved, cycle is not None, bound)
        if length < 0:
            assert bound_item is not None
            self.d.error(f"bound {bound} is too small: no task of {owner} can be derived in "
                         f"{bound} production{'s' if bound != 1 else ''}", bound_item.value.span)
            return command, out, 0, 0
        return command, out, steps, length


_Resolved = list[tuple[sx.Production, tuple[str, ...], str | None]]


def _derivation_bounds(start: str, resolved: _Resolved, recursive: bool,
                       bound: int | None) -> tuple[int, int]:
    """(most productions in one derivation, most events in one task) from ``start``.

    Exact for a non-recursive grammar (longest paths in the DAG of nonterminals, in reverse
    topological order); for a recursive one, the declared bound and the longest task within it
    (-1 when no derivation fits in the bound).
    """
    by_premise: dict[str, list[tuple[int, str | None]]] = {}
    for p, events, nxt in resolved:
        by_premise.setdefault(p.premise.text, []).append((len(events), nxt))
    if recursive:
        assert bound is not None
        neg = -(10**18)
        best = {nt: neg for nt in by_premise}  # longest task within k steps
        for _ in range(bound):
            new = {}
            for nt, alts in by_premise.items():
                values = [n + (0 if nxt is None else best[nxt]) for n, nxt in alts
                          if nxt is None or best[nxt] > neg]
                new[nt] = max(values, default=neg)
            best = new
        return bound, best[start] if best[start] > neg else -1
    # iterative post-order over the DAG
    steps: dict[str, int] = {}
    length: dict[str, int] = {}
    stack = [start]
    while stack:
        nt = stack[-1]
        pending = [nxt for _, nxt in by_premise[nt] if nxt is not None and nxt not in steps]
        if pending:
            stack.extend(pending)
            continue
        stack.pop()
        if nt in steps:
            continue
        steps[nt] = max(1 + (steps[nxt] if nxt else 0) for _, nxt in by_premise[nt])
        length[nt] = max(n + (length[nxt] if nxt else 0) for n, nxt in by_premise[nt])
    return steps[start], length[start]
