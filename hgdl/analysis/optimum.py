"""The exact optimum of a machine: what its hierarchical automaton should converge to.

For known reliabilities R(a|x) (the algorithms' tables, or estimates supplied by the caller for
implemented algorithms) this computes, without simulating:

* **bottom stage**, per event and state of the variables it sees: every algorithm's
  ``J = 1 - R + C`` (5.19) and the optimal algorithm(s).  At the optimum the optimal algorithm has
  probability 1 (ties within 1e-12 share it equally, binding choice 5), so the event's R and C are
  the probability-weighted means (5.1)/(5.2) at those probabilities;
* **top stage**, per production subset and macro-state: every production's ``J = 1 - R + C``
  (5.23) at the optimal bottom stage and the optimal production(s).  Under *indirect*
  reinforcement a production's C is the sum and R the product over the events of its own
  consequent (5.3), (5.5), binding choice 7; a production with no events has R =
  ``empty_reliability`` and C = 0.  Under *direct* reinforcement (binding choice 8) a production's
  R is the probability that the whole task derived through it succeeds,
  ``R(r) = rho(B) * prod_{e in E_r} R(e) * V(next(r))``: ``rho(B)`` is the mean success
  probability of the events derived before its premise B is reached, ``V(A)`` the success
  probability of what nonterminal A derives, both under the converged production probabilities
  (found by iterating best responses to a fixed point); C is still propagated (5.3).  Because
  that R involves events outside the subset, direct-reinforcement subsets are reported per state
  of the command's variables;
* **tasks**, per command and state: every task of the grammar (enumerated up to the machine's
  derivation and length bounds) with R = product and C = sum over its events, J = 1 - R + C,
  its word probability (product of its productions' probabilities) at the initial and at the
  optimal probabilities; the *optimal task* is the most probable one at the optimum (the task the
  HLSA converges to by Theorem 5.4.1), which need not be the task of least J;
* **entropies** (Defs 5.3.11-5.3.14, :mod:`hgdl.theory.entropy`) at the initial and at the
  optimal probabilities: per event and production, per command (H(T|X), <H(t|X)>, H(X), H(c))
  and for the machine (H(C|X), <H(c|X)>, H(X), H(IM)).  ``Pr{x}`` is the expected fraction of
  task runs spent in each state under the scenario's schedule and chains
  (:func:`hgdl.model.states.occupancy`); commands are issued with equal probability.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from hgdl.analysis import optimum_results
from hgdl.analysis.optimum_grammar import (
    MAX_ROUNDS,
    MAX_TASKS,
    EventTable,
    StateGrammar,
    direct_reliability,
    enumerate_tasks,
    optimal_shares,
    rows_by_length,
    solve_policy,
    state_grammar,
)
from hgdl.analysis.optimum_results import (
    AlgorithmValue,
    CommandOptimum,
    EntropyTerms,
    EventOptimum,
    Optimum,
    ProductionValue,
    ReliabilityUnknownError,
    SubsetOptimum,
    TaskValue,
)
from hgdl.analysis.reliabilities import ReliabilityEstimates, known_reliability
from hgdl.analysis.unconditional import unconditional_entropies
from hgdl.model.machine import (
    Command,
    Environment,
    Learning,
    MachineModel,
    PrimitiveEvent,
    Scenario,
    StateKey,
    draws_from_table,
)
from hgdl.model.settings import Settings, effective_settings
from hgdl.model.states import (
    command_sees,
    occupancy,
    project,
    state_keys,
    state_label,
    subset_sees,
)
from hgdl.theory import entropy as H
from hgdl.theory import estimators as est
from hgdl.theory.sums import dot_rows

#: the result records (:mod:`hgdl.analysis.optimum_results`) are part of this module's interface
__all__ = ["TIE_TOLERANCE", "MAX_TASKS", *optimum_results.__all__, "optimum", "StateOptimum",
           "state_optimum"]

#: J values within this distance of the minimum are ties (binding choice 5): the runtime's rule.
TIE_TOLERANCE = est.TIE_TOLERANCE



# --------------------------------------------------------------------------- helpers


def _events(
    machine: MachineModel, estimates: ReliabilityEstimates | None, outcomes: str
) -> EventTable:
    missing: list[tuple[str, str, str | None]] = []
    known: list[tuple[PrimitiveEvent, StateKey, str | None, np.ndarray, list[str]]] = []
    for event in machine.events:
        for key in state_keys(machine.environment, event.sees):
            label = state_label(event.sees, key)
            r: list[float] = []
            src: list[str] = []
            for alg in event.algorithms:
                use_table = draws_from_table(alg, outcomes)
                found = known_reliability(
                    event.name, alg, key, estimates if estimates else None
                )
                if found is not None and (found[1] == "estimate" or use_table):
                    r.append(found[0])
                    src.append(found[1])
                else:
                    missing.append((event.name, alg.name, label))
                    r.append(np.nan)
                    src.append("unknown")
            if any(s == "unknown" for s in src):
                continue
            known.append((event, key, label, np.array(r), src))
    if missing:
        raise ReliabilityUnknownError(missing)
    shares, entropies, means = _event_shares([event for event, *_ in known],
                                             [r for *_, r, _ in known])
    return EventTable({
        (event.name, key): _event_optimum(event, key, label, r, src, share, entropy, mean)
        for (event, key, label, r, src), share, entropy, mean in zip(known, shares, entropies,
                                                                     means, strict=True)
    })


def _event_shares(
    events: list[PrimitiveEvent], reliabilities: list[np.ndarray]
) -> tuple[list[tuple[np.ndarray, ...]], list[tuple[float, float]],
           list[tuple[float, float, float, float, float]]]:
    """(C, p(0), J of (5.19), the optimal probabilities) of the algorithms of each event (in a
    state of it), its H(e|x) (Def. 5.3.11) at the initial and at the optimal probabilities,
    and its R (5.2), C (5.1) and J (5.19) at the optimal probabilities with R and C at the
    initial ones, computed for all events of the same number of algorithms at once: J is
    elementwise, the optimal shares are a row's minimum, tie count and division, the
    entropies' sums are reduced row by row and the means are each row's own dot product
    (:func:`hgdl.theory.sums.dot_rows`), so each row has the bits it has on its own."""
    shares: list[tuple[np.ndarray, ...]] = [()] * len(events)
    entropies: list[tuple[float, float]] = [(0.0, 0.0)] * len(events)
    means: list[tuple[float, float, float, float, float]] = [(0.0,) * 5] * len(events)
    for rows in rows_by_length(reliabilities).values():
        r = np.array([reliabilities[i] for i in rows], dtype=float).reshape(len(rows), -1)
        c = np.array([[a.cost for a in events[i].algorithms] for i in rows],
                     dtype=float).reshape(r.shape)
        p0 = np.array([[a.probability for a in events[i].algorithms] for i in rows],
                      dtype=float).reshape(r.shape)
        j = est.cost_function(r, c)  # (5.19)
        p_opt = optimal_shares(j)
        initial = H.event_entropy(p0, r).tolist()
        optimal = H.event_entropy(p_opt, r).tolist()
        r_opt, c_opt = dot_rows(p_opt, r), dot_rows(p_opt, c)  # (5.2), (5.1)
        row_means = zip(r_opt.tolist(), c_opt.tolist(),
                        est.cost_function(r_opt, c_opt).tolist(),
                        dot_rows(p0, r).tolist(), dot_rows(p0, c).tolist(), strict=True)
        for n, (i, mean) in enumerate(zip(rows, row_means, strict=True)):
            shares[i] = (c[n], p0[n], j[n], p_opt[n])
            entropies[i] = (initial[n], optimal[n])
            means[i] = mean
    return shares, entropies, means


def _event_optimum(
    event: PrimitiveEvent, key: StateKey, label: str | None, r: np.ndarray, src: list[str],
    shares: tuple[np.ndarray, ...], entropies: tuple[float, float],
    means: tuple[float, float, float, float, float],
) -> EventOptimum:
    c, p0, j, p_opt = shares
    r_opt, c_opt, j_opt, r_0, c_0 = means
    algorithms = tuple(
        AlgorithmValue(a.name, r_i, c_i, j_i, s, p0_i, p_i)
        for a, r_i, c_i, j_i, s, p0_i, p_i in zip(
            event.algorithms, r.tolist(), c.tolist(), j.tolist(), src, p0.tolist(),
            p_opt.tolist(), strict=True)
    )
    return EventOptimum(
        event.name,  # event
        label,  # state
        key,
        algorithms,
        tuple(v.algorithm for v in algorithms if v.optimal_probability > 0),  # optimal
        r_opt,  # reliability
        c_opt,  # cost
        j_opt,  # cost_function
        r_0,  # initial_reliability
        c_0,  # initial_cost
        1.0 - r_0 + c_0,  # initial_cost_function
        entropies[0],  # entropy_initial
        entropies[1],  # entropy_optimal
    )


# --------------------------------------------------------------------------- entry point


def optimum(
    machine: MachineModel,
    *,
    scenario: str | Scenario | None = None,
    reliabilities: ReliabilityEstimates | None = None,
) -> Optimum:
    """The exact optimum of ``machine`` (see the module docstring for what is computed).

    Args:
        machine: the checked machine.
        scenario: a scenario name (or object) whose learning settings, initial state, schedule,
            chains and outcome mode apply.
        reliabilities: R(a|x) estimated elsewhere, ``(event, algorithm, state key) -> R``; they
            take precedence over the tables, and are required for implemented algorithms
            (unless the outcome mode is ``table`` and they have a table).

    Raises:
        ReliabilityUnknownError: an implemented algorithm has no reliability.
        HgdlUsageError: unknown scenario.
    """
    settings = effective_settings(machine, scenario)
    scen = settings.scenario
    outcomes = settings.outcomes
    env, iterations = settings.environment, settings.iterations
    table = _events(machine, reliabilities, outcomes)

    subsets_out: list[SubsetOptimum] = []
    commands_out: list[CommandOptimum] = []
    command_entropy: dict[str, tuple[EntropyTerms, EntropyTerms]] = {}
    converged = True
    notes: list[str] = []
    command_reliability: dict[str, dict[StateKey, tuple[float, float]]] = {}

    for command in machine.commands:
        variables = command_sees(machine, command)
        px = occupancy(env, iterations, variables)
        seen_macro: set[tuple[str, StateKey]] = set()
        per_state: list[CommandOptimum] = []
        for key in state_keys(env, variables):
            ok, subsets, c_opt = _at_state(machine, settings, table, command, key, seen_macro)
            converged &= ok
            if not ok:
                notes.append(
                    f"{command.name} [{state_label(variables, key)}]: direct-reinforcement "
                    f"optimum did not settle in {MAX_ROUNDS} rounds"
                )
            subsets_out.extend(subsets)
            per_state.append(c_opt)
            command_reliability.setdefault(command.name, {})[key] = (
                c_opt.reliability_initial, c_opt.reliability_optimal
            )
        commands_out.extend(per_state)
        command_entropy[command.name] = _command_entropy(per_state, px)

    machine_terms, state_probs = _machine_entropy(machine, env, iterations, command_reliability)
    if machine.command_process is not None and machine.command_process.triggers:
        notes.append("H(IM) takes Pr{c|x} from the 'issue' rows: how often the triggers fire "
                     "depends on the plant (simulate records the machine entropy per task run)")
    events_out = tuple(table.values.values())
    return Optimum(
        machine=machine.name,
        file=machine.file,
        scenario=scen.name if scen is not None else None,
        state_probabilities=state_probs,
        events=events_out,
        subsets=tuple(subsets_out),
        commands=tuple(commands_out),
        command_entropy=command_entropy,
        machine_entropy=machine_terms,
        converged=converged,
        notes=tuple(notes),
        unconditional_entropy=unconditional_entropies(
            machine, events_out, tuple(subsets_out), tuple(commands_out), env, iterations
        ),
    )


def _at_state(
    machine: MachineModel,
    settings: Settings,
    table: EventTable,
    command: Command,
    key: StateKey,
    seen_macro: set[tuple[str, StateKey]],
) -> tuple[bool, list[SubsetOptimum], CommandOptimum]:
    """The optimum of ``command`` in one state ``key`` of its variables: whether the
    direct-reinforcement fixed point settled, its subsets' optima (those of macro-states not in
    ``seen_macro``, which is updated) and the command's."""
    variables = command_sees(machine, command)
    learning = {
        p.premise: settings.subset_learning[(command.name, p.premise)]
        for p in (machine.productions[i] for i in command.productions)
    }
    initial = {i: machine.productions[i].probability for i in command.productions}
    g = state_grammar(machine, command, table, variables, key)
    policy, values, ok = solve_policy(g, learning, initial)
    direct_0 = direct_reliability(g, initial, initial, 0)
    subsets = _subsets(machine, command, g, learning, policy, initial, values, direct_0,
                       variables, key, seen_macro)
    c_opt = _command_state(command, g, table, machine, variables, key, policy, initial)
    return ok, subsets, c_opt


class StateOptimum:
    """The optimum of ``machine`` in the states asked for only, computed when first asked:
    the same records as :func:`optimum` (each state's optimum depends on that state alone),
    for a simulation's reports, so their cost follows the states its runs used rather than
    every combination of the variables' values.

    Raises (on construction) what :func:`optimum` raises.
    """

    def __init__(self, machine: MachineModel, scenario: str | Scenario | None = None) -> None:
        self.machine = machine
        self.settings = effective_settings(machine, scenario)
        self.table = _events(machine, None, self.settings.outcomes)
        self._events = {(e.event, e.state): e for e in self.table.values.values()}
        self._states: dict[tuple[str, StateKey],
                           tuple[CommandOptimum, dict[str, SubsetOptimum]]] = {}

    def event(self, name: str, state: str | None = None) -> EventOptimum:
        """The optimum of event ``name`` in the state labelled ``state`` (KeyError if none)."""
        return self._events[(name, state)]

    def _state(self, command: Command, key: StateKey
               ) -> tuple[CommandOptimum, dict[str, SubsetOptimum]]:
        if (command.name, key) not in self._states:
            _, subsets, c_opt = _at_state(self.machine, self.settings, self.table, command, key,
                                          set())
            self._states[(command.name, key)] = (c_opt, {s.premise: s for s in subsets})
        return self._states[(command.name, key)]

    def command(self, name: str, values: Mapping[str, str]) -> CommandOptimum:
        """The optimum of command ``name`` in the state of its variables given by ``values``."""
        command = self.machine.command(name)
        key = tuple(values[v] for v in command_sees(self.machine, command))
        return self._state(command, key)[0]

    def subset(self, command: str, premise: str, sees: Sequence[str],
               values: Mapping[str, str]) -> SubsetOptimum:
        """The optimum of subset ``command/premise`` in the state ``values`` of the variables
        ``sees`` (what its automata see), as :meth:`Optimum.subset` finds it by label: KeyError
        for a directly reinforced subset whose automata see less than its command (it is
        analysed per state of the command's variables)."""
        cmd = self.machine.command(command)
        variables = command_sees(self.machine, cmd)
        learning = self.settings.subset_learning[(command, premise)]
        if learning.reinforcement == "direct" and tuple(sees) != tuple(variables):
            raise KeyError((command, premise, tuple(values.get(v) for v in sees)))
        # the other variables' values do not matter to an indirectly reinforced subset
        env = self.machine.environment
        key = tuple(values[v] if v in sees else env.variable(v).values[0] for v in variables)
        return self._state(cmd, key)[1][premise]


#: The last StateOptimum made: a simulation's reports share it (and the states it computed).
_LAST_STATES: list[tuple[MachineModel, str | Scenario | None, StateOptimum]] = []


def state_optimum(machine: MachineModel, scenario: str | Scenario | None = None
                  ) -> StateOptimum:
    """The :class:`StateOptimum` of ``machine`` under ``scenario``, shared by the callers that
    ask for the same machine object and scenario (the model is frozen)."""
    if _LAST_STATES and _LAST_STATES[0][0] is machine and _LAST_STATES[0][1] == scenario:
        return _LAST_STATES[0][2]
    made = StateOptimum(machine, scenario)
    _LAST_STATES[:] = [(machine, scenario, made)]
    return made


def _subsets(
    machine: MachineModel,
    command: Command,
    g: StateGrammar,
    learning: Mapping[str, Learning],
    policy: Mapping[int, float],
    initial: Mapping[int, float],
    values: Mapping[int, tuple[float, float, float]],
    direct_initial: Mapping[int, float],
    variables: Sequence[str],
    key: StateKey,
    seen: set[tuple[str, StateKey]],
) -> list[SubsetOptimum]:
    out = []
    for premise, ids in g.subsets.items():
        lrn = learning[premise]
        direct = lrn.reinforcement == "direct"
        sees = variables if direct else subset_sees(machine, command.name, premise)
        macro = project(variables, key, sees)
        if (premise, macro) in seen:
            continue  # indirect: the same macro-state was reported for another full state
        seen.add((premise, macro))
        prods = []
        for pid in ids:
            p = g.by_id(pid)
            r, c, j = values[pid]
            if direct:
                h0 = float(H.production_entropy_direct(direct_initial[pid]))
                h1 = float(H.production_entropy_direct(r))
            else:
                h0, h1 = g.h_events[pid]
            prods.append(
                ProductionValue(pid, p.events, p.next, r, c, j, initial[pid], policy[pid], h0, h1)
            )
        out.append(
            SubsetOptimum(
                command=command.name,
                premise=premise,
                state=state_label(sees, macro),
                key=macro,
                reinforcement=lrn.reinforcement,
                productions=tuple(prods),
                optimal=tuple(pid for pid in ids if policy[pid] > 0),
            )
        )
    return out


def _command_state(
    command: Command,
    g: StateGrammar,
    table: EventTable,
    machine: MachineModel,
    variables: Sequence[str],
    key: StateKey,
    policy: Mapping[int, float],
    initial: Mapping[int, float],
) -> CommandOptimum:
    derivations, truncated = enumerate_tasks(g, initial, policy)
    at = {e: table.at(machine, e, variables, key)  # each event's values, looked up once
          for pid in command.productions for e in machine.productions[pid].events}
    # one column per event and production: each task's product or sum below reduces the same
    # float64 values in the same order as over a list of them (the same bits), in C
    slot = {e: i for i, e in enumerate(at)}
    vals = list(at.values())
    r_col = np.array([v.reliability for v in vals], dtype=float)
    r0_col = np.array([v.initial_reliability for v in vals], dtype=float)
    c_col = np.array([v.cost for v in vals], dtype=float)
    h0_col = np.array([v.entropy_initial for v in vals], dtype=float)
    h1_col = np.array([v.entropy_optimal for v in vals], dtype=float)
    ids = list(command.productions)
    row = np.zeros(max(ids, default=0) + 1, dtype=np.intp)  # production id -> its column
    row[ids] = np.arange(len(ids))
    p0_col = np.array([initial[i] for i in ids], dtype=float)
    p1_col = np.array([policy[i] for i in ids], dtype=float)
    # a task's events are its productions' own events in order: each production's event slots
    # laid end to end, ``first[k]`` the first of column k's and ``width[k]`` how many
    own = [[slot[e] for e in machine.productions[i].events] for i in ids]
    width = np.array([len(o) for o in own], dtype=np.intp)
    first = np.concatenate([[0], np.cumsum(width)[:-1]]).astype(np.intp)
    laid = np.array([k for o in own for k in o], dtype=np.intp)
    tasks, r0_list = _task_values(derivations, row, width, first, laid,
                                  (r_col, r0_col, c_col, h0_col, h1_col, p0_col, p1_col))
    p0 = np.array([t.initial_probability for t in tasks])
    p1 = np.array([t.optimal_probability for t in tasks])
    r0 = np.array(r0_list)
    r1 = np.array([t.reliability for t in tasks])
    h0 = np.array([t.entropy_initial for t in tasks])
    h1 = np.array([t.entropy_optimal for t in tasks])
    best = int(np.argmax(p1)) if tasks and p1.max() > 0 else None
    cheapest = min(tasks, key=lambda t: t.cost_function) if tasks else None
    return CommandOptimum(
        command=command.name,
        state=state_label(variables, key),
        key=key,
        tasks=tuple(tasks),
        optimal_task=None if best is None else tasks[best],
        least_cost_task=cheapest,
        reliability_initial=float(p0 @ r0),
        reliability_optimal=float(p1 @ r1),
        task_equivocation_initial=float(H.choice_entropy(p0)),
        task_equivocation_optimal=float(H.choice_entropy(p1)),
        mean_task_entropy_initial=float(p0 @ h0),
        mean_task_entropy_optimal=float(p1 @ h1),
        truncated=truncated,
        initial_mass=float(p0.sum()),
    )


def _task_values(
    derivations: list[tuple[tuple[str, ...], tuple[int, ...]]],
    row: np.ndarray,
    width: np.ndarray,
    first: np.ndarray,
    laid: np.ndarray,
    columns: tuple[np.ndarray, ...],
) -> tuple[list[TaskValue], list[float]]:
    """Each task's R (a product over its events), C (their sum), J = 1 - R + C, word
    probabilities (products over its productions) and H(t|x) (Def. 5.3.12) at the initial and
    the optimal probabilities, with R at the initial ones; tasks of the same number of events
    and productions at once, as rows of (tasks, events) and (tasks, productions) arrays: the
    products multiply in order along a row and the entropies are ``task_entropy`` of the row,
    as of the row alone; the costs are added column by column from +0.0, Python's ``sum`` of
    the list (so the same bits)."""
    r_col, r0_col, c_col, h0_col, h1_col, p0_col, p1_col = columns
    tasks: list[TaskValue | None] = [None] * len(derivations)
    r0_list = [0.0] * len(derivations)
    shapes: dict[tuple[int, int], list[int]] = {}
    for i, (events, used) in enumerate(derivations):
        shapes.setdefault((len(events), len(used)), []).append(i)
    for (n_events, n_used), group in shapes.items():
        us = row[np.array([derivations[i][1] for i in group], dtype=np.intp).reshape(
            len(group), n_used)]
        n_ev = width[us]
        ends = np.cumsum(n_ev, axis=1)
        # the slot of each event of each task: its production's first slot, then in order
        starts = np.repeat((first[us] - (ends - n_ev)).ravel(), n_ev.ravel()).reshape(
            len(group), n_events)
        ev = laid[starts + np.arange(n_events)]
        r = np.prod(r_col[ev], axis=1)
        r0 = np.prod(r0_col[ev], axis=1)
        costs = c_col[ev]
        c = np.zeros(len(group))
        for k in range(n_events):
            c += costs[:, k]
        j = 1.0 - r + c
        q0 = np.prod(p0_col[us], axis=1)
        q1 = np.prod(p1_col[us], axis=1)
        h0 = H.task_entropy(h0_col[ev])
        h1 = H.task_entropy(h1_col[ev])
        for i, values in zip(group, zip(r.tolist(), c.tolist(), j.tolist(), q0.tolist(),
                                        q1.tolist(), h0.tolist(), h1.tolist(), strict=True),
                             strict=True):
            events, used = derivations[i]
            tasks[i] = TaskValue(events, used, *values)
        for i, value in zip(group, r0.tolist(), strict=True):
            r0_list[i] = value
    return tasks, r0_list  # type: ignore[return-value]


def _command_entropy(
    per_state: Sequence[CommandOptimum], px: Mapping[StateKey, float]
) -> tuple[EntropyTerms, EntropyTerms]:
    """H(c) = H(T|X) + <H(t|X)> + H(X) (5.15), at the initial and the optimal probabilities."""
    w = np.array([px[c.key] for c in per_state])
    hx = float(H.state_entropy(w))
    initial = EntropyTerms(
        float(w @ [c.task_equivocation_initial for c in per_state]),
        float(w @ [c.mean_task_entropy_initial for c in per_state]),
        hx,
    )
    optimal = EntropyTerms(
        float(w @ [c.task_equivocation_optimal for c in per_state]),
        float(w @ [c.mean_task_entropy_optimal for c in per_state]),
        hx,
    )
    return initial, optimal


def _machine_entropy(
    machine: MachineModel,
    env: Environment,
    iterations: int,
    command_reliability: Mapping[str, Mapping[StateKey, tuple[float, float]]],
) -> tuple[tuple[EntropyTerms, EntropyTerms], dict[str | None, float]]:
    """H(IM) = H(C|X) + <H(c|X)> + H(X) (Def. 5.3.14), Pr{c|x} from the command process
    (:meth:`hgdl.model.commands.CommandProcess.design_probabilities`; without one, the first
    command always)."""
    process = machine.command_process
    named = {v for r in process.rows for v, _ in r.when} if process is not None else set()
    variables = tuple(
        v.name for v in env.variables
        if v.name in named or any(v.name in e.sees for e in machine.events)
    )
    px_map = occupancy(env, iterations, variables)
    keys = list(px_map)
    px = np.array([px_map[k] for k in keys])
    nc = len(machine.commands)
    pc = np.zeros((len(keys), nc))
    for i, key in enumerate(keys):
        state = dict(zip(variables, key, strict=True))
        row = (process.design_probabilities(state, iterations) if process is not None
               else (1.0,))
        pc[i, :len(row)] = row[:nc]
    pair = []
    for which in (0, 1):
        rc = np.zeros((len(keys), nc))
        for i, key in enumerate(keys):
            for j, command in enumerate(machine.commands):
                cv = command_sees(machine, command)
                rc[i, j] = command_reliability[command.name][project(variables, key, cv)][which]
        eq, mean, hx = H.machine_entropy_terms(px, pc, rc)
        pair.append(EntropyTerms(float(eq), float(mean), float(hx)))
    labels = {state_label(variables, k): float(px_map[k]) for k in keys}
    return (pair[0], pair[1]), labels
