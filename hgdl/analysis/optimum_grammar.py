"""One command's grammar with the event values of one state plugged in, for the optimum: its
productions' values, the success of what follows and precedes a production, the
direct-reinforcement fixed point (best responses until they settle) and the enumeration of its
tasks."""

from __future__ import annotations

from collections.abc import Mapping, Sequence, Sized
from dataclasses import field

import numpy as np

from hgdl.analysis.optimum_results import EventOptimum
from hgdl.model.machine import Command, Learning, MachineModel, Production, StateKey
from hgdl.model.states import project
from hgdl.records import frozen
from hgdl.theory import entropy as H
from hgdl.theory import estimators as est

__all__ = [
    "MAX_TASKS",
    "MAX_ROUNDS",
    "optimal_shares",
    "rows_by_length",
    "EventTable",
    "StateGrammar",
    "state_grammar",
    "direct_reliability",
    "solve_policy",
    "enumerate_tasks",
]

#: At most this many tasks are enumerated per command (recursive grammars are truncated).
MAX_TASKS = 5000
#: Best-response rounds for the direct-reinforcement fixed point.
MAX_ROUNDS = 100


def rows_by_length(items: Sequence[Sized]) -> dict[int, list[int]]:
    """The indices of ``items`` grouped by their length, in order of first appearance (the
    rows computed at once as one array)."""
    rows: dict[int, list[int]] = {}
    for i, item in enumerate(items):
        rows.setdefault(len(item), []).append(i)
    return rows


def optimal_shares(j: np.ndarray) -> np.ndarray:
    """Probabilities at the optimum: equal shares among the minimisers of J (binding choice 5),
    the rule of delta (5.22)/(5.26) with its tie tolerance."""
    return est.winners(j, np.ones(j.shape, dtype=bool))


@frozen
class EventTable:
    """Per event and state: R, C and H at the initial and the optimal probabilities."""

    values: dict[tuple[str, StateKey], EventOptimum]

    def at(self, machine: MachineModel, event: str, variables: Sequence[str],
           key: StateKey) -> EventOptimum:
        """The values of ``event`` in the full state ``key`` (of ``variables``)."""
        sees = machine.event(event).sees
        return self.values[(event, project(variables, key, sees) if sees else ())]



@frozen
class StateGrammar:
    """A command's grammar with the event values of one state plugged in."""

    productions: tuple[Production, ...]
    subsets: dict[str, tuple[int, ...]]  # premise -> ids
    start: str
    r_events: dict[int, tuple[float, float]]  # id -> (R initial p, R optimal p) of own events
    c_events: dict[int, tuple[float, float]]
    h_events: dict[int, tuple[float, float]]
    steps: int
    index: dict[int, Production] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", {p.id: p for p in self.productions})

    def by_id(self, pid: int) -> Production:
        return self.index[pid]


def state_grammar(
    machine: MachineModel,
    command: Command,
    table: EventTable,
    variables: Sequence[str],
    key: StateKey,
) -> StateGrammar:
    """``command``'s grammar with the event values of ``table`` in the full state ``key``."""
    prods = tuple(machine.productions[i] for i in command.productions)
    subsets: dict[str, list[int]] = {}
    for p in prods:
        subsets.setdefault(p.premise, []).append(p.id)
    ids = [p.id for p in prods]
    r_ev, c_ev, h_ev = (dict(zip(ids, values, strict=True)) for values in _own_event_values(
        [[table.at(machine, e, variables, key) for e in p.events] for p in prods]))
    return StateGrammar(prods, {k: tuple(v) for k, v in subsets.items()}, command.start, r_ev, c_ev,
                    h_ev, machine.max_derivation_steps)


def _own_event_values(
    values: list[list[EventOptimum]],
) -> tuple[list[tuple[float, float]], ...]:
    """R (5.3), C (5.4) and H (5.13) of each production's own events at the initial and at
    the optimal probabilities, from its events' values: the products and the entropy sums
    in numpy's order of one production's list, the costs added in order from +0.0 (Python's
    ``sum`` of floats), computed for all productions of the same length at once (a row of a
    (productions, events) array is reduced as the list alone is)."""
    out: tuple[list[tuple[float, float]], ...] = tuple([(0.0, 0.0)] * len(values)
                                                       for _ in range(3))
    fields = ("initial_reliability", "reliability", "initial_cost", "cost",
              "entropy_initial", "entropy_optimal")
    for length, rows in rows_by_length(values).items():
        table = np.array([[[getattr(v, f) for f in fields] for v in values[i]] for i in rows],
                         dtype=float).reshape(len(rows), length, len(fields))
        r0, r1 = (np.prod(np.ascontiguousarray(table[:, :, f]), axis=-1) for f in (0, 1))
        c0, c1 = (np.zeros(len(rows)) for _ in range(2))  # Python's sum: 0 + each in order
        for n in range(length):
            c0 += table[:, n, 2]
            c1 += table[:, n, 3]
        h0, h1 = (H.production_entropy(np.ascontiguousarray(table[:, :, f])) for f in (4, 5))
        for k, i in enumerate(rows):
            out[0][i] = (float(r0[k]), float(r1[k]))
            out[1][i] = (float(c0[k]), float(c1[k]))
            out[2][i] = (float(h0[k]), float(h1[k]))
    return out


def _after(nonterminal: str | None, v: Mapping[str, float]) -> float:
    """V of the nonterminal a production ends in (1 when it ends the task)."""
    return 1.0 if nonterminal is None else v[nonterminal]


def _suffix_success(g: StateGrammar, policy: Mapping[int, float], which: int) -> dict[str, float]:
    """V(A): probability that everything derived from A succeeds (derivations of <= steps)."""
    v = dict.fromkeys(g.subsets, 0.0)
    for _ in range(g.steps):
        v = {
            nt: sum(
                (policy[pid] * g.r_events[pid][which] * _after(g.by_id(pid).next, v)
                 for pid in ids),
                0.0,
            )
            for nt, ids in g.subsets.items()
        }
    return v


def _prefix_success(g: StateGrammar, policy: Mapping[int, float], which: int) -> dict[str, float]:
    """rho(B): mean success probability of the events derived before B is reached."""
    alpha = dict.fromkeys(g.subsets, 0.0)
    beta = dict.fromkeys(g.subsets, 0.0)
    a_k = {g.start: 1.0}
    b_k = {g.start: 1.0}
    for _ in range(g.steps):
        for nt in a_k:
            alpha[nt] += a_k[nt]
            beta[nt] += b_k[nt]
        a_next: dict[str, float] = {}
        b_next: dict[str, float] = {}
        for nt in a_k:
            for pid in g.subsets[nt]:
                nxt = g.by_id(pid).next
                if nxt is None:
                    continue
                a_next[nxt] = a_next.get(nxt, 0.0) + a_k[nt] * policy[pid] * g.r_events[pid][which]
                b_next[nxt] = b_next.get(nxt, 0.0) + b_k[nt] * policy[pid]
        a_k, b_k = a_next, b_next
        if not a_k:
            break
    return {nt: (alpha[nt] / beta[nt] if beta[nt] > 0 else np.nan) for nt in g.subsets}


def direct_reliability(
    g: StateGrammar, policy: Mapping[int, float], initial: Mapping[int, float], which: int
) -> dict[int, float]:
    """R(r) under direct reinforcement: Pr{the task succeeds | r is used} (see module doc)."""
    v = _suffix_success(g, policy, which)
    rho = _prefix_success(g, policy, which)
    rho0 = _prefix_success(g, initial, which)
    out = {}
    for p in g.productions:
        before = rho[p.premise] if np.isfinite(rho[p.premise]) else rho0[p.premise]
        before = 1.0 if not np.isfinite(before) else before
        after = 1.0 if p.next is None else v[p.next]
        out[p.id] = before * g.r_events[p.id][which] * after
    return out


def _production_values(
    g: StateGrammar,
    learning: Mapping[str, Learning],
    policy: Mapping[int, float],
    initial: Mapping[int, float],
) -> dict[int, tuple[float, float, float]]:
    """id -> (R, C, J) of every production at the optimal bottom stage (5.23), under ``policy``."""
    direct = direct_reliability(g, policy, initial, 1)
    out = {}
    for p in g.productions:
        lrn = learning[p.premise]
        c = g.c_events[p.id][1]
        if lrn.reinforcement == "direct":
            r = direct[p.id]
        elif not p.events:
            r = lrn.empty_reliability
        else:
            r = g.r_events[p.id][1]
        out[p.id] = (r, c, 1.0 - r + c)
    return out


def solve_policy(
    g: StateGrammar, learning: Mapping[str, Learning], initial: Mapping[int, float]
) -> tuple[dict[int, float], dict[int, tuple[float, float, float]], bool]:
    """The optimal production probabilities: best responses until nothing changes."""
    policy = dict(initial)
    values = _production_values(g, learning, policy, initial)
    for _ in range(MAX_ROUNDS):
        new = {}
        for ids in g.subsets.values():
            shares = optimal_shares(np.array([values[i][2] for i in ids]))
            new.update({i: float(s) for i, s in zip(ids, shares, strict=True)})
        if new == policy:
            return policy, values, True
        policy = new
        values = _production_values(g, learning, policy, initial)
        if not any(lrn.reinforcement == "direct" for lrn in learning.values()):
            # indirect J does not depend on the policy: one round is exact
            return policy, values, True
    return policy, values, False


def enumerate_tasks(
    g: StateGrammar,
    initial: Mapping[int, float] | None = None,
    optimal: Mapping[int, float] | None = None,
) -> tuple[list[tuple[tuple[str, ...], tuple[int, ...]]], bool]:
    """Every task (events, productions) derivable within the bounds, and whether truncated.

    With the ``initial`` and ``optimal`` production probabilities, derivations that cannot occur
    are not followed: those whose probability under the initial probabilities has underflowed
    to 0 (every production positive, the product below the smallest double) and is 0 at the
    optimum (a recursive grammar's long derivations; they count as truncated).
    """
    tasks: list[tuple[tuple[str, ...], tuple[int, ...]]] = []
    truncated = False
    # (nonterminal, events, productions, their probabilities initially and at the optimum,
    # whether every production so far has a positive initial probability)
    stack: list[tuple[str, tuple[str, ...], tuple[int, ...], float, float, bool]] = [
        (g.start, (), (), 1.0, 1.0, True)]
    while stack:
        nt, events, used, p0, p1, positive = stack.pop()
        for pid in reversed(g.subsets[nt]):
            p = g.by_id(pid)
            ev, us = events + p.events, used + (pid,)
            q0 = p0 * initial[pid] if initial is not None else 1.0
            q1 = p1 * optimal[pid] if optimal is not None else 1.0
            still = positive and (initial is None or initial[pid] > 0.0)
            if initial is not None and optimal is not None and q0 == q1 == 0.0 and still:
                truncated = True  # underflowed: no run derives it
                continue
            if p.next is None:
                tasks.append((ev, us))
                if len(tasks) >= MAX_TASKS:
                    return sorted(tasks, key=lambda t: t[1]), True
            elif len(us) < g.steps:
                stack.append((p.next, ev, us, q0, q1, still))
            else:
                truncated = True
    return sorted(tasks, key=lambda t: t[1]), truncated
