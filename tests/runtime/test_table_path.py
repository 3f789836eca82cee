"""The table-driven path's vectorized helpers against the plain numpy they replace."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable

import numpy as np
import pytest

from hgdl.runtime import streams, task_codes
from hgdl.runtime.dynamics import StateDynamics
from hgdl.runtime.task_codes import task_counts


def _unique_counts(codes: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    values, inverse = np.unique(codes, return_inverse=True)
    inverse = inverse.reshape(codes.shape)
    return values, [(inverse == u).sum(axis=1) for u in range(len(values))]


@pytest.mark.parametrize(("shape", "high"), [((60, 100), 8), ((7, 5), 3), ((1, 1), 0),
                                              ((20, 30), 10**9), ((40, 50), 5000)])
@pytest.mark.parametrize("dense", [True, False])
def test_task_counts_are_numpy_unique(shape: tuple[int, int], high: int, dense: bool,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    if not dense:  # the sorting branch
        monkeypatch.setattr(task_codes, "DENSE_CODES", 0)
    codes = np.random.default_rng(high).integers(0, high + 1, size=shape)
    values, counts = task_counts(codes)
    expected_values, expected = _unique_counts(codes)
    np.testing.assert_array_equal(values, expected_values)
    assert counts.shape == (len(expected), shape[0])
    for got, want in zip(counts, expected, strict=True):
        assert got.dtype == want.dtype
        np.testing.assert_array_equal(got, want)


class _Chain:
    def __init__(self, variable: str, matrix: list[list[float]]) -> None:
        self.variable, self.matrix = variable, matrix


class _Program:
    variables = ("s", "t")
    values = (("a", "b", "c"), ("x", "y"))
    schedule = ()
    initial_state = np.array([0, 1])

    def __init__(self) -> None:
        self.chains = [_Chain("s", [[0.2, 0.3, 0.5], [0.0, 1.0, 0.0], [0.1, 0.1, 0.8]]),
                       _Chain("t", [[0.98, 0.02], [0.05, 0.95]])]


def test_chain_steps_are_the_cumulative_rows_comparison() -> None:
    """Each chain's next value is min(#{cumulative probabilities <= u}, K - 1) of the current
    row (the formula this replaces), uniforms at 0, at the rows' cumulative values and next to
    them included."""
    program = _Program()
    dynamics = StateDynamics(program)  # type: ignore[arg-type]
    rng = np.random.default_rng(5)
    runs = 400
    state = dynamics.initial(runs)
    expected = state.copy()
    cdfs = []
    for chain in program.chains:
        cdf = np.cumsum(np.asarray(chain.matrix), axis=1)
        cdf[:, -1] = 1.0
        cdfs.append(cdf)
    edges = np.unique(np.concatenate([c.ravel() for c in cdfs]))
    edges = np.concatenate([edges, np.nextafter(edges, 0.0), [0.0]])
    edges = edges[edges < 1.0]
    for iteration in range(30):
        u = rng.random((runs, 2))
        u[: len(edges), 0] = edges
        u[-len(edges):, 1] = edges
        dynamics.advance(state, iteration, u)
        if iteration > 0:
            for c, cdf in enumerate(cdfs):
                rows = cdf[expected[:, c]]
                expected[:, c] = np.minimum((rows <= u[:, c:c + 1]).sum(axis=1),
                                            cdf.shape[1] - 1)
        np.testing.assert_array_equal(state, expected)
    assert len(np.unique(state[:, 0])) == 3


@pytest.mark.parametrize("seed", [0, 1, 7, 12345, 2**31, 2**32 - 1, 2**32 + 7, 2**64 + 3,
                                  2**130 + 11])
def test_batched_generators_are_numpy_seed_sequences(seed: int) -> None:
    """Each run's generator from the batched seeding has the state, pool and draws of
    ``SeedSequence(seed, spawn_key=(run, k))``'s, for many seeds and runs (the key's word at
    0, 1, 2^31 and 2^32 - 1 included)."""
    runs = np.concatenate([np.arange(40), [999, 2**31, 2**32 - 1, 77777]])
    for batched, one in ((streams.choice_generators, streams.choice_generator),
                         (streams.plant_generators, streams.plant_generator)):
        for run, got in zip(runs.tolist(), batched(seed, runs), strict=True):
            want = one(seed, run)
            assert got.bit_generator.state == want.bit_generator.state, run
            assert (got.bit_generator.seed_seq.pool == want.bit_generator.seed_seq.pool).all()
            np.testing.assert_array_equal(got.random(5), want.random(5))


def test_batched_generators_spawn_and_fall_back_as_numpy() -> None:
    got, want = streams.plant_generators(3, np.arange(4))[2], streams.plant_generator(3, 2)
    seeds = got.bit_generator.seed_seq, want.bit_generator.seed_seq
    assert (seeds[0].entropy, seeds[0].spawn_key) == (seeds[1].entropy, seeds[1].spawn_key)
    np.testing.assert_array_equal(seeds[0].generate_state(3), seeds[1].generate_state(3))
    children = [[g.bit_generator.state for g in x.spawn(3)] for x in (got, want)]
    assert children[0] == children[1]
    # runs past the key's one word: numpy's SeedSequence itself
    far = streams.choice_generators(5, np.array([2**32, 2**40]))
    for run, g in zip((2**32, 2**40), far, strict=True):
        assert g.bit_generator.state == streams.choice_generator(5, run).bit_generator.state


@pytest.mark.parametrize("copier", [lambda g: pickle.loads(pickle.dumps(g)), copy.deepcopy],
                         ids=["pickle", "deepcopy"])
def test_batched_generators_pickle_and_copy_as_numpy(
        copier: Callable[[np.random.Generator], np.random.Generator]) -> None:
    """A batched generator survives pickling and deep copying (no endless recursion through
    its seed sequence), with numpy's own generator's state, seed sequence and next draws."""
    for batched, one in ((streams.choice_generators, streams.choice_generator),
                         (streams.plant_generators, streams.plant_generator)):
        got, want = batched(11, np.arange(3))[1], one(11, 1)
        got.random(3), want.random(3)  # mid-stream, not only fresh
        copied, numpy_copied = copier(got), copier(want)
        assert copied.bit_generator.state == want.bit_generator.state
        assert numpy_copied.bit_generator.state == want.bit_generator.state
        seeds = copied.bit_generator.seed_seq, want.bit_generator.seed_seq
        assert (seeds[0].entropy, seeds[0].spawn_key) == (seeds[1].entropy, seeds[1].spawn_key)
        np.testing.assert_array_equal(seeds[0].pool, seeds[1].pool)
        np.testing.assert_array_equal(copied.random(7), numpy_copied.random(7))
        np.testing.assert_array_equal(got.random(7), want.random(7))
