"""What :func:`hgdl.analysis.optimum.optimum` returns: the optimal values and entropies of a
machine's events, production subsets and commands per state, and the error for reliabilities
not known."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import field
from typing import Any

from hgdl.errors import HgdlUsageError
from hgdl.files import name_text
from hgdl.model.machine import StateKey
from hgdl.records import frozen

__all__ = [
    "ReliabilityUnknownError",
    "AlgorithmValue",
    "EventOptimum",
    "ProductionValue",
    "SubsetOptimum",
    "TaskValue",
    "CommandOptimum",
    "EntropyTerms",
    "Optimum",
]


class ReliabilityUnknownError(HgdlUsageError):
    """Some algorithms have no known reliability (implemented algorithms without estimates).

    ``missing`` lists ``(event, algorithm, state label)``.
    """

    def __init__(self, missing: Sequence[tuple[str, str, str | None]]) -> None:
        self.missing = tuple(missing)
        names = sorted({f"{e}.{a}" for e, a, _ in self.missing})
        shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
        super().__init__(
            f"no reliability known for {len(names)} implemented algorithm(s) ({shown}); "
            "their reliabilities must be estimated by running them"
        )


# --------------------------------------------------------------------------- results


@frozen
class AlgorithmValue:
    """One algorithm of an event in one state: R, C, J = 1 - R + C (5.19), probabilities."""

    algorithm: str
    reliability: float
    cost: float
    cost_function: float
    source: str
    initial_probability: float
    optimal_probability: float


@frozen
class EventOptimum:
    """The bottom-stage optimum of one event in one state.

    ``reliability``/``cost``/``cost_function`` are (5.1)/(5.2)/(5.19) at the optimal algorithm
    probabilities, the ``initial_*`` ones at the initial probabilities.
    """

    event: str
    state: str | None
    key: StateKey
    algorithms: tuple[AlgorithmValue, ...]
    optimal: tuple[str, ...]
    reliability: float
    cost: float
    cost_function: float
    initial_reliability: float
    initial_cost: float
    initial_cost_function: float
    entropy_initial: float
    entropy_optimal: float


@frozen
class ProductionValue:
    """One production in one (macro-)state: R, C, J (5.23), probabilities and entropy."""

    id: int
    events: tuple[str, ...]
    next: str | None
    reliability: float
    cost: float
    cost_function: float
    initial_probability: float
    optimal_probability: float
    entropy_initial: float
    entropy_optimal: float


@frozen
class SubsetOptimum:
    """The top-stage optimum of one production subset (conflict set) in one state."""

    command: str
    premise: str
    state: str | None
    key: StateKey
    reinforcement: str
    productions: tuple[ProductionValue, ...]
    optimal: tuple[int, ...]


@frozen
class TaskValue:
    """One task (a derivation) in one state, at the optimal bottom stage."""

    events: tuple[str, ...]
    productions: tuple[int, ...]
    reliability: float
    cost: float
    cost_function: float
    initial_probability: float
    optimal_probability: float
    entropy_initial: float
    entropy_optimal: float


@frozen
class CommandOptimum:
    """A command in one state of the variables its events see.

    ``optimal_task`` is the most probable task at the optimum (None if no task has positive
    probability, e.g. an optimum that loops); ``least_cost_task`` the task of least J.
    ``reliability_*`` is ``R(c|x) = sum_t Pr{t|x} R(t|x)``.  ``truncated`` says the grammar has
    more tasks than were enumerated; ``initial_mass`` is the initial probability they cover.
    """

    command: str
    state: str | None
    key: StateKey
    tasks: tuple[TaskValue, ...]
    optimal_task: TaskValue | None
    least_cost_task: TaskValue | None
    reliability_initial: float
    reliability_optimal: float
    task_equivocation_initial: float
    task_equivocation_optimal: float
    mean_task_entropy_initial: float
    mean_task_entropy_optimal: float
    truncated: bool
    initial_mass: float


@frozen
class EntropyTerms:
    """Entropy terms of a command (5.15) or of the machine (Def. 5.3.14), in bits."""

    equivocation: float  # H(T|X) or H(C|X)
    mean: float  # <H(t|X)> or <H(c|X)>
    environment: float  # H(X)

    @property
    def total(self) -> float:
        return self.equivocation + self.mean + self.environment


@frozen
class Optimum:
    """Everything :func:`optimum` computes for one machine (and scenario)."""

    machine: str
    file: str
    scenario: str | None
    state_probabilities: Mapping[str | None, float]
    events: tuple[EventOptimum, ...]
    subsets: tuple[SubsetOptimum, ...]
    commands: tuple[CommandOptimum, ...]
    command_entropy: Mapping[str, tuple[EntropyTerms, EntropyTerms]]
    machine_entropy: tuple[EntropyTerms, EntropyTerms]
    converged: bool = True
    notes: tuple[str, ...] = field(default=())
    #: unconditional entropies (:mod:`hgdl.analysis.unconditional`): events, productions, tasks
    unconditional_entropy: Mapping[str, Any] = field(default_factory=dict)

    def event(self, name: str, state: str | None = None) -> EventOptimum:
        """The optimum of event ``name`` in state ``state`` (label)."""
        for e in self.events:
            if e.event == name and e.state == state:
                return e
        raise KeyError((name, state))

    def subset(self, command: str, premise: str, state: str | None = None) -> SubsetOptimum:
        for s in self.subsets:
            if (s.command, s.premise, s.state) == (command, premise, state):
                return s
        raise KeyError((command, premise, state))

    def command(self, name: str, state: str | None = None) -> CommandOptimum:
        for c in self.commands:
            if c.command == name and c.state == state:
                return c
        raise KeyError((name, state))

    def to_json(self) -> dict[str, object]:
        """All of it as plain JSON data."""
        from dataclasses import asdict

        def terms(pair: tuple[EntropyTerms, EntropyTerms]) -> dict[str, object]:
            return {
                which: {
                    "equivocation": t.equivocation,
                    "mean": t.mean,
                    "environment": t.environment,
                    "total": t.total,
                }
                for which, t in zip(("initial", "optimal"), pair, strict=True)
            }

        def clean(d: dict[str, object]) -> dict[str, object]:
            d.pop("key", None)
            return d

        return {
            "machine": self.machine,
            "file": name_text(self.file),
            "scenario": self.scenario,
            "state_probabilities": [
                {"state": k, "probability": v} for k, v in self.state_probabilities.items()
            ],
            "events": [clean(asdict(e)) for e in self.events],
            "subsets": [clean(asdict(s)) for s in self.subsets],
            "commands": [clean(asdict(c)) for c in self.commands],
            "command_entropy": {k: terms(v) for k, v in self.command_entropy.items()},
            "machine_entropy": terms(self.machine_entropy),
            "unconditional_entropy": dict(self.unconditional_entropy),
            "converged": self.converged,
            "notes": list(self.notes),
        }
