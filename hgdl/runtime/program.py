"""Compile a frozen :class:`~hgdl.model.machine.Machine` (and a scenario) into a runtime program.

The program lays the two stages of the HLSA out as padded arrays, so every sample function can be
updated at once:

* **bottom stage** - one learning automaton per primitive event per state of the variables it sees
  (thesis 5.5); its actions are the event's algorithms;
* **top stage** - one learning automaton per production subset (conflict set R_k) per macro-state
  (the union of what its productions' events see); its actions are the subset's productions.

Automata of one stage share an action axis of length ``K`` (the largest action count), padded and
masked.  Nothing here changes during a simulation.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Sequence

import numpy as np

from hgdl.model.cost import GATHER_BYTES
from hgdl.model.machine import (
    Learning,
    MachineModel,
    MarkovChain,
    Scenario,
    SchemeChoice,
    StateKey,
    Switch,
    draws_from_table,
)
from hgdl.model.observation import Monitor
from hgdl.model.settings import Settings, effective_settings
from hgdl.model.states import (
    SeenStates,
    first_states,
    full_states,
    key_of,
    projected_index,
    state_index,
    subset_sees,
)
from hgdl.records import frozen


@frozen
class Stage:
    """One stage's automata as arrays.  ``A`` automata, ``K`` action slots."""

    names: tuple[str, ...]  # automaton owner: event name, or "command/premise"
    #: the state key of each automaton (made when read: hgdl.model.states.SeenStates)
    states: Sequence[StateKey]
    state_labels: Sequence[str | None]  # "lights=on" or None, made when read
    mask: np.ndarray  # (A, K) bool: real actions
    cost: np.ndarray  # (A, K) normalized costs of the actions (algorithms) / 0 for productions
    initial: np.ndarray  # (A, K) p(0)
    prior: np.ndarray  # (A, K) R0 of (6.10)
    confidence: np.ndarray  # (A, K) W of (6.10)
    forgetting_reliability: np.ndarray  # (A,)
    forgetting_probability: np.ndarray  # (A,)
    acceleration: np.ndarray  # (A,) bool
    schemes: tuple[SchemeChoice, ...] = (SchemeChoice(),)  # the stage's distinct schemes
    scheme_of: np.ndarray | None = None  # (A,) index into ``schemes`` (None: all the first)

    @property
    def size(self) -> int:
        return len(self.names)

    @functools.cached_property
    def actions(self) -> np.ndarray:
        """(A,) number of real actions of each automaton."""
        return self.mask.sum(axis=1)

    @functools.cached_property
    def accelerates(self) -> bool:
        """Whether any automaton of the stage uses Fu's acceleration."""
        return bool(self.acceleration.any())

    @functools.cached_property
    def single(self) -> tuple[bool, ...]:
        """Whether each automaton has a single action (its probability stays 1)."""
        return tuple(bool(n == 1) for n in self.actions)

    @property
    def width(self) -> int:
        return int(self.mask.shape[1])


@frozen
class Program:
    """A machine compiled for the runtime, for one scenario.

    Attributes:
        machine: the frozen model.
        settings: the effective settings under the scenario (environment, outcomes, runs,
            iterations, seed, learning); ``scenario``, ``learning``, ``runs``, ``iterations``,
            ``seed``, ``observed``, ``outcomes``, ``schedule``, ``chains`` and
            ``initial_state`` read them.
        variables: state-variable names, in declaration order.
        values: each variable's values.
        bottom / top: the two stages.
        event_automaton: (n_events, n_states) index of the bottom automaton an event uses in each
            full environment state (the full state is the mixed-radix index over ``values``).
        subset_automaton: (n_nonterminals, n_states) index of the top automaton, -1 if none.
        nonterminals: (command, premise) of each nonterminal index.
        production_subset: nonterminal index of each production's premise.
        production_slot: each production's action slot in its subset.
        production_events: (n_productions, L) event indices of each consequent, -1 padded.
        production_next: nonterminal index of each production's ``next``, -1 if none.
        automaton_first: (A_top,) the first full state of each top automaton (its
            macro-state with the variables it does not see at their first values): with its
            subset's productions, what :meth:`top_event_automata_of` reads.
        start: nonterminal index of each command's start symbol.
        empty_reliability: (A_top,) R of a production with no events.
        direct: (A_top,) True where productions are directly reinforced.
    """

    machine: MachineModel
    settings: Settings
    variables: tuple[str, ...]
    values: tuple[tuple[str, ...], ...]
    bottom: Stage
    top: Stage
    event_automaton: np.ndarray
    subset_automaton: np.ndarray
    nonterminals: tuple[tuple[str, str], ...]
    production_subset: np.ndarray
    production_slot: np.ndarray
    production_events: np.ndarray
    production_next: np.ndarray
    automaton_first: np.ndarray
    start: np.ndarray
    empty_reliability: np.ndarray
    direct: np.ndarray

    # -- the settings in force (one record, :mod:`hgdl.model.settings`), as the runtime reads them
    @property
    def scenario(self) -> Scenario | None:
        return self.settings.scenario

    @property
    def learning(self) -> Learning:
        return self.settings.learning

    @property
    def runs(self) -> int:
        return self.settings.runs

    @property
    def iterations(self) -> int:
        return self.settings.iterations

    @property
    def seed(self) -> int:
        return self.settings.seed

    @property
    def observed(self) -> bool:
        return self.settings.environment.observed

    @property
    def outcomes(self) -> str:
        return self.settings.outcomes

    @property
    def schedule(self) -> tuple[Switch, ...]:
        return self.settings.environment.schedule

    @property
    def chains(self) -> tuple[MarkovChain, ...]:
        return self.settings.environment.chains

    def with_seed(self, seed: int) -> Program:
        """The same program with another base seed."""
        return dataclasses.replace(self, settings=dataclasses.replace(self.settings, seed=seed))

    @functools.cached_property
    def initial_state(self) -> np.ndarray:
        """(V,) the value index of each variable's initial value."""
        return np.array(
            [vals.index(v.initial)
             for vals, v in zip(self.values, self.settings.environment.variables, strict=True)],
            dtype=np.int64,
        )

    @property
    def n_states(self) -> int:
        return int(np.prod([len(v) for v in self.values])) if self.values else 1

    def uses_table(self, alg) -> bool:  # type: ignore[no-untyped-def]
        """Whether algorithm ``alg`` draws its outcomes from its reliability table here."""
        return draws_from_table(alg, self.outcomes)

    @functools.cached_property
    def implemented(self) -> bool:
        """Whether any algorithm runs an implementation (rather than its table) here."""
        return any(not self.uses_table(a) for e in self.machine.events for a in e.algorithms)

    @functools.cached_property
    def monitored(self) -> bool:
        """Whether a monitoring algorithm estimates some variable here (it reads the world)."""
        env = self.settings.environment
        used = {k for _, k in env.estimates}
        used.update(k for e in self.machine.events for k in e.estimates.values())
        return any(isinstance(e, Monitor) and e.name in used for e in env.estimators)

    @functools.cached_property
    def world(self):  # type: ignore[no-untyped-def]
        """The machine's world model, or None when neither an algorithm's implementation nor a
        monitor runs (then nothing would consult it, e.g. a table-driven scenario of a machine
        with plant models), unless a command trigger reads its features
        (:mod:`hgdl.model.commands`)."""
        process = self.machine.command_process
        triggers = process is not None and bool(process.triggers)
        return self.machine.world if self.implemented or self.monitored or triggers else None

    @functools.cached_property
    def full_states(self) -> tuple[tuple[int, ...], ...]:
        """Every full state as value indices, in mixed-radix order (index = ``state_index``)."""
        return tuple(full_states(self.values))

    def project(self, full: tuple[int, ...], seen: tuple[str, ...]) -> StateKey:
        """The values of the variables ``seen`` in the full state ``full`` (a state key)."""
        return key_of(self.variables, self.values, full, seen)

    def projected_index(self, seen: tuple[str, ...]) -> np.ndarray:
        """(n_states,) the index of each full state's state of the variables ``seen``, in the
        order the states of ``seen`` first occur (:func:`hgdl.model.states.projected_index`)."""
        return projected_index(self.variables, self.values, seen)

    @functools.cached_property
    def subset_productions(self) -> np.ndarray:
        """(n_nonterminals, K) production id in each action slot of each subset, -1 padded."""
        table = np.full((len(self.nonterminals), self.top.width), -1, dtype=np.int64)
        table[self.production_subset, self.production_slot] = np.arange(len(self.production_slot))
        return table

    @functools.cached_property
    def top_event_automata(self) -> np.ndarray:
        """(A_top, K, L) the bottom automaton whose estimates feed position l of slot k of
        top automaton a (5.1)-(5.5), -1 padded: each production's events in the automaton's
        first full state (an event sees a subset of its production subset's macro-state).
        Made when first read; a wide machine's kernels and estimates read the rows of the
        automata they need (:meth:`top_event_automata_of`)."""
        return self._top_event_rows(slice(None))

    def top_event_automata_of(self, automata: int | slice | np.ndarray) -> np.ndarray:
        """(n, K, L) the rows of :attr:`top_event_automata` of ``automata`` (a slice or an
        integer array; (K, L) of one automaton): read from the whole table where it is small
        (at most :data:`hgdl.model.cost.GATHER_BYTES`), else made for them alone."""
        if self._top_events_small:
            return self.top_event_automata[automata]  # type: ignore[no-any-return]
        if isinstance(automata, slice):
            return self._top_event_rows(automata)
        if np.ndim(automata) == 0:  # one automaton (an integer or a 0-d array)
            return self._top_event_rows(np.array([int(automata)]))[0]
        return self._top_event_rows(np.asarray(automata))

    @functools.cached_property
    def _top_events_small(self) -> bool:
        return 8 * self.top.mask.size * int(self.production_events.shape[1]) <= GATHER_BYTES

    def _top_event_rows(self, automata: slice | np.ndarray) -> np.ndarray:
        productions = self.subset_productions[self.automaton_subset[automata]]  # (n, K)
        events = np.where(productions[..., None] >= 0,
                          self.production_events[np.maximum(productions, 0)], -1)
        if not len(self.event_automaton):  # no event: every position is padding
            return np.full(events.shape, -1, dtype=np.int64)
        first = self.automaton_first[automata][:, None, None]
        return np.where(events >= 0, self.event_automaton[np.maximum(events, 0), first], -1)

    @property
    def top_event_shape(self) -> tuple[int, int]:
        """(K, L): the action slots and the positions of :attr:`top_event_automata`."""
        return self.top.width, int(self.production_events.shape[1])

    @functools.cached_property
    def automaton_subset(self) -> np.ndarray:
        """(A_top,) the nonterminal (subset) index of each top-stage automaton."""
        out = np.zeros(self.top.size, dtype=np.int64)
        for nt, row in enumerate(self.subset_automaton):
            out[row[row >= 0]] = nt
        return out

    def production_automata(self, pid: int) -> tuple[tuple[int, int], ...]:
        """(top automaton, action slot) of production ``pid`` in each macro-state of its subset,
        in automaton order (sorted in Python: ``np.unique`` would import ``numpy.ma``)."""
        nt, slot = self.production_subset[pid], int(self.production_slot[pid])
        return tuple((a, slot) for a in sorted(set(self.subset_automaton[nt].tolist())))

    def state_index(self, values: np.ndarray) -> np.ndarray:
        """Mixed-radix index of full states; ``values`` has shape (..., V) of value indices."""
        return state_index(self.values, values)

    def state_dict(self, values: np.ndarray) -> dict[str, str]:
        """One full state (value indices, shape (V,)) as {variable: value}."""
        return {name: self.values[v][int(values[v])] for v, name in enumerate(self.variables)}


def _schemes(per_automaton: list[SchemeChoice]) -> tuple[tuple[SchemeChoice, ...], np.ndarray]:
    """The distinct schemes of a stage (in first-use order) and each automaton's index."""
    distinct = tuple(dict.fromkeys(per_automaton)) or (SchemeChoice(),)
    index = {c: i for i, c in enumerate(distinct)}
    return distinct, np.array([index[c] for c in per_automaton], dtype=np.int64)


@frozen
class _Owner:
    """What one stage's automata are built from: an event (its algorithms) or a production subset
    (its productions), with what it sees and the learning settings of its automata.  Each action
    is (normalized cost, p(0), R0 of (6.10), W of (6.10))."""

    name: str
    sees: tuple[str, ...]
    learning: Learning
    actions: tuple[tuple[float, float, float, float], ...]


def _stage(
    owners: list[_Owner],
    variables: tuple[str, ...],
    values: tuple[tuple[str, ...], ...],
    top: bool,
) -> tuple[Stage, np.ndarray, list[np.ndarray]]:
    """One stage: an automaton per owner per state of what the owner sees (thesis 5.5).

    Returns:
        (the stage, (n_owners, n_states) automaton of each owner in each full state, the first
        full state of each automaton of each owner: an owner's automata are the stage's next
        contiguous rows, in the order of ``owners``).
    """
    names: list[str] = []
    firsts: list[np.ndarray] = []  # each owner's automata's first full states
    n_full = int(np.prod([len(v) for v in values])) if values else 1
    automaton = np.full((len(owners), n_full), -1, dtype=np.int64)
    for o_idx, owner in enumerate(owners):
        # the owner's states in the order they first occur among the full states
        automaton[o_idx] = projected_index(variables, values, owner.sees)
        automaton[o_idx] += len(names)
        first = first_states(variables, values, owner.sees)
        names.extend(itertools.repeat(owner.name, len(first)))
        firsts.append(first)
    sees = [owner.sees for owner in owners]
    states = SeenStates(variables, values, sees)
    labels = SeenStates(variables, values, sees, labels=True)
    width = max((len(o.actions) for o in owners), default=1)
    size = len(names)
    mask = np.zeros((size, width), dtype=bool)
    table = np.zeros((4, size, width))  # cost, p(0), R0, W
    lam_r = np.ones(size)
    lam_p = np.ones(size)
    accel = np.zeros(size, dtype=bool)
    start = 0
    for owner, first in zip(owners, firsts, strict=True):  # each owner's automata at once
        rows = slice(start, start + len(first))
        start += len(first)
        lrn = owner.learning
        for j, action in enumerate(owner.actions):
            mask[rows, j] = True
            table[:, rows, j] = np.asarray(action)[:, None]
        lam_r[rows] = lrn.forgetting_reliability
        lam_p[rows] = lrn.forgetting_production if top else lrn.forgetting_algorithm
        accel[rows] = lrn.acceleration
    schemes, of_owner = _schemes(
        [o.learning.top_scheme if top else o.learning.bottom_scheme for o in owners]
    )
    scheme_of = np.repeat(of_owner, [len(first) for first in firsts])
    stage = Stage(
        tuple(names), states, labels, mask, table[0], table[1], table[2],
        table[3], lam_r, lam_p, accel, schemes, scheme_of,
    )
    return stage, automaton, firsts


def compile_machine(
    machine: MachineModel,
    scenario: str | Scenario | None = None,
    *,
    settings: Settings | None = None,
) -> Program:
    """Compile ``machine`` into a :class:`Program` under the named scenario, or under
    ``settings`` (:func:`hgdl.model.settings.effective_settings`, e.g. held at one state)."""
    if settings is None:
        settings = effective_settings(machine, scenario)
    env = settings.environment
    variables = tuple(v.name for v in env.variables)
    values = tuple(v.values for v in env.variables)

    # --- bottom stage: one automaton per event per state of the variables it sees
    events = []
    for event, lrn in zip(machine.events, settings.event_learning, strict=True):
        actions = tuple(
            (alg.cost, alg.probability,
             *((alg.prior, alg.confidence) if lrn.priors and alg.prior is not None
               else (0.0, 0.0)))
            for alg in event.algorithms
        )
        events.append(_Owner(event.name, event.sees, lrn, actions))
    bottom, event_automaton, _ = _stage(events, variables, values, top=False)

    # --- the grammar's tables
    subsets = machine.subsets()
    nonterminals = tuple(subsets)
    nt_index = {nt: i for i, nt in enumerate(nonterminals)}
    n_prod = len(machine.productions)
    production_subset = np.zeros(n_prod, dtype=np.int64)
    production_slot = np.zeros(n_prod, dtype=np.int64)
    production_next = np.full(n_prod, -1, dtype=np.int64)
    lmax = max((len(p.events) for p in machine.productions), default=0) or 1
    production_events = np.full((n_prod, lmax), -1, dtype=np.int64)
    ev_index = {e.name: i for i, e in enumerate(machine.events)}
    slot = {pid: k for members in subsets.values() for k, pid in enumerate(members)}
    for p in machine.productions:
        nt = nt_index[(p.command, p.premise)]
        production_subset[p.id] = nt
        production_slot[p.id] = slot[p.id]
        if p.next is not None:
            production_next[p.id] = nt_index[(p.command, p.next)]
        for l_idx, e in enumerate(p.events):
            production_events[p.id, l_idx] = ev_index[e]

    # --- top stage: one automaton per production subset per macro-state
    owners = [
        _Owner(
            f"{command}/{premise}", subset_sees(machine, command, premise),
            settings.subset_learning[(command, premise)],
            tuple((0.0, machine.productions[pid].probability, 0.0, 0.0)
                  for pid in subsets[(command, premise)]),
        )
        for command, premise in nonterminals
    ]
    top, subset_automaton, firsts = _stage(owners, variables, values, top=True)
    at = top.size
    empty = np.zeros(at)
    direct = np.zeros(at, dtype=bool)
    row0 = 0
    for owner, s_idx in zip(owners, firsts, strict=True):
        # each subset's automata (its macro-states) at once; s_idx: the first full state of each
        rows = slice(row0, row0 + len(s_idx))
        row0 += len(s_idx)
        empty[rows] = owner.learning.empty_reliability
        direct[rows] = owner.learning.reinforcement == "direct"
    automaton_first = np.concatenate(firsts) if firsts else np.zeros(0, dtype=np.int64)

    start = np.array([nt_index[(c.name, c.start)] for c in machine.commands], dtype=np.int64)
    return Program(
        machine=machine,
        settings=settings,
        variables=variables,
        values=values,
        bottom=bottom,
        top=top,
        event_automaton=event_automaton,
        subset_automaton=subset_automaton,
        nonterminals=nonterminals,
        production_subset=production_subset,
        production_slot=production_slot,
        production_events=production_events,
        production_next=production_next,
        automaton_first=automaton_first,
        start=start,
        empty_reliability=empty,
        direct=direct,
    )
