"""Binding stage: syntax -> the frozen :class:`~hgdl.model.machine.MachineModel`, checking
everything.

:func:`bind` resolves names, converts values to SI, normalizes costs (Appendix A), fills the
default probabilities (Jaynes' principle: equal within a production subset and within an event's
algorithms), resolves implementation import paths and runs every check of
:mod:`hgdl.model.checks`, through one binder per part of the language (:mod:`hgdl.model.binders`:
setting blocks, environment, implementations, events, grammars, scenarios).  It reports *all*
problems at once in one :class:`~hgdl.errors.HgdlSemanticError`; it never returns a partial model.

Decisions the language makes (see ``docs/language.md``):

* a command's start symbol is the premise of its first production unless ``start X`` says so;
* nonterminals are local to their command; production ids run 0, 1, 2, ... over the whole file;
* where some probabilities of an automaton are given, the others share the remainder equally;
* an algorithm without ``cost`` has raw cost 0; a cost not normalized must lie in [0, 1] and have
  no unit; the raw costs of one normalization group must share one unit;
* an implementation receives exactly the keyword arguments written after its path
  (``implementation m:f(kp, kv, noise = 5 mm)``; a bare name passes the algorithm's parameter).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from hgdl.errors import HgdlSemanticError
from hgdl.language import syntax as sx
from hgdl.language.build import parse_document
from hgdl.language.collector import paused
from hgdl.model import checks as ck
from hgdl.model import machine as m
from hgdl.model.bind_observation import bind_subset_estimates
from hgdl.model.binders.blocks import SCHEME_KEYS, SettingsBinder
from hgdl.model.binders.commands import CommandProcessBinder
from hgdl.model.binders.environment import EnvironmentBinder
from hgdl.model.binders.events import EventBinder
from hgdl.model.binders.grammar import GrammarBinder
from hgdl.model.binders.implementations import ImplementationBinder, Implementations
from hgdl.model.binders.scenarios import ScenarioBinder
from hgdl.model.cost import warn_if_beyond
from hgdl.model.detector_checks import check_subset_detectors
from hgdl.model.scheme_checks import check_constant_steps, every_scenario
from hgdl.model.source import MAX_FILE_BYTES, read_source

if TYPE_CHECKING:
    from pathlib import Path

__all__ = [
    "MAX_FILE_BYTES",
    "SCHEME_KEYS",
    "Implementations",
    "bind",
    "bind_file",
    "bind_text",
    "read_source",
    # former names
    "analyze",
    "analyze_file",
    "analyze_text",
]


def bind_text(text: str, filename: str = "<string>",
              implementations: Implementations | None = None,
              read_sources: bool = False, imports: bool = True) -> m.MachineModel:
    """Parse a description given as a string and bind it (:func:`bind`)."""
    with paused():
        return bind(parse_document(text, filename), implementations, source=text,
                    read_sources=read_sources, imports=imports)


def bind_file(
    path: str | Path, implementations: Implementations | None = None
) -> m.MachineModel:
    """Read (:func:`hgdl.model.source.read_source`), parse and bind a ``.hgd`` file."""
    return bind_text(read_source(path), str(path), implementations)


def bind(document: sx.Document, implementations: Implementations | None = None,
         source: str | None = None, read_sources: bool = False,
         imports: bool = True) -> m.MachineModel:
    """Check a document and build its machine.

    Args:
        document: from :func:`hgdl.language.build.build`.
        implementations: ``"event.algorithm"`` -> callable, ``"world"`` -> world-model class;
            used instead of (or to override) the import paths of the file.
        source: the file's text, to quote expressions in messages (optional).
        read_sources: read the signatures of the file's import paths from their source where
            that settles them, importing only the rest (``hgdl check``; the model's callables
            are then imported on first call: :class:`hgdl.model.bind_static.Deferred`).
        imports: False: raise :class:`hgdl.model.bind_static.ImportNeeded` instead of importing
            a path (``hgdl check`` then checks the file again in a child process).

    Raises:
        HgdlSemanticError: with every problem found, sorted by position.
    """
    with paused():
        return _bind(document, dict(implementations or {}), source, read_sources, imports)


def _bind(doc: sx.Document, impls: dict[str, Callable[..., Any]],
          source: str | None, read_sources: bool = False,
          imports: bool = True) -> m.MachineModel:
    """The binders, in order: settings, environment, events, grammars, scenarios, world."""
    d = ck.Diagnostics()
    settings = SettingsBinder(d, source)
    environment = EnvironmentBinder(d, source)
    implementations = ImplementationBinder(d, source, impls, read_sources, imports)
    items = doc.items
    top = "the machine"
    outcomes_item = ck.check_single(items, sx.Outcomes, "outcomes", top, d)
    outcomes = settings.outcomes(outcomes_item) or "implementation"
    world_item = ck.check_single(items, sx.ImportRef, "world", top, d)
    env_item = ck.check_single(items, sx.Environment, "environment", top, d)
    learning_item = ck.check_single(items, sx.Learning, "learning", top, d)
    sim_item = ck.check_single(items, sx.Simulation, "simulation", top, d)

    simulation = settings.simulation(sim_item, m.Simulation())
    environment_model = environment.environment(env_item, simulation.iterations)
    environment.domains = {v.name: v.values for v in environment_model.variables}
    environment_model = environment.estimation(env_item, environment_model,
                                               implementations.monitor)
    learning = settings.learning(learning_item, m.Learning(), top)

    events_syntax = [i for i in items if isinstance(i, sx.Event)]
    ck.check_unique((e.name for e in events_syntax), "event", d)
    event_names = [e.name.text for e in events_syntax]
    event_binder = EventBinder(d, source, event_names, settings, environment, implementations)
    groups = event_binder.normalize_groups([i for i in items if isinstance(i, sx.Normalize)])
    events = event_binder.events(events_syntax, groups)

    grammar = GrammarBinder(d, source, event_names, settings, doc.header.name.span)
    commands, productions, steps, length = grammar.commands(
        [i for i in items if isinstance(i, sx.Command)])
    process_item = ck.check_single(items, sx.CommandProcess, "commands", top, d)
    process = CommandProcessBinder(d, source, commands, environment.domains,
                                   world_item is not None or "world" in impls
                                   ).process(process_item)
    scenarios = ScenarioBinder(d, source, settings, environment).scenarios(
        [i for i in items if isinstance(i, sx.Scenario)], learning, simulation)
    subset_estimates = bind_subset_estimates(
        [i for i in items if isinstance(i, sx.Command)], productions, events, d)
    world = implementations.world(world_item)
    implementations.check_used(events)
    if d:
        raise HgdlSemanticError(diagnostics=d.sorted())
    machine = m.MachineModel(
        name=doc.header.name.text,
        description=doc.header.description,
        file=doc.file,
        environment=environment_model,
        events=tuple(events),
        commands=tuple(commands),
        productions=tuple(productions),
        learning=learning,
        simulation=simulation,
        scenarios=tuple(scenarios),
        world=world,
        max_task_length=length,
        max_derivation_steps=steps,
        outcomes=outcomes,  # type: ignore[arg-type]
        subset_learning_overrides=grammar.subset_learning,
        subset_estimates=subset_estimates,
        command_process=process,
    )
    ck.warn_unused(machine, {}, d)
    regimes = every_scenario(machine)  # the settings under each scenario, computed once
    check_constant_steps(doc, machine, d, regimes)
    check_subset_detectors(doc, d, regimes)
    if d:
        raise HgdlSemanticError(diagnostics=d.sorted())
    beyond = warn_if_beyond(machine)
    if beyond is not None:
        d.warning(beyond, sim_item.span if sim_item is not None else doc.header.name.span)
    return dataclasses.replace(machine, warnings=d.warnings)


#: The binding stage's former names ("analyze" now names the ``hgdl analyze`` command alone).
analyze = bind
analyze_file = bind_file
analyze_text = bind_text
