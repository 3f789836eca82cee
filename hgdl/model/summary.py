"""A machine as plain data (for ``hgdl check --json`` and other tools) and as a short text summary.

:func:`machine_to_dict` gives the ``machine`` object of the ``hgdl.check/1`` schema (costs are
the normalized ones; production ids are 0, 1, 2, ... in file order) plus what else is useful:
states, commands, learning settings, scenarios.  :func:`format_summary` is what ``hgdl check``
prints for a valid file.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from hgdl.model.machine import (
    Algorithm,
    Learning,
    MachineModel,
    MarkovChain,
    PrimitiveEvent,
    Scenario,
    SchemeChoice,
    Switch,
)
from hgdl.model.settings import effective_settings

__all__ = ["format_summary", "machine_to_dict"]


def _schedule(switches: Sequence[Switch]) -> list[dict[str, Any]]:
    return [{"iteration": w.iteration, "variable": w.variable, "value": w.value}
            for w in switches]


def _chains(chains: Sequence[MarkovChain]) -> list[dict[str, Any]]:
    return [{"variable": c.variable, "matrix": [list(r) for r in c.matrix]} for c in chains]


def _learning(lr: Learning) -> dict[str, Any]:
    return {
        "reinforcement": lr.reinforcement,
        "forgetting_reliability": lr.forgetting_reliability,
        "forgetting_algorithm": lr.forgetting_algorithm,
        "forgetting_production": lr.forgetting_production,
        "acceleration": lr.acceleration,
        "priors": lr.priors,
        "empty_reliability": lr.empty_reliability,
        "scheme": (lr.bottom_scheme.name if lr.bottom_scheme == lr.top_scheme
                   else f"{lr.bottom_scheme.name} (bottom), {lr.top_scheme.name} (top)"),
        "bottom_scheme": _scheme(lr.bottom_scheme),
        "top_scheme": _scheme(lr.top_scheme),
    }


def _scheme(choice: SchemeChoice) -> dict[str, Any]:
    return {"name": choice.name, "parameters": dict(choice.parameters)}


def _algorithm(a: Algorithm) -> dict[str, Any]:
    return {
        "name": a.name,
        "description": a.description,
        "cost": a.cost,
        "raw_cost": a.raw_cost,
        "probability": a.probability,
        "prior_reliability": a.prior,
        "confidence": a.confidence,
        "parameters": dict(a.parameters),
        "reliability": None if a.reliability is None else [
            {"state": list(k), "reliability": r} for k, r in a.reliability.items()
        ],
        "implementation": None if a.implementation is None else {
            "path": a.implementation.path,
            "batched": a.implementation.batched,
            "parameters": dict(a.implementation.parameters),
        },
    }


def _event(e: PrimitiveEvent, learning: Learning | None) -> dict[str, Any]:
    return {
        "name": e.name,
        "title": e.title,
        "description": e.description,
        "sees": list(e.sees),
        "outputs": [{"name": o.name, "unit": o.unit} for o in e.outputs],
        "specification": e.specification.source if e.specification is not None else None,
        "on_failure": e.on_failure,
        "learning": _learning(learning) if learning is not None else None,
        "algorithms": [_algorithm(a) for a in e.algorithms],
    }


def _scenario(s: Scenario) -> dict[str, Any]:
    return {
        "name": s.name,
        "runs": s.runs,
        "iterations": s.iterations,
        "seed": s.seed,
        "learning": _learning(s.learning) if s.learning is not None else None,
        "schedule": None if s.schedule is None else _schedule(s.schedule),
        "chains": None if s.chains is None else _chains(s.chains),
        "observed": s.observed,
        "initial": dict(s.initial) if s.initial is not None else None,
        "outcomes": s.outcomes,
    }


def machine_to_dict(machine: MachineModel) -> dict[str, Any]:
    """The machine as JSON-able data (the ``machine`` object of ``hgdl.check/1``).

    An event's ``learning`` is its effective settings when it has a ``learning`` block that sets
    something (else null: the machine's); ``subset_learning`` lists the subsets that do.
    """
    settings = effective_settings(machine)
    env = machine.environment
    return {
        "name": machine.name,
        "description": machine.description,
        "outcomes": machine.outcomes,
        "states": [
            {"variable": v.name, "values": list(v.values), "initial": v.initial}
            for v in env.variables
        ],
        "observed": env.observed,
        "schedule": _schedule(env.schedule),
        "chains": _chains(env.chains),
        "world": None if machine.world is None else {
            "path": machine.world.path, "parameters": dict(machine.world.parameters),
        },
        "commands": [
            {"name": c.name, "start": c.start, "productions": list(c.productions)}
            for c in machine.commands
        ],
        "productions": [
            {
                "id": p.id,
                "command": p.command,
                "premise": p.premise,
                "events": list(p.events),
                "next": p.next,
                "probability": p.probability,
            }
            for p in machine.productions
        ],
        "events": [
            _event(e, lrn if e.learning_overrides else None)
            for e, lrn in zip(machine.events, settings.event_learning, strict=True)
        ],
        "learning": _learning(machine.learning),
        "subset_learning": [
            {"command": c, "premise": p, "learning": _learning(settings.subset_learning[(c, p)])}
            for (c, p) in machine.subset_learning_overrides
        ],
        "simulation": {
            "runs": machine.simulation.runs,
            "iterations": machine.simulation.iterations,
            "seed": machine.simulation.seed,
        },
        "scenarios": [_scenario(s) for s in machine.scenarios],
        "max_task_length": machine.max_task_length,
        "max_derivation_steps": machine.max_derivation_steps,
    }


def _g(x: float) -> str:
    return f"{x:.4f}".rstrip("0").rstrip(".") if x == x else "nan"


def _learning_text(lr: Learning) -> str:
    """The learning settings in one line (forgetting factors of 1 and off switches left out)."""
    scheme = (lr.bottom_scheme.name if lr.bottom_scheme == lr.top_scheme
              else f"{lr.bottom_scheme.name} (bottom), {lr.top_scheme.name} (top)")
    parts = [f"scheme {scheme}", f"{lr.reinforcement} reinforcement"]
    for what, factor in (("reliability", lr.forgetting_reliability),
                         ("algorithm", lr.forgetting_algorithm),
                         ("production", lr.forgetting_production)):
        if factor != 1.0:
            parts.append(f"forgetting {what} {_g(factor)}")
    if lr.acceleration:
        parts.append("acceleration")
    if lr.priors:
        parts.append("priors")
    if lr.empty_reliability != 0.5:
        parts.append(f"empty reliability {_g(lr.empty_reliability)}")
    if lr.detector is not None:
        d = lr.detector
        parts.append(f"detect {d.method} (delta {_g(d.delta)}, threshold {_g(d.threshold)}"
                     + (f", warmup {d.warmup}" if d.method == "cusum" else "")
                     + (", restart all" if d.reset_probabilities else "") + ")")
    return ", ".join(parts)


def _chain_lines(chains: Sequence[MarkovChain]) -> list[str]:
    return [
        f"  chain {c.variable}: " + "; ".join(" ".join(_g(x) for x in row) for row in c.matrix)
        for c in chains
    ]


def _outcomes_text(machine: MachineModel) -> str:
    """Where success and failure come from: tables, implementations, or the ``outcomes`` choice
    where an algorithm has both."""
    algorithms = [a for e in machine.events for a in e.algorithms]
    tables = any(a.reliability is not None for a in algorithms)
    code = any(a.implementation is not None for a in algorithms)
    if tables and not code:
        return "outcomes from reliability tables"
    if code and not tables:
        return "outcomes from implementations"
    both = any(a.reliability is not None and a.implementation is not None for a in algorithms)
    if not both:
        return "outcomes from implementations and reliability tables (one per algorithm)"
    return f"outcomes from {machine.outcomes}s where an algorithm has both"


def format_summary(machine: MachineModel) -> str:
    """A short human summary: states, commands with productions and ids, events, algorithms."""
    lines = [f"machine {machine.name}" + (f": {machine.description}" if machine.description
                                          else "")]
    settings = effective_settings(machine)
    env = machine.environment
    if env.variables:
        states = "; ".join(f"{v.name} in {{{', '.join(v.values)}}} = {v.initial}"
                           for v in env.variables)
        lines.append(f"  states: {states} ({'observed' if env.observed else 'not observed'})")
    for w in env.schedule:
        lines.append(f"  at {w.iteration}: {w.variable} = {w.value}")
    lines.extend(_chain_lines(env.chains))
    for est in env.estimators:
        kind = type(est).__name__.lower()
        hmm = " (HMM filter)" if getattr(est, "model", None) is not None else ""
        if hmm and getattr(est, "act", "") == "belief":
            hmm = " (HMM filter, acting by its belief)"
        if getattr(est, "classifier", None) is not None:
            hmm = " (features, classified)"
        lines.append(f"  {kind} {est.name} of {est.variable}{hmm}")
    for variable, name in env.estimates:
        lines.append(f"  {variable} estimated by {name}")
    if machine.world is not None:
        lines.append(f"  world: {machine.world.path or '(given in Python)'}")
    lines.append(f"  learning: {_learning_text(machine.learning)}")
    for command, premise in machine.subset_learning_overrides:
        lr = settings.subset_learning[(command, premise)]
        lines.append(f"  learning of {command} {premise}: {_learning_text(lr)}")
    for c in machine.commands:
        lines.append(f"  command {c.name} (start {c.start})")
        for pid in c.productions:
            p = machine.productions[pid]
            rhs = " ".join((*p.events, *((p.next,) if p.next else ()))) or "(empty)"
            lines.append(f"    {p.id:>3}  {p.premise} -> {rhs}  [{_g(p.probability)}]")
    lines.append("  events:")
    name_width = max([6, *(len(a.name) for e in machine.events for a in e.algorithms)])
    for e, lrn in zip(machine.events, settings.event_learning, strict=True):
        notes = ([f"sees {', '.join(e.sees)}"] if e.sees else []) + (
            [f"on failure {e.on_failure}"] if e.on_failure != "continue" else []
        )
        extra = f" ({'; '.join(notes)})" if notes else ""
        lines.append(f"    {e.name}{' ' + e.title if e.title else ''}{extra}")
        if e.learning_overrides:
            lines.append(f"      learning: {_learning_text(lrn)}")
        for a in e.algorithms:
            how = []
            if a.reliability is not None:
                how.append("table " + ", ".join(
                    f"{'/'.join(k) or 'R'}={_g(r)}" for k, r in a.reliability.items()))
            if a.implementation is not None:
                how.append(f"implementation {a.implementation.path}")
            lines.append(f"      {a.name:<{name_width}} cost {a.cost:.4f}  p {_g(a.probability)}  "
                         + "; ".join(how))
    s = machine.simulation
    lines.append(f"  simulation: {s.runs} run{'s' if s.runs != 1 else ''} x {s.iterations} "
                 f"iterations, seed {s.seed}; {_outcomes_text(machine)}")
    if machine.scenarios:
        lines.append("  scenarios: " + ", ".join(sc.name for sc in machine.scenarios))
    return "\n".join(lines)
