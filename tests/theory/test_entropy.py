"""Entropies of Defs 5.3.x against values computed by hand (bits, 0 log 0 = 0)."""

from __future__ import annotations

import numpy as np
import pytest

from hgdl.theory import entropy as H


def test_binary_entropy_hand_values() -> None:
    # H_b(1/4) = 1/4 * 2 + 3/4 * log2(4/3)
    expected = 0.5 + 0.75 * np.log2(4.0 / 3.0)
    got = H.binary_entropy([0.0, 0.25, 0.5, 1.0])
    np.testing.assert_allclose(got, [0.0, expected, 1.0, 0.0], atol=1e-15)
    assert abs(expected - 0.8112781244591328) < 1e-15


def test_plogp_zero_convention_and_no_warnings() -> None:
    with np.errstate(all="raise"):
        np.testing.assert_array_equal(H.plogp([0.0, 1.0]), [0.0, 0.0])
        assert H.plogp(0.5) == -0.5


def test_choice_entropy_axis() -> None:
    p = np.array([[0.5, 0.25, 0.25], [1.0, 0.0, 0.0]])
    np.testing.assert_allclose(H.choice_entropy(p), [1.5, 0.0])
    np.testing.assert_allclose(H.choice_entropy(p.T, axis=0), [1.5, 0.0])


def test_event_entropy_decomposition_by_hand() -> None:
    # p = (1/2, 1/2), R = (1, 1/2): H(p) = 1, sum p H_b(R) = 0 + 1/2 -> 1.5 bits.
    assert H.event_entropy([0.5, 0.5], [1.0, 0.5]) == pytest.approx(1.5, abs=1e-15)
    # Joint form: outcomes (a1, ok) 1/2, (a2, ok) 1/4, (a2, fail) 1/4 -> 0.5 + 0.5 + 0.5.
    joint = np.array([0.5, 0.25, 0.25])
    assert -np.sum(joint * np.log2(joint)) == pytest.approx(1.5)


def test_event_entropy_equals_joint_form_vectorized() -> None:
    rng = np.random.default_rng(7)
    p = rng.dirichlet(np.ones(4), size=(5, 3))
    r = rng.uniform(size=(5, 3, 4))
    joint = -np.sum(H.plogp(p * r) + H.plogp(p * (1 - r)), axis=-1)
    np.testing.assert_allclose(H.event_entropy(p, r), joint, atol=1e-12)
    assert H.event_entropy(p, r).shape == (5, 3)


def test_event_entropy_of_a_learned_certain_automaton() -> None:
    # After convergence to an algorithm with R = 1 the event carries no uncertainty.
    assert H.event_entropy([0.0, 1.0], [0.3, 1.0]) == 0.0


def test_event_entropy_terms() -> None:
    px = [0.5, 0.5]
    p = [[0.5, 0.5], [1.0, 0.0]]
    r = [[1.0, 0.5], [0.5, 0.9]]
    a, b, x = H.event_entropy_terms(px, p, r)
    assert a == pytest.approx(0.5)  # 0.5 * 1 + 0.5 * 0
    assert b == pytest.approx(0.5 * 0.5 + 0.5 * 1.0)  # 0.5*(0.5*0 + 0.5*1) + 0.5*(1*1)
    assert x == pytest.approx(1.0)


def test_production_entropies() -> None:
    assert H.production_entropy([1.5, 0.25]) == pytest.approx(1.75)
    assert H.production_entropy(np.zeros((0,))) == 0.0  # a production with no events
    assert H.production_entropy_direct(0.5) == pytest.approx(1.0)
    assert H.task_entropy([[1.0, 2.0], [0.5, 0.5]]).tolist() == [3.0, 1.0]


def test_command_entropy_by_hand() -> None:
    # One state; two tasks of probability 1/2 with entropies 1 and 2 bits.
    px, pt, ht = [1.0], [[0.5, 0.5]], [[1.0, 2.0]]
    assert H.task_equivocation(px, pt) == pytest.approx(1.0)
    assert H.mean_task_entropy(px, pt, ht) == pytest.approx(1.5)
    assert H.state_entropy(px) == 0.0
    assert H.command_entropy(px, pt, ht) == pytest.approx(2.5)


def test_command_entropy_with_two_states() -> None:
    px = [0.25, 0.75]
    pt = [[1.0, 0.0], [0.5, 0.5]]
    ht = [[2.0, 4.0], [1.0, 3.0]]
    # H(T|X) = 0.75 * 1; <H(t|X)> = 0.25 * 2 + 0.75 * 2; H(X) = H_b(1/4)
    expected = 0.75 + 2.0 + 0.5 + 0.75 * np.log2(4.0 / 3.0)
    assert H.command_entropy(px, pt, ht) == pytest.approx(expected)


def test_machine_entropy_by_hand_and_chain_rule() -> None:
    px = [0.5, 0.5]
    pc = [[1.0], [1.0]]
    rc = [[0.5], [1.0]]
    # Direct form: x0: q R = q (1-R) = 1/4 -> 1 bit; x1: q R = 1/2 -> 1/2 bit.
    assert H.machine_entropy(px, pc, rc) == pytest.approx(1.5)
    terms = H.machine_entropy_terms(px, pc, rc)
    np.testing.assert_allclose(terms, [0.0, 0.5, 1.0])


def test_machine_entropy_chain_rule_random() -> None:
    rng = np.random.default_rng(3)
    px = rng.dirichlet(np.ones(3), size=6)
    pc = rng.dirichlet(np.ones(4), size=(6, 3))
    rc = rng.uniform(size=(6, 3, 4))
    direct = H.machine_entropy(px, pc, rc)
    terms = sum(H.machine_entropy_terms(px, pc, rc))
    np.testing.assert_allclose(direct, terms, atol=1e-12)
    assert direct.shape == (6,)


def _enumerated(p, premise, following, h, r, start, steps):
    """Every derivation of a regular grammar listed: (Pr{t}, H(t), R(t)) per derivation."""
    out = []
    stack = [(start, 1.0, 0.0, 1.0, 0)]
    while stack:
        nt, pr, ht, rt, used = stack.pop()
        for k in np.flatnonzero(premise == nt):
            q, hq, rq = pr * p[k], ht + h[k], rt * r[k]
            if following[k] < 0:
                out.append((q, hq, rq))
            elif used + 1 < steps:
                stack.append((following[k], q, hq, rq, used + 1))
    return np.array(out)


def test_derivation_terms_equal_the_sums_over_listed_derivations() -> None:
    # S -> e1 A | e2 A | e3 ;  A -> e4 S | e5   (recursive: tasks of unbounded length, cut at 6)
    premise = np.array([0, 0, 0, 1, 1])
    following = np.array([1, 1, -1, 0, -1])
    rng = np.random.default_rng(3)
    for _ in range(20):
        s_row = 0.5 * rng.dirichlet(np.ones(3)) + [0.0, 0.0, 0.5]  # S ends at least half the time
        p = np.concatenate([s_row, rng.dirichlet(np.ones(2))])
        h, r = rng.uniform(0, 2, 5), rng.uniform(0, 1, 5)
        listed = _enumerated(p, premise, following, h, r, 0, 24)  # mass left <= 2^-12
        assert listed[:, 0].sum() == pytest.approx(1.0, abs=2.5e-4)
        eq, mean, rel = H.derivation_terms(np.array([1.0, 0.0]), p, premise, following, h, r, 24)
        pt = listed[:, 0]
        # R counts the derivations that end within the bound, exactly like the listing; the
        # entropy terms also count the first steps of the longer ones (mass <= 2^-12, each
        # contributing at most 24 steps x log2(3) + 24 x 2 bits)
        assert rel == pytest.approx(float(pt @ listed[:, 2]), abs=1e-12)
        assert eq == pytest.approx(float(H.choice_entropy(pt)), abs=0.03)
        assert mean == pytest.approx(float(pt @ listed[:, 1]), abs=0.03)
        # (5.15) through the listed derivations, one state
        total = H.command_entropy([1.0], pt[None, :], listed[None, :, 1])
        assert eq + mean == pytest.approx(float(total), abs=0.06)


def test_derivation_terms_batched_over_leading_axes() -> None:
    premise, following = np.array([0, 0]), np.array([-1, -1])
    p = np.array([[[0.5, 0.5]], [[1.0, 0.0]]])  # (2 runs, 1 command, P)
    h = np.array([1.0, 3.0])
    r = np.array([0.5, 1.0])
    eq, mean, rel = H.derivation_terms(np.ones((2, 1, 1)), p, premise, following, h, r, 1)
    np.testing.assert_allclose(eq, [[1.0], [0.0]])
    np.testing.assert_allclose(mean, [[2.0], [1.0]])
    np.testing.assert_allclose(rel, [[0.75], [0.5]])


def test_unconditional_reliability_and_direct_production_entropy() -> None:
    px, r = np.array([0.25, 0.75]), np.array([1.0, 0.5])
    assert H.unconditional_reliability(px, r) == pytest.approx(0.625)
    assert H.production_entropy_direct_unconditional(px, r) == pytest.approx(
        float(H.binary_entropy(0.625)))


def _recursive_grammars() -> list[tuple[str, tuple[np.ndarray, ...]]]:
    """(name, (start, p, premise, following, h, r)) of recursive grammars, some batched."""
    rng = np.random.default_rng(11)
    one = np.array([1.0])
    stay = lambda q: np.array([q, 1.0 - q])  # noqa: E731  S -> e S [q] | e
    out = [
        ("S -> e S [0.99] | e", (one, stay(0.99), np.array([0, 0]), np.array([0, -1]),
                                  np.array([0.9, 0.9]), np.array([0.95, 0.95]))),
        ("S -> e S [0.5] | e", (one, stay(0.5), np.array([0, 0]), np.array([0, -1]),
                                np.array([1.3, 0.2]), np.array([0.7, 0.99]))),
    ]
    # S -> a T | b T | c ;  T -> d S | e : a batch of 6 runs x 2 commands of random rows
    s_rows = rng.dirichlet(np.ones(3), size=(6, 2))
    t_rows = rng.dirichlet(np.ones(2), size=(6, 2))
    p = np.concatenate([s_rows, t_rows], axis=-1)
    out.append(("S -> a T | b T | c; T -> d S | e (batched)", (
        np.broadcast_to([1.0, 0.0], (6, 2, 2)), p, np.array([0, 0, 0, 1, 1]),
        np.array([1, 1, -1, 0, -1]), rng.uniform(0, 2, (6, 2, 5)), rng.uniform(0, 1, (6, 2, 5)))))
    return out


@pytest.mark.parametrize("steps", [3, 40, 2000, 10000])
@pytest.mark.parametrize("index", [0, 1, 2])
def test_derivation_terms_early_stop_gives_the_bits_of_the_full_sum(
        monkeypatch: pytest.MonkeyPatch, index: int, steps: int) -> None:
    """The settled stop of :func:`derivation_terms` leaves every bit of the full loop's sums."""
    _, args = _recursive_grammars()[index]
    stopped: list[int] = []
    check = H._Settled.__call__

    def recorded(self: H._Settled, mass: np.ndarray, succeed: np.ndarray, remaining: int,
                 sums: tuple[np.ndarray, ...]) -> bool:
        done = check(self, mass, succeed, remaining, sums)
        if done:
            stopped.append(remaining)
        return done

    monkeypatch.setattr(H._Settled, "__call__", recorded)
    early = H.derivation_terms(*args, steps)
    monkeypatch.setattr(H._Settled, "__call__", lambda *_: False)
    full = H.derivation_terms(*args, steps)
    for a, b in zip(early, full, strict=True):
        assert a.tobytes() == b.tobytes()
    # the stop triggers where the mass left, about q^steps, is far below 1e-16 of the sums
    # (0.99^3700, 0.5^55; the random rows go on with probability <= 0.9): not before
    assert bool(stopped) == (steps == 10000 or (steps == 2000 and index > 0))
