"""Syntax stage: the description as written, as frozen dataclasses that keep their source spans.

Nothing here is checked yet: names are unresolved, numbers are as written (units not applied),
duplicate items are kept so the analyzer can report them.  :mod:`hgdl.language.build` makes
these from the parse tree; :mod:`hgdl.model.bind` turns them into a machine.
Expression nodes live in :mod:`hgdl.language.expressions`.
"""

from __future__ import annotations

from hgdl.errors import Span
from hgdl.language.expressions import Expr
from hgdl.language.units import UnitRef
from hgdl.records import frozen

__all__ = [
    "Algorithm", "Argument", "Assignment", "Bound", "ChainDecl", "ChainRow", "Command", "Cost",
    "Document", "Environment", "Event", "Header", "ImportRef", "Initial", "Learning", "Name",
    "Normalize", "Number", "Observed", "Outcomes", "Output", "Outputs", "Parameter", "Parameters",
    "Prior", "Probability", "Production", "Reliability", "Scenario", "Schedule", "Sees", "Setting",
    "Simulation", "Spec", "StartSymbol", "SubsetLearning", "Switch", "TableEntry", "Variable",
    "OnFailure", "Item",
]


@frozen
class Name:
    """An identifier as written."""

    text: str
    span: Span


@frozen
class Number:
    """A (possibly negative) number literal as written, with its span."""

    value: float
    text: str
    span: Span


@frozen
class Header:
    """``machine NAME "description"``."""

    name: Name
    description: str
    span: Span


@frozen
class Outcomes:
    """``outcomes table|implementation``."""

    value: Name
    span: Span


@frozen
class Argument:
    """A keyword argument ``name = expr``; ``value`` None passes the parameter ``name``."""

    name: Name
    value: Expr | None
    span: Span


@frozen
class ImportRef:
    """``world PATH(args)`` or ``implementation PATH(args)``: a callable by import path; without
    a path (``implementation (args)``), the callable is given from Python (``implementations=``)."""

    path: str | None
    arguments: tuple[Argument, ...]
    span: Span


# ----------------------------------------------------------------------------- environment
@frozen
class Variable:
    """``NAME in {v1, v2} = initial``."""

    name: Name
    values: tuple[Name, ...]
    initial: Name | None
    span: Span


@frozen
class Assignment:
    """``variable = value``."""

    variable: Name
    value: Name
    span: Span


@frozen
class Switch:
    """``at ITERATION: var = value, ...``."""

    iteration: Number
    assignments: tuple[Assignment, ...]
    span: Span


@frozen
class Schedule:
    """``schedule { at ...: ... }``."""

    switches: tuple[Switch, ...]
    span: Span


@frozen
class ChainRow:
    """``value: [p1, p2, ...]``: one row of a transition matrix."""

    value: Name
    entries: tuple[Number, ...]
    span: Span


@frozen
class ChainDecl:
    """``chain VARIABLE { row, ... }``."""

    variable: Name
    rows: tuple[ChainRow, ...]
    span: Span


@frozen
class Observed:
    """``observed yes|no``."""

    value: Name
    span: Span


@frozen
class Initial:
    """``initial var = value, ...`` (scenarios)."""

    assignments: tuple[Assignment, ...]
    span: Span


@frozen
class Sensor:
    """``sensor NAME of VARIABLE { value: [Pr{reading | value}, ...], ... } [filter [{ rows }]]
    [act by most_probable|belief]``.

    ``filtered`` says whether ``filter`` is written; ``model`` holds the rows of the machine's own
    chain model written after it (None: the variable's declared chain).
    """

    name: Name
    variable: Name
    rows: tuple[ChainRow, ...]
    filtered: bool
    model: tuple[ChainRow, ...] | None
    span: Span
    #: the NAME of ``act by NAME``, None when not written
    act: Name | None = None


@frozen
class Monitor:
    """``monitor NAME of VARIABLE package.module:function(args)``, optionally followed by
    ``classify package.module:function(args)``."""

    name: Name
    variable: Name
    ref: ImportRef
    span: Span
    classify: ImportRef | None = None


@frozen
class Estimate:
    """``estimate VARIABLE by ESTIMATOR`` (environment or event)."""

    variable: Name
    estimator: Name
    span: Span


EnvItem = Variable | Schedule | ChainDecl | Observed | Initial | Sensor | Monitor | Estimate


@frozen
class Environment:
    """``environment { ... }``."""

    items: tuple[EnvItem, ...]
    span: Span


# ----------------------------------------------------------------------------- learning
@frozen
class Setting:
    """One keyword setting: ``key value``.  Forgetting factors have keys ``forgetting.<which>``;
    a scheme setting (``scheme NAME { key value }``) carries its parameters."""

    key: str
    value: Number | Name
    span: Span
    parameters: tuple[Setting, ...] = ()


@frozen
class Learning:
    """``learning { ... }``."""

    settings: tuple[Setting, ...]
    span: Span


@frozen
class Simulation:
    """``simulation { runs N iterations N seed N }``."""

    settings: tuple[Setting, ...]
    span: Span


# ----------------------------------------------------------------------------- events
@frozen
class Sees:
    """``sees var, ...``."""

    variables: tuple[Name, ...]
    span: Span


@frozen
class Output:
    """``name [unit]``."""

    name: Name
    unit: UnitRef | None
    span: Span


@frozen
class Outputs:
    """``outputs { ... }``."""

    outputs: tuple[Output, ...]
    span: Span


@frozen
class Spec:
    """``spec EXPR``; ``source`` is the expression's text."""

    expr: Expr
    source: str
    span: Span


@frozen
class OnFailure:
    """``on failure continue|abort``."""

    value: Name
    span: Span


@frozen
class Parameter:
    """``name = number unit``."""

    name: Name
    value: Number
    unit: UnitRef | None
    span: Span


@frozen
class Parameters:
    """``parameters { ... }``."""

    parameters: tuple[Parameter, ...]
    span: Span


@frozen
class Cost:
    """``cost EXPR`` (raw cost, before any normalization)."""

    expr: Expr
    span: Span


@frozen
class TableEntry:
    """``state: reliability``; ``key`` are the values in the event's ``sees`` order."""

    key: tuple[Name, ...]
    value: Number
    span: Span


@frozen
class Reliability:
    """``reliability R`` (every state; ``entries`` None) or ``reliability { state: R, ... }``."""

    value: Number | None
    entries: tuple[TableEntry, ...] | None
    span: Span


@frozen
class Prior:
    """``prior R0 confidence W``."""

    value: Number
    confidence: Number
    span: Span


@frozen
class Probability:
    """``probability p`` (initial choice probability of an algorithm)."""

    value: Number
    span: Span


AlgorithmItem = Parameters | Cost | Reliability | ImportRef | Prior | Probability


@frozen
class Algorithm:
    """``algorithm NAME "description" { ... }``."""

    name: Name
    description: str
    items: tuple[AlgorithmItem, ...]
    span: Span


EventItem = Sees | Outputs | Spec | OnFailure | Learning | Algorithm | Estimate


@frozen
class Event:
    """``event NAME title "description" { ... }``."""

    name: Name
    title: Name | None
    description: str
    items: tuple[EventItem, ...]
    span: Span


@frozen
class Normalize:
    """``normalize cost over e2, e5``."""

    events: tuple[Name, ...]
    span: Span


# ----------------------------------------------------------------------------- commands
@frozen
class Production:
    """``PREMISE -> sym sym ... [p]``; symbols are unresolved (events or a nonterminal)."""

    premise: Name
    symbols: tuple[Name, ...]
    probability: Number | None
    span: Span


@frozen
class StartSymbol:
    """``start NAME``."""

    name: Name
    span: Span


@frozen
class Bound:
    """``bound N``: at most N productions per derivation (recursive grammars)."""

    value: Number
    span: Span


@frozen
class SubsetLearning:
    """``learning PREMISE { ... }``: overrides for one production subset."""

    premise: Name
    learning: Learning
    span: Span


@frozen
class SubsetEstimate:
    """``estimate PREMISE VARIABLE from EVENT``: the subset's macro-state value of a variable."""

    premise: Name
    variable: Name
    event: Name
    span: Span


CommandItem = Production | StartSymbol | Bound | SubsetLearning | SubsetEstimate


@frozen
class Command:
    """``command NAME "description" { ... }``."""

    name: Name
    description: str
    items: tuple[CommandItem, ...]
    span: Span


@frozen
class Issue:
    """``issue NAME`` (``fixed``) or ``issue { NAME: p, ... } [when var = value, ...]``."""

    fixed: Name | None
    weights: tuple[tuple[Name, Number], ...]
    when: tuple[Assignment, ...]
    span: Span


@frozen
class CommandSwitch:
    """``at ITERATION: COMMAND`` in a command schedule."""

    iteration: Number
    command: Name
    span: Span


@frozen
class CommandSchedule:
    """``schedule { at ...: COMMAND ... }`` inside ``commands``."""

    switches: tuple[CommandSwitch, ...]
    span: Span


@frozen
class Features:
    """``features { name [unit], ... }``: what the world model's ``features()`` returns."""

    features: tuple[Output, ...]
    span: Span


@frozen
class Trigger:
    """``trigger COMMAND when EXPR``; ``source`` is the condition's text."""

    command: Name
    expr: Expr
    source: str
    span: Span


ProcessItem = Issue | CommandSchedule | Features | Trigger


@frozen
class CommandProcess:
    """``commands { ... }``: how the machine's commands are issued."""

    items: tuple[ProcessItem, ...]
    span: Span


ScenarioItem = Simulation | Learning | Environment | Outcomes


@frozen
class Scenario:
    """``scenario NAME "description" { ... }``."""

    name: Name
    description: str
    items: tuple[ScenarioItem, ...]
    span: Span


Item = (
    Outcomes | ImportRef | Environment | Learning | Simulation | Event | Normalize | Command
    | CommandProcess | Scenario
)


@frozen
class Document:
    """A whole ``.hgd`` file: its header and top-level items in file order.

    ``world`` items appear as :class:`ImportRef` among ``items``.
    """

    file: str
    header: Header
    items: tuple[Item, ...]
