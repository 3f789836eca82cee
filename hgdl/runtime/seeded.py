"""A run's seed sequence whose first words were computed for all runs at once
(:func:`hgdl.runtime.streams.choice_generators`): numpy's PCG64 seeded from it is the generator
seeded from ``SeedSequence(seed, spawn_key=key)``.

Its own module: defining it imports ``numpy.random`` (its base class), which a simulation whose
streams run in C (:class:`hgdl.runtime.streams.ChoiceStreams`) never needs.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.random.bit_generator import ISpawnableSeedSequence

__all__ = ["Seeded"]


class Seeded(ISpawnableSeedSequence):
    """``SeedSequence(seed, spawn_key=key)`` whose first uint64 ``words`` (PCG64 reads four)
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
        if n_words == len(self._words) and np.dtype(dtype) == np.uint64:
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
