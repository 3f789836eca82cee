"""Projections of the full states computed with numpy are the enumeration's, state by state."""

import itertools

import numpy as np
import pytest

from hgdl.model.states import (
    SeenStates,
    full_states,
    key_of,
    projected_index,
    seen_states,
    seen_table,
    state_label,
)

VARIABLES = ("a", "b", "c", "d")
VALUES = (("x", "y"), ("p", "q", "r"), ("u",), ("m", "n"))


@pytest.mark.parametrize("seen", [
    s for k in range(5) for c in itertools.combinations(VARIABLES, k)
    for s in itertools.permutations(c)
])
def test_projected_index_numbers_states_in_the_order_they_first_occur(seen):
    order: dict = {}
    expected = []
    for f in full_states(VALUES):
        key = key_of(VARIABLES, VALUES, f, seen)
        expected.append(order.setdefault(key, len(order)))
    np.testing.assert_array_equal(projected_index(VARIABLES, VALUES, seen), expected)
    listed = list(seen_states(VARIABLES, VALUES, seen))
    assert [k for k, _ in listed] == list(order)
    fulls = full_states(VALUES)
    for key, first in listed:  # the first full state in which each state occurs
        assert first == next(i for i, f in enumerate(fulls)
                             if key_of(VARIABLES, VALUES, f, seen) == key)
    keys, labels, firsts = seen_table(VARIABLES, VALUES, seen)  # the same, all at once
    assert keys == [k for k, _ in listed] and firsts.tolist() == [f for _, f in listed]
    assert labels == [state_label(seen, k) for k in keys]


def test_no_variables_one_full_state():
    np.testing.assert_array_equal(projected_index((), (), ()), [0])
    assert list(seen_states((), (), ())) == [((), 0)]


def _enumerated(seen: tuple[str, ...], labels: bool) -> list:
    """The states ``seen`` sees in the order they first occur in the full states enumerated,
    as keys (or labels)."""
    keys = list(dict.fromkeys(key_of(VARIABLES, VALUES, f, seen) for f in full_states(VALUES)))
    return [state_label(seen, k) for k in keys] if labels else keys


@pytest.mark.parametrize("seen", [
    s for k in range(5) for c in itertools.combinations(VARIABLES, k)
    for s in itertools.permutations(c)
])
def test_seen_states_read_one_at_a_time_are_the_enumerated_ones(seen):
    """Owners of ``seen`` (with one of none and one of the reversed order after it): each key
    and label, made alone, is the one the full states' enumeration gives."""
    owners = [seen, (), seen[::-1]]
    for labels in (False, True):
        lazy = SeenStates(VARIABLES, VALUES, owners, labels=labels)
        listed = [x for owner in owners for x in _enumerated(owner, labels)]
        assert len(lazy) == len(listed) and list(lazy) == listed
        assert [lazy[i] for i in range(len(lazy))] == listed  # each made alone
        assert lazy[-1] == listed[-1] and lazy[2:9:3] == tuple(listed[2:9:3])
        assert lazy == tuple(listed) and lazy == listed
        with pytest.raises(IndexError):
            lazy[len(listed)]
    assert SeenStates(VARIABLES, VALUES, [(), ()], labels=True)[1] is None
