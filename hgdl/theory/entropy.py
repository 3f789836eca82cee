"""Entropies of algorithms, events, productions, tasks, commands and machines (Defs 5.3.x).

All entropies are in bits (base-2 logarithms), with the convention 0 log 0 = 0 (theory.md,
binding choice 10).  Every function is vectorized: probabilities and reliabilities are numpy
arrays, the alternatives lie along ``axis`` (default the last one) and any leading axes (runs,
iterations, states, ...) are broadcast and kept.

Vocabulary (theory.md section 5.4):

* algorithm, conditional entropy: ``H(a_j|x) = H_b(R(a_j|x))``;
* event (Def. 5.3.11, conditional): ``H(e_k|x) = H(A_k|x) + sum_j p_j H_b(R_j)``, which equals
  ``-sum_j p_j R_j log(p_j R_j) - sum_j p_j (1-R_j) log(p_j (1-R_j))``;
* production (Def. 5.3.12): the sum over the events of its consequent (5.13), or, under direct
  reinforcement, the binary entropy of its own reliability (5.14); a task likewise sums over its
  events;
* command (Def. 5.3.13, eq. 5.15): ``H(c_i) = H(T_i|X) + <H(t_i|X)> + H(X)``;
* machine (Def. 5.3.14): ``H(IM) = H(C|X) + <H(c|X)> + H(X)``.

Inputs are not validated (these functions sit in the runtime's inner loop); probabilities and
reliabilities must lie in [0, 1].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hgdl.theory.logarithm import log2, numpy_is_libm
from hgdl.theory.sums import sum_last

__all__ = [
    # building blocks
    "plogp",
    "binary_entropy",
    "choice_entropy",
    # bottom stage (Defs 5.3.8-5.3.11)
    "event_entropy",
    "event_entropy_terms",
    # top stage (Def. 5.3.12)
    "production_entropy",
    "production_entropy_direct",
    "task_entropy",
    # command and machine (Defs 5.3.13-5.3.14)
    "state_entropy",
    "task_equivocation",
    "mean_task_entropy",
    "command_entropy",
    "derivation_terms",
    "command_equivocation",
    "mean_command_entropy",
    "machine_entropy",
    "machine_entropy_terms",
    # unconditional entropies ("defined from the unconditional reliabilities", Def. 5.3.12)
    "unconditional_reliability",
    "production_entropy_direct_unconditional",
]

Array = NDArray[np.float64]


def plogp(p: ArrayLike) -> Array:
    """Elementwise ``p log2 p`` with ``0 log 0 = 0``, the logarithm the C library's
    (:mod:`hgdl.theory.logarithm`: the same bits on every CPU).

    Args:
        p: probabilities in [0, 1], any shape.

    Returns:
        An array of the same shape, values in [-1/(e ln 2), 0].
    """
    p = np.asarray(p, dtype=float)
    if not numpy_is_libm():  # the C library's log2, of the positive values only
        out = np.zeros_like(p)
        positive = p > 0.0
        values = p[positive]
        out[positive] = log2(values) * values
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.log2(p, out=np.empty_like(p))
        out *= p  # p log2 p where p > 0; the rest is set to 0 below
    np.copyto(out, 0.0, where=~(p > 0.0))
    return out


def binary_entropy(r: ArrayLike) -> Array:
    """Binary entropy ``H_b(R) = -R log2 R - (1-R) log2 (1-R)`` in bits.

    This is the conditional entropy of an algorithm, ``H(a_j|x) = H_b(R(a_j|x))`` (Def. 5.3.8 as
    rebuilt in theory.md 5.4), and of a directly reinforced production (5.14).

    Args:
        r: reliabilities in [0, 1], any shape.

    Returns:
        Entropies in [0, 1] bit, same shape as ``r``.
    """
    r = np.asarray(r, dtype=float)
    return -(plogp(r) + plogp(1.0 - r))


def choice_entropy(p: ArrayLike, axis: int = -1) -> Array:
    """Entropy of a choice ``H(p) = -sum_j p_j log2 p_j`` (the equivocation ``H(A_k|x)``).

    Args:
        p: probability vectors along ``axis``.
        axis: the axis of the alternatives.

    Returns:
        The entropies, with ``axis`` removed.
    """
    return -np.sum(plogp(p), axis=axis)


def event_entropy(p: ArrayLike, r: ArrayLike, axis: int = -1) -> Array:
    """Conditional entropy of a primitive event ``H(e_k|x)`` (Def. 5.3.11; binding choice 10).

    ``H(e_k|x) = H(p) + sum_j p_j H_b(R_j)``, which is the same as
    ``-sum_j p_j R_j log(p_j R_j) - sum_j p_j (1 - R_j) log(p_j (1 - R_j))``: the entropy of the
    joint outcome (algorithm chosen, success or failure).

    Args:
        p: algorithm probabilities ``p^{e_k}_{xj}`` along ``axis``.
        r: the algorithms' reliabilities ``R(a_j|x)``, broadcastable with ``p``.
        axis: the axis of the algorithms.

    Returns:
        Entropies in bits, with ``axis`` removed; in [0, log2(n_k) + 1].
    """
    p = np.asarray(p, dtype=float)
    if axis == -1:  # the same sums, reduced slice by slice over a short axis
        return -sum_last(plogp(p)) + sum_last(p * binary_entropy(r))
    return choice_entropy(p, axis=axis) + np.sum(p * binary_entropy(r), axis=axis)


def event_entropy_terms(
    state_probabilities: ArrayLike, p: ArrayLike, r: ArrayLike
) -> tuple[Array, Array, Array]:
    """The three terms of the unconditional entropy of an event (Def. 5.3.11).

    ``H(e_k) = H(A_k|X) + <H(a|X)> + H(X)`` with
    ``H(A_k|X) = -sum_x Pr{x} sum_j p_xj log p_xj`` (removed by learning),
    ``<H(a|X)> = sum_x Pr{x} sum_j p_xj H_b(R(a_j|x))`` (reduced at design time by choosing more
    reliable algorithms) and ``H(X) = -sum_x Pr{x} log Pr{x}`` (cannot be reduced).

    Args:
        state_probabilities: ``Pr{x}``, shape ``(..., d)``.
        p: algorithm probabilities per state, shape ``(..., d, n_k)``.
        r: reliabilities per state, broadcastable with ``p``.

    Returns:
        ``(H(A_k|X), <H(a|X)>, H(X))``, each of shape ``(...)``.
    """
    px = np.asarray(state_probabilities, dtype=float)
    p = np.asarray(p, dtype=float)
    equivocation = np.sum(px * choice_entropy(p), axis=-1)
    mean_algorithm = np.sum(px * np.sum(p * binary_entropy(r), axis=-1), axis=-1)
    return equivocation, mean_algorithm, state_entropy(px)


def production_entropy(event_entropies: ArrayLike, axis: int = -1) -> Array:
    """Conditional entropy of a production, assuming independent events (Def. 5.3.12, eq. 5.13).

    ``H(r|x) = sum_{e_k in E_r} H(e_k|x)``; a production with no events has entropy 0.  Given the
    events' unconditional entropies ``H(e_k)`` (Def. 5.3.11, :func:`event_entropy_terms`) it gives
    the production's unconditional entropy ``H(r)`` ("defined from the unconditional
    reliabilities", section 5.3).

    Args:
        event_entropies: ``H(e_k|x)`` of the events of its consequent, along ``axis``.
        axis: the axis of the events.

    Returns:
        The production's entropy in bits, with ``axis`` removed.
    """
    return np.sum(np.asarray(event_entropies, dtype=float), axis=axis)


def production_entropy_direct(r: ArrayLike) -> Array:
    """Entropy of a directly reinforced production (eq. 5.14): ``H_b(R(r))``.

    Args:
        r: the production's reliability (the estimated probability that a task through it
            succeeds), any shape.

    Returns:
        Entropies in bits, same shape.
    """
    return binary_entropy(r)


def task_entropy(event_entropies: ArrayLike, axis: int = -1) -> Array:
    """Conditional entropy of a task ``H(t|x) = sum_{e in t} H(e|x)`` (after Def. 5.3.12); from
    the events' unconditional entropies, the task's unconditional entropy ``H(t)``."""
    return production_entropy(event_entropies, axis=axis)


def state_entropy(state_probabilities: ArrayLike) -> Array:
    """``H(X) = -sum_x Pr{x} log2 Pr{x}``: the uncertainty about the environment (irreducible).

    Args:
        state_probabilities: ``Pr{x}``, shape ``(..., d)``.

    Returns:
        Shape ``(...)``.
    """
    return choice_entropy(state_probabilities, axis=-1)


def task_equivocation(state_probabilities: ArrayLike, task_probabilities: ArrayLike) -> Array:
    """``H(T_i|X) = -sum_x Pr{x} sum_t Pr{t|x} log2 Pr{t|x}`` (Def. 5.3.13).

    ``Pr{t|x}`` is the word function: the product of the probabilities of the productions in
    t's derivation.

    Args:
        state_probabilities: ``Pr{x}``, shape ``(..., d)``.
        task_probabilities: ``Pr{t|x}``, shape ``(..., d, T)`` over the tasks of the command.

    Returns:
        Shape ``(...)``.
    """
    px = np.asarray(state_probabilities, dtype=float)
    return np.sum(px * choice_entropy(task_probabilities, axis=-1), axis=-1)


def mean_task_entropy(
    state_probabilities: ArrayLike, task_probabilities: ArrayLike, task_entropies: ArrayLike
) -> Array:
    """``<H(t_i|X)> = sum_x Pr{x} sum_t Pr{t|x} H(t|x)`` (Def. 5.3.13).

    Args:
        state_probabilities: ``Pr{x}``, shape ``(..., d)``.
        task_probabilities: ``Pr{t|x}``, shape ``(..., d, T)``.
        task_entropies: ``H(t|x)``, broadcastable with ``task_probabilities``.

    Returns:
        Shape ``(...)``.
    """
    px = np.asarray(state_probabilities, dtype=float)
    pt = np.asarray(task_probabilities, dtype=float)
    inner = np.sum(pt * np.asarray(task_entropies, dtype=float), axis=-1)
    return np.sum(px * inner, axis=-1)


def command_entropy(
    state_probabilities: ArrayLike, task_probabilities: ArrayLike, task_entropies: ArrayLike
) -> Array:
    """Entropy of a command (Def. 5.3.13, eq. 5.15): ``H(T_i|X) + <H(t_i|X)> + H(X)``.

    Arguments and shapes as :func:`mean_task_entropy`.
    """
    return (
        task_equivocation(state_probabilities, task_probabilities)
        + mean_task_entropy(state_probabilities, task_probabilities, task_entropies)
        + state_entropy(state_probabilities)
    )


def command_equivocation(
    state_probabilities: ArrayLike, command_probabilities: ArrayLike
) -> Array:
    """``H(C|X) = -sum_x Pr{x} sum_i Pr{c_i|x} log2 Pr{c_i|x}`` (Def. 5.3.14).

    The equivocation with respect to the environment about the command issued.

    Args:
        state_probabilities: ``Pr{x}``, shape ``(..., d)``.
        command_probabilities: ``Pr{c_i|x}``, shape ``(..., d, nc)``.

    Returns:
        Shape ``(...)``.
    """
    return task_equivocation(state_probabilities, command_probabilities)


def mean_command_entropy(
    state_probabilities: ArrayLike,
    command_probabilities: ArrayLike,
    command_reliabilities: ArrayLike,
) -> Array:
    """``<H(c|X)> = sum_x Pr{x} sum_i Pr{c_i|x} H_b(R(c_i|x))`` (Def. 5.3.14).

    The average uncertainty about the success of the command.

    Args:
        state_probabilities: ``Pr{x}``, shape ``(..., d)``.
        command_probabilities: ``Pr{c_i|x}``, shape ``(..., d, nc)``.
        command_reliabilities: ``R(c_i|x)``, broadcastable with ``command_probabilities``.

    Returns:
        Shape ``(...)``.
    """
    return mean_task_entropy(
        state_probabilities, command_probabilities, binary_entropy(command_reliabilities)
    )


def machine_entropy(
    state_probabilities: ArrayLike,
    command_probabilities: ArrayLike,
    command_reliabilities: ArrayLike,
) -> Array:
    """Entropy of the HGDIM, the direct form of Def. 5.3.14.

    ``H(IM) = -sum_i sum_x q R log(q R) - sum_i sum_x q (1-R) log(q (1-R))`` with
    ``q = Pr{c_i|x} Pr{x}`` and ``R = R(c_i|x)``.  When ``Pr{x}`` and each ``Pr{.|x}`` sum to 1
    this equals ``H(C|X) + <H(c|X)> + H(X)`` (:func:`machine_entropy_terms`).

    Arguments and shapes as :func:`mean_command_entropy`.
    """
    px = np.asarray(state_probabilities, dtype=float)
    q = np.asarray(command_probabilities, dtype=float) * px[..., :, None]
    r = np.asarray(command_reliabilities, dtype=float)
    joint = plogp(q * r) + plogp(q * (1.0 - r))
    return -np.sum(joint, axis=(-2, -1))


def machine_entropy_terms(
    state_probabilities: ArrayLike,
    command_probabilities: ArrayLike,
    command_reliabilities: ArrayLike,
) -> tuple[Array, Array, Array]:
    """``(H(C|X), <H(c|X)>, H(X))``, the decomposition of Def. 5.3.14.

    Arguments as :func:`mean_command_entropy`; three arrays of shape ``(...)``.
    """
    return (
        command_equivocation(state_probabilities, command_probabilities),
        mean_command_entropy(state_probabilities, command_probabilities, command_reliabilities),
        state_entropy(state_probabilities),
    )


def unconditional_reliability(state_probabilities: ArrayLike, r: ArrayLike) -> Array:
    """``R(u) = sum_x Pr{x} R(u|x)``: the unconditional reliability (total probability).

    The entropy of an algorithm ``H(a_j) = H_b(R(a_j))`` is defined from it (theory.md 5.4), and
    "Entropy of production r is defined from the unconditional reliabilities in either case, and
    so does Entropy of a task" (section 5.3, after (5.14)).

    Args:
        state_probabilities: ``Pr{x}``, shape ``(..., d)``.
        r: ``R(u|x)``, shape ``(..., d)``.

    Returns:
        Shape ``(...)``.
    """
    return np.sum(np.asarray(state_probabilities, dtype=float) * np.asarray(r, dtype=float),
                  axis=-1)


def production_entropy_direct_unconditional(
    state_probabilities: ArrayLike, r: ArrayLike
) -> Array:
    """Entropy of a directly reinforced production from its unconditional reliability (5.14):
    ``H(r) = H_b(sum_x Pr{x} R(r|x))``.

    Args:
        state_probabilities: ``Pr{x}``, shape ``(..., d)``.
        r: ``R(r|x)``, shape ``(..., d)``.
    """
    return binary_entropy(unconditional_reliability(state_probabilities, r))



def derivation_terms(
    start: ArrayLike,
    p: ArrayLike,
    premise: ArrayLike,
    following: ArrayLike,
    h: ArrayLike,
    r: ArrayLike,
    steps: int,
) -> tuple[Array, Array, Array]:
    """``(H(T_i|x), <H(t_i|x)>, R(c_i|x))`` of a command's regular grammar in one state, summed
    over its derivations without listing them (Def. 5.3.13, eq. 5.15, and R(c|x) of theory.md
    5.3).

    A derivation t (a task) has the word function ``Pr{t|x} = prod_{r in t} p_r`` (section 3.2),
    entropy ``H(t|x) = sum_{e in t} H(e|x)`` (5.13) and reliability ``R(t|x) = prod_{e in t}
    R(e|x)`` (5.5).  A regular grammar's derivation is a Markov chain over the nonterminals, so
    by the chain rule ``H(T|x) = -sum_t Pr{t|x} log2 Pr{t|x} = sum_A E[visits of A] H(p_A)``,
    ``<H(t|x)> = sum_t Pr{t|x} H(t|x) = sum_r E[uses of r] h_r`` and ``R(c|x) = sum_t Pr{t|x}
    R(t|x)``, propagated ``steps`` derivation steps from the start symbol (the runtime stops a
    derivation there): the entropy terms count the first ``steps`` steps of every derivation,
    R(c|x) the derivations that end within them.

    Args:
        start: (..., N) mass of each nonterminal at the first step (one-hot at the start symbol).
        p: (..., P) each production's probability (in the state considered).
        premise: (P,) nonterminal index of each production's premise.
        following: (P,) nonterminal index of each production's ``next``, -1 if it ends the task.
        h: (..., P) ``sum_{e in E_r} H(e|x)`` over each production's own events.
        r: (..., P) ``prod_{e in E_r} R(e|x)``.
        steps: the derivation-step bound.

    Returns:
        Three arrays of shape ``(...)``.
    """
    mass = np.asarray(start, dtype=float)
    p = np.asarray(p, dtype=float)
    h = np.asarray(h, dtype=float)
    r = np.asarray(r, dtype=float)
    premise = np.asarray(premise, dtype=np.int64)
    following = np.asarray(following, dtype=np.int64)
    n = mass.shape[-1]
    moves = np.zeros((premise.size, n))
    ends = following < 0
    moves[np.flatnonzero(~ends), following[~ends]] = 1.0
    succeed = mass.copy()  # Pr{path so far} x prod R(e|x) of its events
    equivocation = np.zeros(mass.shape[:-1])
    mean_entropy = np.zeros(mass.shape[:-1])
    reliability = np.zeros(mass.shape[:-1])
    choice = -plogp(p)
    settled = _Settled(p, h, r, premise, ends, n)
    for step in range(steps):
        flow = mass[..., premise] * p
        good = succeed[..., premise] * p * r
        equivocation = equivocation + np.sum(mass[..., premise] * choice, axis=-1)
        mean_entropy = mean_entropy + np.sum(flow * h, axis=-1)
        reliability = reliability + np.sum(np.where(ends, good, 0.0), axis=-1)
        mass, succeed = flow @ moves, good @ moves
        if not (mass.any() or succeed.any()):
            break  # every further step adds exact zeros (a recursive grammar's mass underflows)
        if step % _SETTLE_EVERY == _SETTLE_EVERY - 1 and settled(
                mass, succeed, steps - step - 1, (equivocation, mean_entropy, reliability)):
            break  # every further step adds less than half an ulp to every sum: no bit changes
    return equivocation, mean_entropy, reliability


#: derivation steps between two checks of :class:`_Settled` (any later stop is as exact)
_SETTLE_EVERY = 8


class _Settled:
    """Whether the rest of a derivation can no longer change :func:`derivation_terms`' sums.

    Every term is non-negative.  One step adds at most ``M * K`` to a sum, where ``M`` is the
    largest total mass (of ``mass`` or ``succeed``) and ``K`` the sum over all productions of
    ``-p log2 p``, ``p h`` or (ending productions) ``p r``; the total mass grows by at most the
    factor ``s``, the largest probability of going on from one nonterminal, each step.  When
    twice that bound, over every remaining step, is below half the spacing of the doubles at
    every sum, each further addition rounds to the sum itself (round to nearest): the full
    loop would give the same bits.
    """

    def __init__(self, p: Array, h: Array, r: Array, premise: NDArray[np.int64],
                 ends: NDArray[np.bool_], n: int) -> None:
        self.per_step = (
            np.sum(-plogp(p), axis=-1),
            np.sum(p * h, axis=-1),
            np.sum(np.where(ends, p * r, 0.0), axis=-1),
        )
        onto = np.zeros((premise.size, n))
        onto[np.arange(premise.size), premise] = 1.0
        goes_on = np.where(ends, 0.0, p) @ onto  # (..., N): each nonterminal's going-on mass
        # rounding in the mass's products and sums: far less than 1e-12 relative a step
        self.growth = np.maximum(np.max(goes_on, axis=-1, initial=0.0) * (1.0 + 1e-12), 1.0)

    def __call__(self, mass: Array, succeed: Array, remaining: int,
                 sums: tuple[Array, Array, Array]) -> bool:
        with np.errstate(over="ignore"):
            scale = np.maximum(np.sum(mass, axis=-1), np.sum(succeed, axis=-1))
            scale = 2.0 * scale * self.growth ** remaining
            return all(
                bool(np.all(scale * k < 0.5 * np.spacing(total)))
                for k, total in zip(self.per_step, sums, strict=True)
            )
