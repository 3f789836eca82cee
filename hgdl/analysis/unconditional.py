"""Unconditional entropies of the analysis: "Entropy of production r is defined from the
unconditional reliabilities in either case, and so does Entropy of a task" (section 5.3, after
(5.14)); the events' by Def. 5.3.11 (as rebuilt in docs/theory.md)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from hgdl.analysis.optimum_results import CommandOptimum, EventOptimum, SubsetOptimum
from hgdl.model.machine import Environment, MachineModel, StateKey
from hgdl.model.states import command_sees, occupancy
from hgdl.theory import entropy as H


def unconditional_entropies(
    machine: MachineModel,
    event_rows: tuple[EventOptimum, ...],
    subsets: tuple[SubsetOptimum, ...],
    commands: tuple[CommandOptimum, ...],
    env: Environment,
    iterations: int,
) -> dict[str, Any]:
    """Unconditional entropies at the initial and optimal probabilities, JSON-ready.

    * event (Def. 5.3.11): ``H(e_k) = H(A_k|X) + <H(a|X)> + H(X)`` over the states of the
      variables the event sees, ``Pr{x}`` the occupancy of the environment;
    * production (Def. 5.3.12): the sum (5.13) of its events' ``H(e_k)``, or, under direct
      reinforcement, (5.14) of its unconditional reliability ``sum_x Pr{x} R(r|x)`` (at the
      optimum only; the initial value is None);
    * task: the sum of its events' ``H(e_k)``.

    Returns ``{"events": {name: [initial, optimal]}, "productions": {id: [...]},
    "tasks": {command: {"e1 e2": [...]}}}``.
    """
    events = _event_entropies(machine, event_rows, env, iterations)
    productions: dict[str, list[float | None]] = {}
    for s in subsets:
        for pv in s.productions:
            if s.reinforcement == "direct":
                continue  # below, from the unconditional reliability over the full states
            productions[str(pv.id)] = [
                float(H.production_entropy([events[e][w] for e in pv.events])) for w in (0, 1)
            ]
    direct: dict[int, list[tuple[StateKey, float]]] = {}
    for s in subsets:
        if s.reinforcement == "direct":
            for pv in s.productions:
                direct.setdefault(pv.id, []).append((s.key, pv.reliability))
    for pid, rows in direct.items():
        prod = machine.productions[pid]
        cmd = next(c for c in machine.commands if c.name == prod.command)
        px_map = occupancy(env, iterations, command_sees(machine, cmd))
        px = np.array([px_map[k] for k, _ in rows])
        r = np.array([v for _, v in rows])
        # the optimum's direct reliabilities only: the initial ones are not kept per state
        productions[str(pid)] = [None, float(H.production_entropy_direct_unconditional(px, r))]
    tasks: dict[str, dict[str, list[float]]] = {}
    for c in commands:
        for t in c.tasks:
            tasks.setdefault(c.command, {})[" ".join(t.events)] = [
                float(H.task_entropy([events[e][w] for e in t.events])) for w in (0, 1)
            ]
    return {"events": events, "productions": productions, "tasks": tasks}



def _event_entropies(
    machine: MachineModel, event_rows: tuple[EventOptimum, ...], env: Environment,
    iterations: int,
) -> dict[str, list[float]]:
    """Each event's H(e_k) (Def. 5.3.11) at the initial and the optimal probabilities, the sum
    of its three terms, computed for all events that see the same variables through the same
    states with the same number of algorithms at once: each term is reduced over the last
    axis, row by row, so each event has the bits it has on its own."""
    by_event: dict[str, list[EventOptimum]] = {}
    for ev in event_rows:
        by_event.setdefault(ev.event, []).append(ev)
    groups: dict[tuple[tuple[str, ...], tuple[StateKey, ...], int], list[str]] = {}
    for name, rows in by_event.items():
        event = machine.event(name)  # (every row holds each of its algorithms)
        shape = (event.sees, tuple(r.key for r in rows), len(event.algorithms))
        groups.setdefault(shape, []).append(name)
    events: dict[str, list[float]] = {}
    occupied: dict[tuple[str, ...], Mapping[StateKey, float]] = {}
    for (sees, keys, _), names in groups.items():
        if sees not in occupied:
            occupied[sees] = occupancy(env, iterations, sees)
        px = np.array([[occupied[sees][k] for k in keys]] * len(names))
        grouped = [by_event[name] for name in names]
        rel = np.array([[[a.reliability for a in r.algorithms] for r in rs] for rs in grouped])
        pair = []
        for which in ("initial", "optimal"):
            p = np.array([[[(a.initial_probability if which == "initial"
                             else a.optimal_probability) for a in r.algorithms] for r in rs]
                          for rs in grouped])
            equivocation, mean, hx = H.event_entropy_terms(px, p, rel)
            pair.append((0.0 + equivocation + mean + hx).tolist())  # Python's sum of the terms
        for name, initial, optimal in zip(names, pair[0], pair[1], strict=True):
            events[name] = [initial, optimal]
    return {name: events[name] for name in by_event}
