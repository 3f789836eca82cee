"""The short-axis reductions (hgdl.theory.sums) and plogp give numpy's bits exactly."""

import numpy as np
import pytest

from hgdl.theory.entropy import event_entropy, plogp
from hgdl.theory.sums import prod_last, sum_last


def _awkward(shape, seed):
    """Values of every kind a reduction can meet: mixed magnitudes and signs, both zeros, NaN."""
    rng = np.random.default_rng(seed)
    x = rng.random(shape) * rng.choice([1.0, 1e-12, 1e12, -1.0, 0.5], size=shape)
    x[rng.random(shape) < 0.15] = -0.0
    x[rng.random(shape) < 0.15] = 0.0
    x[rng.random(shape) < 0.02] = np.nan
    return x


def _bits(a):
    return np.ascontiguousarray(a).view(np.uint64)


@pytest.mark.parametrize("n", range(13))
@pytest.mark.parametrize("shape", [(40, 3), (5, 4, 6), (300,)])
def test_sum_and_prod_over_the_last_axis_are_numpys_bit_for_bit(n, shape):
    x = _awkward((*shape, n), n)
    for mine, numpys in ((sum_last, np.sum), (prod_last, np.prod)):
        got, want = mine(x), numpys(x, axis=-1)
        assert got.shape == want.shape
        assert np.array_equal(_bits(got), _bits(want)), (mine.__name__, n, shape)


def test_all_negative_zeros_sum_to_positive_zero_as_in_numpy():
    x = np.full((4, 3), -0.0)
    assert np.array_equal(_bits(sum_last(x)), _bits(np.sum(x, axis=-1)))
    assert not np.signbit(sum_last(x)).any()


def test_plogp_is_the_masked_formula_bit_for_bit():
    p = np.abs(_awkward((500, 7), 3))
    p[::5, 0] = -0.25  # outside [0, 1]: 0 by the same rule as 0
    positive = p > 0.0
    want = np.where(positive, p * np.log2(np.where(positive, p, 1.0)), 0.0)
    assert np.array_equal(_bits(plogp(p)), _bits(want))
    assert plogp(0.0) == 0.0 and plogp(np.array(0.5)) == -0.5


def test_event_entropy_over_the_last_axis_matches_the_other_axes():
    rng = np.random.default_rng(4)
    p = rng.dirichlet(np.ones(3), size=(20, 5))
    r = rng.random((20, 5, 3))
    last = event_entropy(p, r)
    first = event_entropy(np.moveaxis(p, -1, 0), np.moveaxis(r, -1, 0), axis=0)
    assert np.array_equal(_bits(last), _bits(first))
