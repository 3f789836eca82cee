"""The random streams of a simulation: one pair of independent generators per sample function.

Run ``r`` of a simulation with base seed ``s`` draws every choice of the machine (productions,
algorithms, Markov-chain steps, table-driven outcomes) from :func:`choice_generator` and hands
:func:`plant_generator` to its implementations and world model.  Both derive from
``SeedSequence(s, spawn_key=(r, k))``, so a run's numbers depend on the seed and its own index
only - not on how runs are batched or spread over processes - and a plant model drawing more or
fewer numbers never shifts the machine's choices.  The lockstep simulation and the on-line
learner (run 0) use these, and nothing else.

A task run reads a row of uniforms of fixed width from the choice stream; a derivation longer
than that row's head (:data:`hgdl.runtime.uniforms.HEAD` steps or positions, beyond every
example's grammar) draws the rest from :func:`overflow_generator` (:mod:`hgdl.runtime.uniforms`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["choice_generator", "overflow_generator", "plant_generator", "sensor_generator"]


def choice_generator(seed: int, run: int) -> np.random.Generator:
    """The generator of run ``run`` for the machine's choices and table-driven outcomes."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(run, 0))))


def plant_generator(seed: int, run: int) -> np.random.Generator:
    """The generator of run ``run`` handed to implementations and world models."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(run, 1))))


def sensor_generator(seed: int, run: int) -> np.random.Generator:
    """The generator of run ``run`` for its sensors' readings (:mod:`hgdl.runtime.estimation`):
    a stream of its own, so a sensor never shifts the machine's choices or the plant's noise."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(run, 2))))


def overflow_generator(seed: int, run: int) -> np.random.Generator:
    """The generator of run ``run`` for the choices and outcomes of derivation steps and task
    positions past the head of its task runs' rows (:mod:`hgdl.runtime.uniforms`)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(run, 3))))
