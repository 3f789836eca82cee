"""state_index numbers the full states in full_states' mixed-radix order, whatever the shape."""

import numpy as np
import pytest

from hgdl.model.states import full_states, state_index

VALUES = (("x", "y"), ("p", "q", "r"), ("u",), ("m", "n"))


@pytest.mark.parametrize("count", range(len(VALUES) + 1))
@pytest.mark.parametrize("dtype", [np.int64, np.int8])
def test_state_index_is_the_position_in_full_states(count, dtype):
    values = VALUES[:count]
    n = len(full_states(values))
    fulls = np.array(full_states(values), dtype=dtype).reshape(n, count)
    found = state_index(values, fulls)
    assert found.dtype == np.int64 and found.shape == (n,)
    np.testing.assert_array_equal(found, np.arange(n))
    # leading axes are kept: (2, n, V) -> (2, n)
    np.testing.assert_array_equal(state_index(values, np.stack([fulls, fulls[::-1]])),
                                  [np.arange(n), np.arange(n)[::-1]])
    # one state (V,) -> a scalar index
    assert int(state_index(values, fulls[-1])) == n - 1


def test_state_index_returns_a_new_array():
    values = VALUES[:1]
    fulls = np.array(full_states(values), dtype=np.int64)
    found = state_index(values, fulls)
    found[:] = 7  # the caller may keep and change it (lockstep keeps the true state's)
    np.testing.assert_array_equal(fulls[:, 0], [0, 1])
