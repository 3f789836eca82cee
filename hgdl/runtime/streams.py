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

A lockstep group holds its runs' choice streams as :class:`ChoiceStreams` (numpy's PCG64 run in
the compiled kernel's C until a numpy generator is asked for) and their plant generators as
:class:`PlantStreams` (made when first read): numpy's generators, and ``numpy.random`` itself,
only where something draws through them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import overload

import numpy as np

__all__ = ["ChoiceStreams", "PlantStreams", "as_sequence", "choice_generator",
           "choice_generators", "overflow_generator", "plant_generator", "plant_generators",
           "sensor_generator", "taken"]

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


def _seedable(seed: int, runs: np.ndarray) -> bool:
    """Whether :func:`_words` computes the seed sequences of ``seed`` and ``runs`` (a
    non-negative integer seed, run indices of 32 bits)."""
    return isinstance(seed, int | np.integer) and seed >= 0 and (
        not len(runs) or bool(runs.min() >= 0 and runs.max() < 2**32))


def _generators(seed: int, runs: np.ndarray, stream: int) -> list[np.random.Generator]:
    """The generators of ``stream`` (0: choices, 1: plant) of every run of ``runs``."""
    from hgdl.runtime.seeded import Seeded

    runs = np.asarray(runs, dtype=np.int64)
    if not _seedable(seed, runs):
        one = (choice_generator, plant_generator)[stream]
        return [one(seed, int(r)) for r in runs]
    words = _words(int(seed), runs, stream)
    return [np.random.Generator(np.random.PCG64(Seeded(int(seed), (int(r), stream), w)))
            for r, w in zip(runs.tolist(), words, strict=True)]


class PlantStreams(Sequence["np.random.Generator"]):
    """:func:`plant_generators` of a group's runs, made when one is first read (all of them
    then): a world model that never draws (a table-driven scenario's, which only feeds the
    triggers) costs none, nor the import of ``numpy.random``."""

    def __init__(self, seed: int, runs: np.ndarray) -> None:
        self.seed, self.runs = seed, np.asarray(runs, dtype=np.int64)
        self._made: list[np.random.Generator] | None = None

    @property
    def made(self) -> list[np.random.Generator]:
        """The generators, made now if not yet."""
        if self._made is None:
            self._made = _generators(self.seed, self.runs, 1)
        return self._made

    def __len__(self) -> int:
        return len(self.runs)

    @overload
    def __getitem__(self, index: int) -> np.random.Generator: ...
    @overload
    def __getitem__(self, index: slice) -> list[np.random.Generator]: ...
    def __getitem__(self, index: int | slice) -> np.random.Generator | list[np.random.Generator]:
        return self.made[index]

    def __iter__(self) -> Iterator[np.random.Generator]:
        return iter(self.made)


def as_sequence(rngs: Sequence[np.random.Generator]) -> Sequence[np.random.Generator]:
    """The runs' plant generators as the runtime holds them: a :class:`PlantStreams` as it is
    (its generators made when first read), any other sequence copied to a tuple (the caller's
    list may change after)."""
    return rngs if isinstance(rngs, PlantStreams) else tuple(rngs)


def taken(rngs: Sequence[np.random.Generator], runs: np.ndarray) -> tuple[np.random.Generator, ...]:
    """The generators of ``rngs`` (:func:`as_sequence`) of the local runs ``runs``, made now if
    not yet (an implementations' batch)."""
    made = rngs.made if isinstance(rngs, PlantStreams) else rngs
    return tuple(made[r] for r in runs)


class ChoiceStreams:
    """The choice streams of a group's runs (:func:`choice_generator` of each), drawn in C
    until a numpy generator of them is asked for.

    The compiled kernel (:mod:`hgdl.runtime.kernel`) runs numpy's PCG64 on its own copy of
    each run's state (:meth:`states`), with numpy's bits; :meth:`numpy_generators` makes the numpy
    generators from where those states are, and from then on the kernel draws through them,
    so a run's numbers are the same whoever draws them.  A simulation that only ever draws in
    C never imports ``numpy.random``.
    """

    def __init__(self, seed: int, runs: np.ndarray) -> None:
        self.seed, self.runs = seed, np.asarray(runs, dtype=np.int64)
        self._generators: list[np.random.Generator] | None = None
        #: each run's PCG64 state in C: (runs, 4) uint64, the state's high and low words, the
        #: increment's (None: not seeded, or the numpy generators hold the streams)
        self._states: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.runs)

    def states(self, seeder: Callable[[int, int, int], None]) -> np.ndarray | None:
        """Each run's PCG64 state for the C to draw from and advance in place, seeded on first
        use by ``seeder(n, words, states)`` (the kernel's ``hlsa_pcg64_seed``: the state
        numpy's PCG64 starts from, given the seed sequence's four uint64 words); None once the
        numpy generators hold the streams, or for a seed that :func:`_words` does not compute."""
        if self._states is not None:  # (given up when the numpy generators are made)
            return self._states
        if self._generators is not None or not _seedable(self.seed, self.runs):
            return None
        words = np.ascontiguousarray(_words(int(self.seed), self.runs, 0))
        states = np.empty((len(self.runs), 4), dtype=np.uint64)
        seeder(len(self.runs), words.ctypes.data, states.ctypes.data)
        self._states = states
        return states

    def numpy_generators(self) -> list[np.random.Generator]:
        """Each run's numpy generator, made now if not yet: hands the streams over to them,
        from the seed sequence, at the state the C drew its stream to (the C states are given
        up: from then on the kernel draws through these generators, :meth:`states` is None)."""
        if self._generators is None:
            made = _generators(self.seed, self.runs, 0)
            if self._states is not None:
                for g, (high, low, inc_high, inc_low) in zip(made, self._states.tolist(),
                                                             strict=True):
                    g.bit_generator.state = {
                        "bit_generator": "PCG64",
                        "state": {"state": high << 64 | low, "inc": inc_high << 64 | inc_low},
                        "has_uint32": 0, "uinteger": 0}
                self._states = None
            self._generators = made
        return self._generators
