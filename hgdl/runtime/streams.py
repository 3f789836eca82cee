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

from typing import Any

import numpy as np
from numpy.random.bit_generator import ISpawnableSeedSequence

__all__ = ["choice_generator", "choice_generators", "overflow_generator", "plant_generator",
           "plant_generators", "sensor_generator"]

# numpy's SeedSequence hash (numpy/random/bit_generator.pyx, after M. E. O'Neill's seed_seq)
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_MULT_L, _MIX_MULT_R, _XSHIFT, _POOL = 0xCA01F9DD, 0x4973F715, 16, 4
_WORDS = 4  # the uint64 words PCG64 reads from its seed sequence (state and increment)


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


def choice_generators(seed: int, runs: np.ndarray) -> list[np.random.Generator]:
    """:func:`choice_generator` of every run of ``runs``: the same generators (states, seed
    sequences, children), their seeds' hashes computed for all runs at once."""
    return _generators(seed, runs, 0)


def plant_generators(seed: int, runs: np.ndarray) -> list[np.random.Generator]:
    """:func:`plant_generator` of every run of ``runs``, as :func:`choice_generators`."""
    return _generators(seed, runs, 1)


class _Seeded(ISpawnableSeedSequence):
    """``SeedSequence(seed, spawn_key=key)`` whose first four uint64 words (what PCG64 reads)
    were computed beforehand: asked for them, it gives them; anything else (other words, its
    pool and entropy, spawning children) is the real SeedSequence's, made when first needed."""

    __slots__ = ("_key", "_real", "_seed", "_words")

    def __init__(self, seed: int, key: tuple[int, int], words: np.ndarray) -> None:
        self._seed, self._key, self._words = seed, key, words
        self._real: np.random.SeedSequence | None = None

    def real(self) -> np.random.SeedSequence:
        """The SeedSequence this stands for."""
        if self._real is None:
            self._real = np.random.SeedSequence(self._seed, spawn_key=self._key)
        return self._real

    def generate_state(self, n_words: int, dtype: Any = np.uint32) -> np.ndarray:
        if n_words == _WORDS and np.dtype(dtype) == np.uint64:
            return self._words.copy()
        return self.real().generate_state(n_words, dtype)

    def spawn(self, n_children: int) -> list[np.random.SeedSequence]:  # type: ignore[override]
        return self.real().spawn(n_children)

    def __reduce_ex__(self, protocol: Any) -> Any:  # pickled and copied as the real one
        return self.real().__reduce_ex__(protocol)

    def __getattr__(self, name: str) -> Any:  # entropy, spawn_key, pool, state, ...
        if name.startswith("_"):  # e.g. ``_real`` before __init__ (copy, pickle): no recursion
            raise AttributeError(name)
        return getattr(self.real(), name)


def _hash_step(value: np.ndarray, constant: int, mult: int) -> tuple[np.ndarray, int]:
    """SeedSequence's hash of ``value`` (uint32 per run) with hash constant ``constant`` and
    multiplier ``mult`` (the pool's hashmix or its output's), and the next hash constant."""
    value = value ^ np.uint32(constant)
    constant = (constant * mult) & 0xFFFFFFFF
    value = value * np.uint32(constant)
    return value ^ (value >> np.uint32(_XSHIFT)), constant


def _mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """SeedSequence's mix of two uint32 words per run."""
    result: np.ndarray = np.uint32(_MIX_MULT_L) * x - np.uint32(_MIX_MULT_R) * y
    return result ^ (result >> np.uint32(_XSHIFT))


def _words(seed: int, runs: np.ndarray, stream: int) -> np.ndarray:
    """The first four uint64 words of ``SeedSequence(seed, spawn_key=(run, stream))`` of every
    run, (runs, 4): its pool mixed from the entropy (the seed's 32-bit words padded with zeros
    to the pool's size, then the key's), then the pool's output hash, as numpy computes them
    (uint32 arithmetic modulo 2^32), for every run at once."""
    seed_words = [seed & 0xFFFFFFFF]  # the seed's 32-bit words, lowest first
    while seed >> 32 * len(seed_words):
        seed_words.append((seed >> 32 * len(seed_words)) & 0xFFFFFFFF)
    seed_words += [0] * (_POOL - len(seed_words))
    n = len(runs)
    entropy = [np.full(n, w, dtype=np.uint32) for w in seed_words]
    entropy += [runs.astype(np.uint32), np.full(n, stream, dtype=np.uint32)]
    constant = _INIT_A
    with np.errstate(over="ignore"):
        mixer = []
        for i in range(_POOL):
            mixed, constant = _hash_step(entropy[i], constant, _MULT_A)
            mixer.append(mixed)
        for source in range(_POOL):
            for target in range(_POOL):
                if source != target:
                    mixed, constant = _hash_step(mixer[source], constant, _MULT_A)
                    mixer[target] = _mix(mixer[target], mixed)
        for source in range(_POOL, len(entropy)):
            for target in range(_POOL):
                mixed, constant = _hash_step(entropy[source], constant, _MULT_A)
                mixer[target] = _mix(mixer[target], mixed)
        out = np.empty((n, 2 * _WORDS), dtype=np.uint32)
        constant = _INIT_B
        for i in range(2 * _WORDS):
            out[:, i], constant = _hash_step(mixer[i % _POOL], constant, _MULT_B)
    return out.astype("<u4").view("<u8").astype(np.uint64)


def _generators(seed: int, runs: np.ndarray, stream: int) -> list[np.random.Generator]:
    runs = np.asarray(runs, dtype=np.int64)
    if not isinstance(seed, int | np.integer) or seed < 0 or (
            len(runs) and not (runs.min() >= 0 and runs.max() < 2**32)):
        one = (choice_generator, plant_generator)[stream]
        return [one(seed, int(r)) for r in runs]
    words = _words(int(seed), runs, stream)
    return [np.random.Generator(np.random.PCG64(_Seeded(int(seed), (int(r), stream), w)))
            for r, w in zip(runs.tolist(), words, strict=True)]
