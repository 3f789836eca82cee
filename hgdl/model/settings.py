"""The effective settings of a machine under a scenario, computed once.

A scenario (``scenario NAME { ... }``) overrides some of the machine's settings; an event's or a
production subset's own ``learning`` block overrides the learning settings on top of whichever
apply (the more specific setting wins, field by field).  :func:`effective_settings` resolves all
of it in one place, and everything that needs a setting reads it from the :class:`Settings`
record: compilation (:func:`hgdl.runtime.program.compile_machine`), the optimum
(:func:`hgdl.analysis.optimum.optimum`), the occupancy of the states
(:func:`hgdl.model.states.occupancy`) and the Monte Carlo estimation of reliabilities
(:func:`hgdl.analysis.estimation.estimate_reliabilities`, through :meth:`Settings.held`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from hgdl.model.machine import (
    Environment,
    Learning,
    MachineModel,
    Outcomes,
    Scenario,
    effective_learning,
    resolve_scenario,
)
from hgdl.records import frozen

__all__ = ["Settings", "effective_settings"]


@frozen
class Settings:
    """What is in force for one machine under one scenario (or none).

    Attributes:
        scenario: the scenario applied, or None.
        environment: the environment in effect: the scenario's initial values, schedule, Markov
            chains and ``observed`` over the machine's.
        outcomes: ``implementation`` or ``table`` (which algorithms draw from their tables).
        runs / iterations / seed: the simulation's sample functions, task runs per sample
            function and base seed.
        learning: the machine-level learning settings (the scenario's, when it has some).
        event_learning: the learning settings of each event's automata, in the order of
            ``MachineModel.events`` (``learning`` with the event's own block on top).
        subset_learning: the learning settings of each production subset's automata, by
            (command, premise) (``learning`` with the subset's own block on top; change
            detection only from its own block).
    """

    scenario: Scenario | None
    environment: Environment
    outcomes: Outcomes
    runs: int
    iterations: int
    seed: int
    learning: Learning
    event_learning: tuple[Learning, ...]
    subset_learning: Mapping[tuple[str, str], Learning]

    def held(self, initial: Mapping[str, str], seed: int) -> Settings:
        """These settings with the true state held at ``initial`` and observed, and ``seed``.

        The environment is built anew from its variables alone, so every kind of dynamics
        (schedule, chains, and any kind added to :class:`Environment` later) is off at its
        default rather than switched off by name.
        """
        variables = tuple(
            dataclasses.replace(v, initial=initial[v.name]) for v in self.environment.variables
        )
        return dataclasses.replace(
            self, environment=Environment(variables=variables, observed=True), seed=seed
        )


def effective_settings(
    machine: MachineModel, scenario: str | Scenario | None = None
) -> Settings:
    """The settings of ``machine`` under ``scenario`` (a name, a Scenario, or None).

    Raises:
        HgdlUsageError: an unknown scenario name (with did-you-mean).
    """
    scen = resolve_scenario(machine, scenario)
    env = machine.environment
    sim = machine.simulation
    learning = machine.learning
    outcomes = machine.outcomes
    runs, iterations, seed = sim.runs, sim.iterations, sim.seed
    if scen is not None:
        variables = env.variables
        if scen.initial:
            variables = tuple(
                dataclasses.replace(v, initial=scen.initial.get(v.name, v.initial))
                for v in variables
            )
        env = dataclasses.replace(
            env,
            variables=variables,
            schedule=env.schedule if scen.schedule is None else scen.schedule,
            chains=env.chains if scen.chains is None else scen.chains,
            observed=env.observed if scen.observed is None else scen.observed,
            estimates=env.estimates if scen.estimates is None
            else tuple({**dict(env.estimates), **dict(scen.estimates)}.items()),
        )
        if scen.learning is not None:
            learning = scen.learning
        if scen.outcomes:
            outcomes = scen.outcomes
        if scen.runs:
            runs = scen.runs
        if scen.iterations:
            iterations = scen.iterations
        if scen.seed is not None:
            seed = scen.seed
    return Settings(
        scenario=scen,
        environment=env,
        outcomes=outcomes,
        runs=runs,
        iterations=iterations,
        seed=seed,
        learning=learning,
        event_learning=tuple(
            effective_learning(learning, e.learning_overrides) for e in machine.events
        ),
        # change detection of the machine's or scenario's learning watches the events'
        # automata; a subset's automata are watched only where its own block says ``detect``
        subset_learning={
            key: effective_learning(dataclasses.replace(learning, detector=None),
                                    machine.subset_learning_overrides.get(key, {}))
            for key in machine.subsets()
        },
    )
