"""The state space of a machine's environment: keys, labels, indices, what automata see, and how
often each state occurs.

An automaton that sees the variables ``(v_1, ..., v_k)`` has one state per combination of their
values (thesis 5.5); its key is the tuple of values in that order (``StateKey``) and its label
``"v_1=a,v_2=b"`` (``None`` when it sees nothing), the form used by ``hgdl.results/1``.  A *full*
state gives every variable a value; the runtime numbers full states in mixed-radix order over the
variables' values (:func:`full_states`, :func:`state_index`).  The one home of these rules for the
compiler, the runtime and the design-time analysis.
"""

from __future__ import annotations

import bisect
import itertools
import math
import operator
from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any, overload

from hgdl.model.machine import Command, Environment, MachineModel, StateKey, Switch

if TYPE_CHECKING:
    import numpy as np

__all__ = [
    "state_keys",
    "state_label",
    "project",
    "full_states",
    "state_index",
    "key_of",
    "projected_index",
    "seen_states",
    "seen_table",
    "first_states",
    "SeenStates",
    "subset_sees",
    "command_sees",
    "occupancy",
]


def state_keys(environment: Environment, sees: Sequence[str]) -> Iterator[StateKey]:
    """Every value combination of the variables ``sees``, in declaration order of the values."""
    values = [environment.variable(v).values for v in sees]
    yield from itertools.product(*values)


def state_label(sees: Sequence[str], key: StateKey) -> str | None:
    """``"lights=off"`` (``None`` for an automaton that sees no variable)."""
    if not sees:
        return None
    return ",".join(f"{v}={x}" for v, x in zip(sees, key, strict=True))


def project(sees: Sequence[str], key: StateKey, onto: Sequence[str]) -> StateKey:
    """The values of the variables ``onto`` (a subset of ``sees``) in the state ``key``."""
    where = dict(zip(sees, key, strict=True))
    return tuple(where[v] for v in onto)


def full_states(values: Sequence[Sequence[str]]) -> list[tuple[int, ...]]:
    """Every full state as value indices (one per variable), in mixed-radix order: the position
    of a state in the list is its :func:`state_index`."""
    return list(itertools.product(*[range(len(v)) for v in values]))


def state_index(values: Sequence[Sequence[str]], indices: np.ndarray) -> np.ndarray:
    """Mixed-radix index of full states; ``indices`` has shape (..., V) of integer value indices.

    The first variable's digit starts the sum (a new int64 array), so a machine of one variable
    (the furnace's fuel) pays one copy per call, not a loop of array operations."""
    if not values:
        import numpy as np

        return np.zeros(indices.shape[:-1], dtype=np.int64)
    idx = indices[..., 0].astype("int64")
    for v in range(1, len(values)):
        idx = idx * len(values[v]) + indices[..., v]
    return idx


def projected_index(
    variables: Sequence[str], values: Sequence[Sequence[str]], seen: Sequence[str]
) -> np.ndarray:
    """For every full state (in :func:`state_index` order), the mixed-radix index of its values
    of the variables ``seen`` taken in declaration order: the order in which the states of
    ``seen`` first occur among the full states.  Shape (n_full_states,), computed with numpy
    (no Python loop over the full states): the full states are laid out variable by variable
    (the last fastest), each variable's digit weighted by its stride among the seen variables
    (0 for a variable not seen), so the work is about twice the full states whatever the
    variables."""
    import numpy as np

    sizes = [len(v) for v in values]
    chosen = {variables.index(name) for name in seen}
    if len(chosen) <= 2:  # each seen digit broadcast over the full states: a pass or two
        out = np.zeros(math.prod(sizes), dtype=np.int64)
        for v in sorted(chosen):
            stride = math.prod(sizes[w] for w in chosen if w > v)
            digits = out.reshape(math.prod(sizes[:v]), sizes[v], math.prod(sizes[v + 1:]))
            digits += (np.arange(sizes[v], dtype=np.int64) * stride)[:, None]
        return out
    out = np.zeros(1, dtype=np.int64)
    for v, count in enumerate(sizes):
        stride = math.prod(sizes[w] for w in chosen if w > v) if v in chosen else 0
        out = (out[:, None] + np.arange(count, dtype=np.int64) * stride).reshape(-1)
    return out


def seen_states(
    variables: Sequence[str], values: Sequence[Sequence[str]], seen: Sequence[str]
) -> Iterator[tuple[StateKey, int]]:
    """Each state of the variables ``seen`` in :func:`projected_index` order: its key (values
    in the order of ``seen``) and the first full state in which it occurs (the other variables
    at their first values)."""
    keys, _, first = seen_table(variables, values, seen)
    yield from zip(keys, first.tolist(), strict=True)


def seen_table(
    variables: Sequence[str], values: Sequence[Sequence[str]], seen: Sequence[str]
) -> tuple[list[StateKey], list[str | None], np.ndarray]:
    """What :func:`seen_states` lists, all at once: the keys, their :func:`state_label` and
    the first full state of each (an int64 array, :func:`first_states`), in
    :func:`projected_index` order (:class:`SeenStates`)."""
    keys = list(SeenStates(variables, values, [seen]))
    labels = list(SeenStates(variables, values, [seen], labels=True))
    return keys, labels, first_states(variables, values, seen)


def first_states(
    variables: Sequence[str], values: Sequence[Sequence[str]], seen: Sequence[str]
) -> np.ndarray:
    """The first full state of each state of the variables ``seen``, in
    :func:`projected_index` order: the dot product of its digits with the variables'
    full-state strides (numpy, no Python loop over the states)."""
    import numpy as np

    sizes = [len(v) for v in values]
    first = np.zeros(1, dtype=np.int64)
    for v in sorted(variables.index(name) for name in seen):
        # the mixed-radix index over the seen digits, weighted by full strides
        first = (first.reshape(-1, 1) + np.arange(sizes[v], dtype=np.int64) * math.prod(
            sizes[v + 1:])).reshape(-1)
    return first


class SeenStates(Sequence[Any]):
    """The state keys (or, with ``labels``, their :func:`state_label`) of a stage's automata:
    for each owner in turn (the variables it sees), its states in :func:`projected_index`
    order, each made when read.  A machine of many macro-states (2^20 states of one subset)
    holds no tuple or string per automaton: the summary reads a few, the results' JSON all
    of them, one at a time.

    A state's key lists its values in the order of ``seen``; its digits are the mixed-radix
    digits of its place among the owner's states over the seen variables in declaration
    order (the last fastest), as ``itertools.product`` lists them."""

    def __init__(self, variables: Sequence[str], values: Sequence[Sequence[str]],
                 owners: Sequence[Sequence[str]], labels: bool = False) -> None:
        self._labels = labels
        #: per owner: the seen variables' indices in declaration order, their values, the
        #: place of each seen variable (in the order of ``seen``) among them, its name parts
        self._owners: list[tuple[list[Sequence[str]], list[int], list[list[str]], bool]] = []
        self._ends: list[int] = []
        total = 0
        for seen in owners:
            order = sorted(variables.index(name) for name in seen)
            position = [order.index(variables.index(n)) for n in seen]
            parts = [[f"{variables[v]}={x}" for x in values[v]] for v in order]
            self._owners.append(([values[v] for v in order], position, parts, bool(seen)))
            total += math.prod(len(values[v]) for v in order)
            self._ends.append(total)

    def __len__(self) -> int:
        return self._ends[-1] if self._ends else 0

    def _one(self, owner: int, at: int) -> Any:
        vals, position, parts, any_seen = self._owners[owner]
        if self._labels and not any_seen:
            return None
        digits = [0] * len(vals)
        for i in range(len(vals) - 1, -1, -1):
            at, digits[i] = divmod(at, len(vals[i]))
        if self._labels:
            return ",".join([parts[i][digits[i]] for i in position])
        return tuple(vals[i][digits[i]] for i in position)

    @overload
    def __getitem__(self, index: int) -> Any: ...

    @overload
    def __getitem__(self, index: slice) -> tuple[Any, ...]: ...

    def __getitem__(self, index: int | slice) -> Any:
        if isinstance(index, slice):
            return tuple(self[i] for i in range(*index.indices(len(self))))
        index = operator.index(index)
        size = len(self)
        if index < 0:
            index += size
        if not 0 <= index < size:
            raise IndexError("state index out of range")
        owner = bisect.bisect_right(self._ends, index)
        return self._one(owner, index - (self._ends[owner - 1] if owner else 0))

    def __iter__(self) -> Iterator[Any]:
        for vals, position, parts, any_seen in self._owners:
            if self._labels and not any_seen:
                yield None
                continue
            in_order = position == list(range(len(position)))
            if self._labels:
                for combo in itertools.product(*parts):
                    yield ",".join(combo if in_order else [combo[i] for i in position])
            else:
                for key in itertools.product(*vals):
                    yield key if in_order else tuple(key[i] for i in position)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, SeenStates | tuple | list):
            return tuple(self) == tuple(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        kind = "labels" if self._labels else "keys"
        return f"<SeenStates: {len(self)} {kind}>"


def key_of(
    variables: Sequence[str],
    values: Sequence[Sequence[str]],
    full: Sequence[int],
    seen: Sequence[str],
) -> StateKey:
    """The state key of the variables ``seen`` in the full state ``full`` (value indices)."""
    return tuple(values[variables.index(v)][full[variables.index(v)]] for v in seen)


def _in_declaration_order(machine: MachineModel, seen: set[str]) -> tuple[str, ...]:
    return tuple(v.name for v in machine.environment.variables if v.name in seen)


def subset_sees(machine: MachineModel, command: str, premise: str) -> tuple[str, ...]:
    """The macro-state variables of a production subset: the union of what its productions'
    events see (thesis 5.5), in declaration order."""
    return _in_declaration_order(machine, {
        v
        for p in machine.productions
        if p.command == command and p.premise == premise
        for e in p.events
        for v in machine.event(e).sees
    })


def command_sees(machine: MachineModel, command: Command) -> tuple[str, ...]:
    """The variables any event of ``command``'s grammar sees, in declaration order."""
    return _in_declaration_order(machine, {
        v
        for pid in command.productions
        for e in machine.productions[pid].events
        for v in machine.event(e).sees
    })


def _variable_occupancy(
    environment: Environment, name: str, iterations: int
) -> np.ndarray:
    """Mean over task runs of the distribution of one variable (switches, then chain steps)."""
    import numpy as np

    var = environment.variable(name)
    index = {v: i for i, v in enumerate(var.values)}
    dist = np.zeros(len(var.values))
    dist[index[var.initial]] = 1.0
    switches: dict[int, list[Switch]] = {}
    for s in environment.schedule:
        if s.variable == name:
            switches.setdefault(s.iteration, []).append(s)
    chain = next((c for c in environment.chains if c.variable == name), None)
    matrix = None if chain is None else np.asarray(chain.matrix, dtype=float)
    total = np.zeros_like(dist)
    for t in range(max(iterations, 1)):
        for s in switches.get(t, ()):
            dist = np.zeros_like(dist)
            dist[index[s.value]] = 1.0
        total += dist
        if matrix is not None:
            dist = dist @ matrix
    return total / max(iterations, 1)


def occupancy(
    environment: Environment, iterations: int, variables: Sequence[str]
) -> Mapping[StateKey, float]:
    """``Pr{x}``: the expected fraction of task runs the true state spends in each state.

    Variables evolve independently: at the start of each task run the schedule's switches apply,
    and between task runs each variable with a Markov chain takes one step.  The joint
    distribution over ``variables`` is the product of the per-variable occupancies.

    Args:
        environment: the environment in effect.
        iterations: task runs per sample function.
        variables: the variables of the joint state, in the order of the keys.

    Returns:
        state key -> probability, over every combination (summing to 1).
    """
    marginals = [_variable_occupancy(environment, v, iterations) for v in variables]
    out: dict[StateKey, float] = {}
    for key in state_keys(environment, variables):
        prob = 1.0
        for v, value, marginal in zip(variables, key, marginals, strict=True):
            prob *= float(marginal[environment.variable(v).values.index(value)])
        out[key] = prob
    return out
