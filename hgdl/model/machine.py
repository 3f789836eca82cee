"""The frozen semantic model of a machine: what ``analyze`` produces and ``compile`` consumes.

Everything here is immutable (frozen dataclasses and tuples), so one model can be compiled and
simulated many times; learning state lives in arrays owned by the runtime.  Names follow the
thesis (Lima 1994): a :class:`MachineModel` is one Hierarchical Goal-Directed Intelligent
Machine, its :class:`Command` objects each have a stochastic regular grammar of
:class:`Production` objects, whose consequents are strings of :class:`PrimitiveEvent` objects,
each translated by one of its alternative :class:`Algorithm` objects.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping
from dataclasses import field
from typing import TYPE_CHECKING, Any, Literal, Protocol

from hgdl.errors import HgdlUsageError, Span
from hgdl.model.observation import Estimator
from hgdl.records import frozen
from hgdl.theory.change_detection import Detector

if TYPE_CHECKING:
    import numpy as np

    from hgdl.model.commands import CommandProcess

Reinforcement = Literal["indirect", "direct"]
OnFailure = Literal["continue", "abort"]
Outcomes = Literal["implementation", "table"]

#: A state of the variables an automaton sees: one value per variable, in the order of
#: ``PrimitiveEvent.sees`` (or ``Subset.sees``).  The empty tuple when it sees none.
StateKey = tuple[str, ...]


class Specification(Protocol):
    """An event's success test, compiled from the file's boolean expression.

    ``evaluate`` takes each declared output as an array (one entry per run, SI units) and returns a
    boolean array of the same shape: True where the specification is met.  NaN outputs fail.
    """

    source: str

    def evaluate(self, outputs: Mapping[str, np.ndarray]) -> np.ndarray: ...


@frozen
class StateVariable:
    """A factored environment state variable, e.g. ``lights in {on, off} = on``."""

    name: str
    values: tuple[str, ...]
    initial: str
    span: Span | None = None


@frozen
class Switch:
    """At the start of task run ``iteration`` (0-based), the true ``variable`` becomes ``value``."""

    iteration: int
    variable: str
    value: str
    span: Span | None = None


@frozen
class MarkovChain:
    """Between task runs the true ``variable`` moves by ``matrix[i][j]`` = Pr{value j | value i}."""

    variable: str
    matrix: tuple[tuple[float, ...], ...]
    span: Span | None = None


@frozen
class Environment:
    """The environment (Def. 3.1.2): state variables and how the true state evolves.

    ``observed`` says whether the machine sees the true state (state feedback); if not, the machine
    keeps believing the initial state (as in both case studies).  ``estimators`` are the sensors
    and monitors declared (:mod:`hgdl.model.observation`); ``estimates`` the (variable, estimator)
    pairs of ``estimate VARIABLE by NAME``: those variables are seen through the estimator.
    """

    variables: tuple[StateVariable, ...] = ()
    schedule: tuple[Switch, ...] = ()
    chains: tuple[MarkovChain, ...] = ()
    observed: bool = False
    estimators: tuple[Estimator, ...] = ()
    estimates: tuple[tuple[str, str], ...] = ()

    def estimator(self, name: str) -> Estimator:
        for e in self.estimators:
            if e.name == name:
                return e
        raise KeyError(name)

    def variable(self, name: str) -> StateVariable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    @property
    def initial(self) -> dict[str, str]:
        return {v.name: v.initial for v in self.variables}


@frozen
class Output:
    """An output an algorithm reports for its event; ``unit`` is the declared unit text or None."""

    name: str
    unit: str | None = None
    span: Span | None = None


@frozen
class Implementation:
    """A Python callable that runs an algorithm (see :mod:`hgdl.protocol`).

    ``function`` is the resolved callable; ``batched`` is True when it takes a whole
    :class:`~hgdl.protocol.Batch` in one call; ``parameters`` are the keyword
    parameters from the file (in SI units).
    """

    path: str
    function: Callable[..., Any]
    batched: bool
    parameters: Mapping[str, float]
    span: Span | None = None


@frozen
class WorldModel:
    """The world model class (thesis's global variables), built once per sample function."""

    path: str
    factory: Callable[..., Any]
    parameters: Mapping[str, float]
    span: Span | None = None


@frozen
class Algorithm:
    """A primitive algorithm a^k_j of one event.

    ``cost`` is the normalized cost C in [0, 1] (Appendix A normalization already applied);
    ``raw_cost`` the value before normalization.  ``reliability`` maps a state of the event's seen
    variables to the true reliability (table-driven outcomes), or is None.  ``prior`` and
    ``confidence`` are the initial estimate R^(0) and its weight W of eq. (6.10); they take effect
    only when the learning settings say ``priors`` (otherwise W = 0).  ``probability`` is the
    initial choice probability p(0) (default equal, Jaynes).
    """

    name: str
    cost: float
    raw_cost: float
    probability: float
    description: str = ""
    parameters: Mapping[str, float] = field(default_factory=dict)
    reliability: Mapping[StateKey, float] | None = None
    implementation: Implementation | None = None
    prior: float | None = None
    confidence: float = 0.0
    span: Span | None = None


@frozen
class SchemeChoice:
    """The learning scheme of a stage's automata: a registered name (:mod:`hgdl.schemes`) and
    its parameters as written (``scheme pursuit { lambda 0.05 }``), checked against the scheme's
    declaration."""

    name: str = "thesis"
    parameters: tuple[tuple[str, float], ...] = ()


@frozen
class Learning:
    """Learning settings (per machine, overridable per scenario).

    ``forgetting_reliability`` is lambda for reliability estimates (7.1), ``forgetting_algorithm``
    for algorithm probabilities and ``forgetting_production`` for production probabilities (the
    same operator applied to delta); 1 means none.  ``acceleration`` turns on Fu's acceleration
    (6.2.1); ``priors`` makes the algorithms' initial estimates take effect (6.10).
    ``empty_reliability`` is R of a production with no events (thesis 0.5).
    ``bottom_scheme`` / ``top_scheme`` are the schemes of the algorithms' automata and of the
    productions' automata (``scheme NAME`` sets both).
    """

    reinforcement: Reinforcement = "indirect"
    forgetting_reliability: float = 1.0
    forgetting_algorithm: float = 1.0
    forgetting_production: float = 1.0
    acceleration: bool = False
    priors: bool = False
    empty_reliability: float = 0.5
    bottom_scheme: SchemeChoice = SchemeChoice()
    top_scheme: SchemeChoice = SchemeChoice()
    #: change detection on each automaton's success stream (docs/state.md), or None
    detector: Detector | None = None


@frozen
class PrimitiveEvent:
    """A primitive event e_k: a sub-problem with a specification and alternative algorithms.

    ``sees`` are the state variables this event's automata are indexed by (thesis 5.5); one
    bottom-stage learning automaton exists per value combination.  ``learning_overrides`` are
    the settings of the event's own ``learning`` block, applied on top of the machine's (or a
    scenario's): :func:`hgdl.model.settings.effective_settings` gives the result.
    """

    name: str
    algorithms: tuple[Algorithm, ...]
    title: str = ""
    description: str = ""
    outputs: tuple[Output, ...] = ()
    specification: Specification | None = None
    sees: tuple[str, ...] = ()
    on_failure: OnFailure = "continue"
    span: Span | None = None
    #: Only the settings the event's own ``learning`` block sets (Learning field -> value), so
    #: that a scenario's learning settings can be applied first and these on top.
    learning_overrides: Mapping[str, Any] = field(default_factory=dict)
    #: the event's own ``estimate VARIABLE by NAME`` declarations: variable -> estimator
    estimates: Mapping[str, str] = field(default_factory=dict)

    def algorithm(self, name: str) -> Algorithm:
        for a in self.algorithms:
            if a.name == name:
                return a
        raise KeyError(name)


@frozen
class Production:
    """A production ``premise -> events next`` of a stochastic regular grammar (Def. 3.2.1).

    ``id`` is 0, 1, 2, ... in file order over the whole machine; ``next`` is the nonterminal at the
    end of the consequent, or None.
    """

    id: int
    command: str
    premise: str
    events: tuple[str, ...]
    next: str | None
    probability: float
    span: Span | None = None


@frozen
class Command:
    """A command c_i with its grammar's start symbol and its productions' ids."""

    name: str
    start: str
    productions: tuple[int, ...]
    span: Span | None = None


@frozen
class Simulation:
    """Simulation defaults: sample functions, task runs per sample function, seed."""

    runs: int = 50
    iterations: int = 500
    seed: int = 0


@frozen
class Scenario:
    """A named variant of the machine's setting: overrides of simulation, learning, environment.

    ``None`` fields keep the machine's value.  ``schedule`` replaces the environment's schedule
    when not None.
    """

    name: str
    runs: int | None = None
    iterations: int | None = None
    seed: int | None = None
    learning: Learning | None = None
    schedule: tuple[Switch, ...] | None = None
    chains: tuple[MarkovChain, ...] | None = None
    observed: bool | None = None
    #: ``estimate VARIABLE by NAME`` of the scenario's environment, over the machine's
    estimates: tuple[tuple[str, str], ...] | None = None
    initial: Mapping[str, str] | None = None
    outcomes: Outcomes | None = None
    span: Span | None = None


@frozen
class MachineModel:
    """One HGDIM, checked and frozen.

    ``productions`` are indexed by id.  ``max_task_length`` bounds the number of events in a task
    (finite for a non-recursive grammar; the declared bound otherwise).  ``outcomes`` says whether
    algorithms that have both an implementation and a reliability table run the implementation
    (the default) or draw from the table.  ``subset_learning_overrides`` are the settings of
    single production subsets' own ``learning PREMISE { ... }`` blocks, keyed by (command,
    premise), applied on top of the machine's (or a scenario's).
    """

    name: str
    description: str
    file: str
    environment: Environment
    events: tuple[PrimitiveEvent, ...]
    commands: tuple[Command, ...]
    productions: tuple[Production, ...]
    learning: Learning = field(default_factory=Learning)
    simulation: Simulation = field(default_factory=Simulation)
    scenarios: tuple[Scenario, ...] = ()
    world: WorldModel | None = None
    max_task_length: int = 64
    max_derivation_steps: int = 64
    outcomes: Outcomes = "implementation"
    #: Only the settings each subset's ``learning PREMISE { ... }`` block sets, by (command,
    #: premise), to apply on top of the machine's or a scenario's learning settings.
    subset_learning_overrides: Mapping[tuple[str, str], Mapping[str, Any]] = field(
        default_factory=dict)
    #: ``estimate PREMISE VARIABLE from EVENT``: (command, premise) -> {variable: event}
    subset_estimates: Mapping[tuple[str, str], Mapping[str, str]] = field(default_factory=dict)
    #: Warnings of the analysis (legal but probably mistaken; see ``checks.warn_unused``).
    warnings: tuple[Any, ...] = ()
    #: How commands are issued (``commands { ... }``, :mod:`hgdl.model.commands`); None: the
    #: first command at every task run.
    command_process: CommandProcess | None = None

    @functools.cached_property
    def event_index(self) -> dict[str, int]:
        """The index of each event by name (in ``events``)."""
        return {e.name: i for i, e in enumerate(self.events)}

    def event(self, name: str) -> PrimitiveEvent:
        return self.events[self.event_index[name]]

    def command(self, name: str) -> Command:
        for c in self.commands:
            if c.name == name:
                return c
        raise KeyError(name)

    def scenario(self, name: str) -> Scenario:
        for s in self.scenarios:
            if s.name == name:
                return s
        raise KeyError(name)

    def subsets(self) -> dict[tuple[str, str], tuple[int, ...]]:
        """Production subsets (conflict sets R_k): (command, premise) -> production ids, file order.

        Nonterminals are local to their command's grammar.
        """
        out: dict[tuple[str, str], list[int]] = {}
        for p in self.productions:
            out.setdefault((p.command, p.premise), []).append(p.id)
        return {k: tuple(v) for k, v in out.items()}


def draws_from_table(algorithm: Algorithm, outcomes: str) -> bool:
    """Whether ``algorithm`` draws its outcomes from its reliability table: it has no
    implementation, or the machine (or scenario) says ``outcomes table`` and it has a table."""
    return algorithm.implementation is None or (
        outcomes == "table" and algorithm.reliability is not None
    )


def resolve_scenario(machine: MachineModel, scenario: str | Scenario | None) -> Scenario | None:
    """The named scenario (a Scenario passes through, None means none), for every command and
    the library alike; an unknown name is a usage error naming the choices, with did-you-mean."""
    if scenario is None or isinstance(scenario, Scenario):
        return scenario
    try:
        return machine.scenario(scenario)
    except KeyError:
        import difflib

        names = [s.name for s in machine.scenarios]
        close = difflib.get_close_matches(scenario, names, n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        choices = ", ".join(names) or "none"
        raise HgdlUsageError(
            f"unknown scenario '{scenario}' (this machine has: {choices}){hint}"
        ) from None


def effective_learning(base: Learning, overrides: Mapping[str, Any]) -> Learning:
    """``base`` (the machine's settings, or a scenario's) with an event's or a subset's own
    settings on top: the more specific setting wins, field by field."""
    return dataclasses.replace(base, **overrides) if overrides else base


#: The frozen model's former name, kept for code that imports it (``hgdl.Machine`` is the
#: compiled facade, :class:`hgdl.machine.Machine`).
Machine = MachineModel
