"""UCB1 (Auer, Cesa-Bianchi and Fischer 2002) on J, and its discounted variant (Garivier-Moulines).

An automaton chooses, deterministically, the action minimizing the lower confidence bound of J

``J^_k - c sqrt(2 ln n / n_k)``,  n = sum_k n_k,

untried actions (n_k = 0) first, in slot order; ties go to the lowest slot.  J^_k is the J the
hierarchy handed at the automaton's last update: at the bottom stage 1 - R^ + C of (5.19) with
the thesis's reliability estimate (5.18)/(6.10)/(7.2) (with W = 0 and no forgetting, the sample
mean: UCB1 exactly); at the top stage (5.23) propagated by (5.1)-(5.5) or, under direct
reinforcement, from the production's own estimate.  n_k counts the automaton's choices of k.

With ``forgetting { algorithm g }`` (``production g`` at the top) the counts are discounted at
every update of the automaton, ``n_k <- g n_k + 1{k applied}`` (discounted UCB, Garivier and
Moulines 2011); with ``forgetting { reliability g }`` as well the estimate forgets by (7.1).

The probability of an action is the indicator of the deterministic choice the automaton makes
now (1 on the action it will choose, 0 elsewhere); no uniforms are drawn.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from hgdl.schemes.base import Index, Parameter, Scheme, State, Uniforms, Values
from hgdl.schemes.one_run import PAIRWISE, OneRunState, ordered_sum
from hgdl.schemes.thesis import Thesis
from hgdl.theory import estimators as est


def lower_bound_choice(
    estimate: np.ndarray, pulls: np.ndarray, mask: np.ndarray, c: float
) -> np.ndarray:
    """The UCB1 choice along the last axis: the first untried action, else argmin of the bound."""
    n = pulls.sum(axis=-1, keepdims=True)
    untried = mask & (pulls <= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        bonus = c * np.sqrt(2.0 * np.log(np.maximum(n, 1.0)) / pulls)
    index = np.where(mask, estimate - bonus, np.inf)
    index = np.where(untried, -np.inf, index)
    return np.argmin(index, axis=-1)  # type: ignore[no-any-return]


class UCB1(Scheme):
    """UCB1 on J (discounted counts with forgetting of probabilities)."""

    name: ClassVar[str] = "ucb1"
    title: ClassVar[str] = "UCB1 on J, discounted with forgetting (Auer et al. 2002)"
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("c", 1.0, 0.0, doc="width of the confidence bonus (1: UCB1)"),
    )
    arrays: ClassVar[dict[str, str]] = {
        "p": "action",
        "reliability": "action",
        "mean": "action",
        "estimate": "action",
        "pulls": "action",
    }
    uniforms_per_choice: int = 0
    one_run: ClassVar[bool] = True

    def initial(self, runs: int) -> State:
        st = self.stage
        shape = (runs, st.size, st.width)
        base = Thesis(st).initial(runs)
        estimate = np.broadcast_to(est.cost_function(base["reliability"][0], st.cost), shape).copy()
        pulls = np.zeros(shape)
        first = lower_bound_choice(estimate, pulls, st.mask, self.values["c"])
        p = (np.arange(st.width) == first[..., None]).astype(float)
        return {
            "p": p,
            "reliability": base["reliability"],
            "mean": base["mean"],
            "estimate": estimate,
            "pulls": pulls,
        }

    def probabilities(self, state: State) -> np.ndarray:
        return state["p"]

    def reliabilities(self, state: State) -> np.ndarray:
        return state["reliability"]

    def choose(self, state: State, runs: Index, automata: Index, u: Uniforms, context: Any) -> Any:
        """The action p points at (computed at the last update)."""
        if isinstance(state, OneRunState):  # one run: the first largest, as argmax
            p = state.row("p", automata)  # type: ignore[arg-type]
            return p.index(max(p))
        return np.argmax(state["p"][runs, automata], axis=-1)

    def observe(
        self, state: State, runs: Index, automata: Index, actions: Index, y: Values, n: Any
    ) -> None:
        """The thesis's estimators (5.18)/(6.10)/(7.2), Fu's acceleration."""
        Thesis.observe(self, state, runs, automata, actions, y, n)  # type: ignore[arg-type]

    def reinforce(
        self, state: State, runs: Index, automata: Index, actions: Index, j: np.ndarray, k: Any
    ) -> None:
        """Counts discounted and the applied action counted, J^ stored, the choice recomputed."""
        if isinstance(state, OneRunState):
            self._reinforce_one(state, automata, actions, j)  # type: ignore[arg-type]
            return
        st = self.stage
        g = st.forgetting_probability[automata]
        pulls = state["pulls"][runs, automata] * (np.asarray(g)[..., None] if np.ndim(g) else g)
        e = np.arange(st.width) == np.asarray(actions)[..., None]
        pulls = pulls + e
        mask = st.mask[automata]
        jj = np.where(mask, j, 0.0)
        first = lower_bound_choice(jj, pulls, mask, self.values["c"])
        state["pulls"][runs, automata] = pulls
        state["estimate"][runs, automata] = jj
        state["p"][runs, automata] = np.arange(st.width) == np.asarray(first)[..., None]

    def _reinforce_one(self, state: OneRunState, a: int, i: int, j: list[float]) -> None:
        """:meth:`reinforce` for one run on Python floats (``j`` and the rows: the real
        actions): :func:`lower_bound_choice`'s operations in its order, n summed as numpy sums
        the padded row, its logarithm by numpy."""
        g = state.lists.forgetting_probability[a]
        pulls = [x * g + (1.0 if k == i else 0.0) for k, x in enumerate(state.row("pulls", a))]
        width = state.width
        n = ordered_sum(pulls if width < PAIRWISE else pulls + [0.0] * (width - len(pulls)))
        scale = 2.0 * float(np.log(n if n > 1.0 else 1.0))
        c = self.values["c"]
        first, low = 0, math.inf
        for k, (x, m) in enumerate(zip(j, pulls, strict=True)):
            index = -math.inf if m <= 0 else x - c * math.sqrt(scale / m)
            if index < low or k == 0:
                first, low = k, index
        state.set_row("pulls", a, pulls)
        state.set_row("estimate", a, j)
        state.set_row("p", a, [1.0 if k == first else 0.0 for k in range(len(j))])

    def problem(self, state: State, automata: np.ndarray) -> str | None:
        why = super().problem(state, automata)
        if why is None and np.any(state["pulls"][:, automata] < 0):
            return "negative counts"
        return why
