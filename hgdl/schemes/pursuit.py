"""The continuous pursuit scheme (Thathachar and Sastry 1986) on the thesis's estimates of J.

The thesis's scheme is a pursuit scheme with a decreasing gain: p moves toward delta, the
indicator of the action(s) of least current J, with gain 1/(k+2) at the k-th update
((5.20)/(5.24) with (6.6)).  Pursuit uses a constant step lambda instead:

``p(k+1) = (1 - lambda) p(k) + lambda delta(k)``, delta of (5.22)/(5.26),

so recent estimates keep their weight (suits non-stationary environments) at the price of
epsilon-optimality instead of convergence with probability 1.  Observation, estimators (5.18),
(6.10), (7.2), Fu's acceleration and the random choice are the thesis's.  The probability of an
action is the automaton's p.  ``forgetting { algorithm / production }`` does not apply (the
constant step already forgets) and is refused.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from hgdl.schemes.base import Index, Parameter, State
from hgdl.schemes.one_run import OneRunState
from hgdl.schemes.thesis import Thesis
from hgdl.theory import estimators as est


def pursue(p: Any, delta: Any, lam: float) -> Any:
    """The constant-step move toward delta, elementwise (arrays, or lists: one automaton of one
    run)."""
    if isinstance(p, list):
        keep = 1.0 - lam
        out = []
        for x, d in zip(p, delta, strict=True):
            out.append(keep * x + lam * d)
        return out
    return (1.0 - lam) * p + lam * delta


class Pursuit(Thesis):
    """Thathachar-Sastry continuous pursuit: constant step lambda toward the least J."""

    name: ClassVar[str] = "pursuit"
    title: ClassVar[str] = "continuous pursuit, constant step lambda (Thathachar-Sastry 1986)"
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("lambda", 0.05, 0.0, 1.0, low_inclusive=False, doc="the constant step"),
    )
    forgets_probabilities: ClassVar[bool] = False

    def reinforce(
        self, state: State, runs: Index, automata: Index, actions: Index, j: np.ndarray, k: Any
    ) -> None:
        """p <- (1 - lambda) p + lambda delta; an automaton with one action keeps p = 1."""
        lam = self.values["lambda"]
        if isinstance(state, OneRunState):
            a, lists = automata, state.lists
            if lists.actions[a] == 1:  # type: ignore[index]
                return
            state.set_row("p", a, pursue(state.row("p", a),  # type: ignore[arg-type]
                                         est.winners(j, None), lam))
            return
        st = self.stage
        delta = est.winners(j, st.mask[automata])
        p = pursue(state["p"][runs, automata], delta, lam)
        single = st.actions[automata] == 1
        if np.ndim(single) and single.any():
            p = np.where(single[:, None], st.initial[automata], p)
        state["p"][runs, automata] = p
