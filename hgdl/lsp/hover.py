"""Hover texts (Markdown) for the names of a document.

With a checked machine (the file has no error) the texts give the model's values: an algorithm's
normalized cost C (Appendix A), its reliability table, its initial probability and its cost
function at the priors, J = 1 - R^(0) + C (5.19) with R^(0) of eq. (6.10) (the prior where the
priors are in effect and W > 0, else 1); a production's id and initial probability; a state
variable's domain and who sees it; a sensor's confusion table and filter, a monitor's
implementation and classifier (with their parameters) and who estimates by them; what an import
path is used for.  Without one (the file has errors) they show what the syntax
says.
"""

from __future__ import annotations

from typing import Any

from hgdl.language import syntax as sx
from hgdl.lsp.index import Index, Key, Occurrence
from hgdl.model.machine import effective_learning
from hgdl.model.states import subset_sees

__all__ = ["hover_text"]


def _f(x: float) -> str:
    return f"{x:.4g}"


def _state(key: tuple[str, ...]) -> str:
    if not key:
        return "(every state)"
    return key[0] if len(key) == 1 else "(" + ", ".join(key) + ")"


def _learning_of(machine: Any, event: Any) -> Any:
    return effective_learning(machine.learning, event.learning_overrides)


def _at_priors(a: Any, priors: bool) -> tuple[float, float]:
    """(R^(0), J = 1 - R^(0) + C) of an algorithm before any trial, eqs. (6.10) and (5.19)."""
    from hgdl.theory.estimators import cost_function, initial_reliability

    r0 = float(initial_reliability(a.prior if priors and a.prior is not None else 1.0,
                                   a.confidence if priors else 0.0))
    return r0, float(cost_function(r0, a.cost))


def _algorithm(machine: Any, event_name: str, name: str) -> str:
    from hgdl.model.machine import effective_learning
    from hgdl.theory.estimators import cost_function

    event = machine.event(event_name)
    a = event.algorithm(name)
    priors = _learning_of(machine, event).priors
    r0, j0 = _at_priors(a, priors)
    lines = [f"**algorithm `{event_name}.{name}`**" + (f" - {a.description}" if a.description
                                                       else ""), ""]
    raw = "" if a.raw_cost == a.cost else f" (raw cost {_f(a.raw_cost)})"
    lines.append(f"- normalized cost C = {_f(a.cost)}{raw}")
    lines.append(f"- initial probability p(0) = {_f(a.probability)}")
    if a.prior is not None:
        effect = "in effect" if priors else "not in effect: `priors no`"
        lines.append(f"- prior R0 = {_f(a.prior)}, confidence W = {_f(a.confidence)} ({effect})")
    lines.append(f"- J at the priors = 1 - R^(0) + C = 1 - {_f(r0)} + {_f(a.cost)} = {_f(j0)}")
    for s in machine.scenarios:
        if s.learning is None:
            continue
        other = effective_learning(s.learning, event.learning_overrides).priors
        if other != priors and a.prior is not None:
            r, j = _at_priors(a, other)
            lines.append(f"- in scenario `{s.name}` (priors {'yes' if other else 'no'}): "
                         f"J = 1 - {_f(r)} + {_f(a.cost)} = {_f(j)}")
    if a.reliability is not None:
        lines += ["", "| state | R | J = 1 - R + C |", "|---|---|---|"]
        for key, r in a.reliability.items():
            lines.append(f"| {_state(key)} | {_f(r)} | {_f(float(cost_function(r, a.cost)))} |")
    if a.implementation is not None:
        lines += ["", f"implementation `{a.implementation.path}`"]
    return "\n".join(lines)


def _event(machine: Any, name: str) -> str:
    e = machine.event(name)
    title = f" {e.title}" if e.title else ""
    lines = [f"**event `{name}`**{title}" + (f" - {e.description}" if e.description else ""), ""]
    if e.sees:
        lines.append("- sees " + ", ".join(f"`{v}`" for v in e.sees))
    if e.outputs:
        lines.append("- outputs " + ", ".join(
            f"`{o.name}` [{o.unit}]" if o.unit else f"`{o.name}`" for o in e.outputs))
    if e.specification is not None:
        lines.append(f"- specification `{e.specification.source}`")
    lines.append(f"- on failure {e.on_failure}")
    lines += ["", "| algorithm | C | p(0) |", "|---|---|---|"]
    for a in e.algorithms:
        lines.append(f"| {a.name} | {_f(a.cost)} | {_f(a.probability)} |")
    used = [str(p.id) for p in machine.productions if name in p.events]
    lines += ["", "used by productions " + ", ".join(used) if used else "used by no production"]
    return "\n".join(lines)


def _production_line(p: Any) -> str:
    rhs = " ".join(list(p.events) + ([p.next] if p.next else []))
    return f"production {p.id}: `{p.premise} -> {rhs}` [p(0) = {_f(p.probability)}]"


def _production(machine: Any, production: sx.Production) -> str:
    for p in machine.productions:
        if p.span is not None and (p.span.line, p.span.column) == (
                production.span.line, production.span.column):
            sees = subset_sees(machine, p.command, p.premise)
            seen = ", ".join(sees) if sees else "nothing"
            return (f"**{_production_line(p)}**\n\ncommand `{p.command}`; its subset "
                    f"`{p.premise}` has {len(machine.subsets()[(p.command, p.premise)])} "
                    f"productions and sees {seen}")
    return f"production `{production.premise.text} -> ...`"


def _nonterminal(machine: Any, command: str, name: str) -> str:
    prods = [p for p in machine.productions if p.command == command and p.premise == name]
    start = " (start symbol)" if machine.command(command).start == name else ""
    return "\n".join([f"**nonterminal `{name}`** of command `{command}`{start}", ""]
                     + [f"- {_production_line(p)}" for p in prods])


def _variable(machine: Any, name: str) -> str:
    v = machine.environment.variable(name)
    events = [e.name for e in machine.events if name in e.sees]
    subsets = [f"{c}.{p}" for (c, p) in machine.subsets() if name in subset_sees(machine, c, p)]
    lines = [f"**state variable `{name}`** in {{{', '.join(v.values)}}}, initially `{v.initial}`",
             "", "- seen by events: " + (", ".join(events) if events else "none"),
             "- in the macro-state of subsets: " + (", ".join(subsets) if subsets else "none")]
    return "\n".join(lines)


def _arguments(parameters: Any) -> str:
    return "(" + ", ".join(f"{k} = {_f(v)}" for k, v in parameters.items()) + ")" \
        if parameters else ""


def _estimator_users(machine: Any, name: str) -> str:
    users = [f"the environment ({v})" for v, k in machine.environment.estimates if k == name]
    users += [f"scenario `{s.name}` ({v})" for s in machine.scenarios
              for v, k in (s.estimates or ()) if k == name]
    users += [f"event `{e.name}` ({v})" for e in machine.events
              for v, k in e.estimates.items() if k == name]
    return "- estimates for " + (", ".join(users) if users else "no one (no `estimate ... by` "
                                 f"names `{name}`)")


def _estimator(machine: Any, name: str) -> str:
    from hgdl.model.observation import Sensor

    e = machine.environment.estimator(name)
    values = machine.environment.variable(e.variable).values
    if isinstance(e, Sensor):
        lines = [f"**sensor `{name}`** of `{e.variable}`", "",
                 "| true value | " + " | ".join(f"Pr{{{v}}}" for v in values) + " |",
                 "|---|" + "---|" * len(values)]
        lines += [f"| {v} | " + " | ".join(_f(x) for x in row) + " |"
                  for v, row in zip(values, e.confusion, strict=True)]
        if e.model is not None:
            act = ("a value drawn from the belief" if e.act == "belief"
                   else "the most probable value")
            lines += ["", f"- HMM filter over the machine's chain model; acts on {act}"]
    else:
        lines = [f"**monitor `{name}`** of `{e.variable}`", "",
                 f"- monitoring algorithm `{e.path}`{_arguments(e.parameters)}"]
        if e.classifier is not None:
            lines.append(f"- returns features, classified by `{e.classifier_path}`"
                         f"{_arguments(e.classifier[1])}")
    return "\n".join(lines + ["", _estimator_users(machine, name)])


def _path(machine: Any, path: str) -> str:
    uses = [f"- the monitoring algorithm of monitor `{e.name}`{_arguments(e.parameters)}"
            for e in machine.environment.estimators if getattr(e, "path", None) == path]
    uses += [f"- the classifier of monitor `{e.name}`{_arguments(e.classifier[1])}"
             for e in machine.environment.estimators
             if getattr(e, "classifier_path", "") == path and e.classifier is not None]
    return "\n".join([f"**import path `{path}`** (Python code)", ""] + uses)


def _command(machine: Any, name: str) -> str:
    c = machine.command(name)
    return "\n".join([f"**command `{name}`**, start symbol `{c.start}`", ""]
                     + [f"- {_production_line(machine.productions[i])}" for i in c.productions])


def _scenario(machine: Any, name: str) -> str:
    s = machine.scenario(name)
    parts = [f"{k} {getattr(s, k)}" for k in ("runs", "iterations", "seed", "observed", "outcomes")
             if getattr(s, k) is not None]
    if s.learning is not None and s.learning != machine.learning:
        changed = [f"{k} {getattr(s.learning, k)}" for k in vars(s.learning)
                   if getattr(s.learning, k) != getattr(machine.learning, k)]
        parts += changed
    if s.schedule is not None:
        parts.append(f"{len(s.schedule)} switches")
    if s.initial:
        parts.append("initial " + ", ".join(f"{k} = {v}" for k, v in s.initial.items()))
    return f"**scenario `{name}`**\n\n" + ("; ".join(parts) if parts else "the machine's setting")


def _from_syntax(occ: Occurrence, index: Index) -> str:
    """What the syntax alone says (the file has errors, so no values were computed)."""
    key = occ.key
    symbol = index.symbols.get(key)
    where = f" of `{key.scope}`" if key.scope else ""
    kind = {"variable": "state variable"}.get(key.kind, key.kind)
    text = f"**{kind} `{key.name}`**{where}"
    item = symbol.item if symbol else None
    if isinstance(item, sx.Variable):
        text += " in {" + ", ".join(n.text for n in item.values) + "}"
    n = len(symbol.references) if symbol else 0
    return text + f"\n\n{n} use{'s' if n != 1 else ''} in this file (values appear when the " \
        "file has no error)"


def hover_text(occ: Occurrence, index: Index, machine: Any | None) -> str:
    """The Markdown hover of one occurrence."""
    key: Key = occ.key
    if machine is None:
        return _from_syntax(occ, index)
    try:
        if key.kind == "nonterminal" and occ.production is not None:
            return _production(machine, occ.production)
        if key.kind == "algorithm":
            return _algorithm(machine, key.scope, key.name)
        if key.kind == "event":
            return _event(machine, key.name)
        if key.kind == "nonterminal":
            return _nonterminal(machine, key.scope, key.name)
        if key.kind == "variable":
            return _variable(machine, key.name)
        if key.kind == "command":
            return _command(machine, key.name)
        if key.kind == "scenario":
            return _scenario(machine, key.name)
        if key.kind == "estimator":
            return _estimator(machine, key.name)
        if key.kind == "path":
            return _path(machine, key.name)
    except KeyError:  # a name the machine does not have (only possible with a stale index)
        pass
    return _from_syntax(occ, index)
