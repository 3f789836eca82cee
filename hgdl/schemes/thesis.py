"""The thesis's scheme: Fu's generalized learning automaton with gain 1/(k+1) (Lima 1994, ch. 5-7).

* choice (5.7 steps 4 and 5(a)): random choice by the inverse CDF of p, one uniform;
* observation: the applied action's reliability estimate by (5.18) with prior (6.10) and
  forgetting (7.1)/(7.2); with Fu's acceleration (6.2.1) the observation is the running mean;
* reinforcement: delta of (5.22)/(5.26) on the minimisers of J, then p by (5.20)/(5.24) with the
  gain of (6.6) and forgetting (binding choice 3).  An automaton with one action keeps p = 1.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from hgdl.schemes.base import Index, Scheme, State, Uniforms, Values
from hgdl.schemes.one_run import OneRunState
from hgdl.theory import estimators as est


def choose_by_cdf(p: np.ndarray, u: Values, actions: Any) -> Any:
    """Random choice of one action per row by inverse CDF: the first k with u < sum_{j<=k} p_j.

    Args:
        p: probabilities, shape (..., K) (padded slots hold 0 and are never chosen);
            u: uniforms in [0, 1), shape (...); actions: number of real actions, shape (...).
    """
    if isinstance(p, list):  # one run's real actions on Python floats: np.cumsum's order
        c = 0.0
        for k, x in enumerate(p):
            c += x
            if u < c:  # type: ignore[operator]
                return k
        return actions - 1
    cdf = np.cumsum(p, axis=-1)
    if cdf.ndim == 1:  # one run: the same rule, without the array overhead
        return min(int(np.searchsorted(cdf, u, side="right")), int(actions) - 1)
    k = (cdf <= np.asarray(u)[..., None]).sum(axis=-1)
    return np.minimum(k, actions - 1)


class Thesis(Scheme):
    """Fu's generalized LSA with the thesis's estimators and gain (the default scheme)."""

    name: ClassVar[str] = "thesis"
    title: ClassVar[str] = "Fu's generalized learning automaton, gain 1/(k+1) (Lima 1994)"
    arrays: ClassVar[dict[str, str]] = {"p": "action", "reliability": "action", "mean": "action"}
    uniforms_per_choice: int = 1
    one_run: ClassVar[bool] = True

    def initial(self, runs: int) -> State:
        """p(0), R^(0) of (6.10) (1 where W = 0), running means 0."""
        st = self.stage
        shape = (runs, st.size, st.width)
        r0 = est.initial_reliability(st.prior, st.confidence)
        return {
            "p": np.broadcast_to(st.initial, shape).copy(),
            "reliability": np.broadcast_to(r0, shape).copy(),
            "mean": np.zeros(shape),
        }

    def probabilities(self, state: State) -> np.ndarray:
        return state["p"]

    def reliabilities(self, state: State) -> np.ndarray:
        return state["reliability"]

    def choose(
        self, state: State, runs: Index, automata: Index, u: Uniforms, context: Any
    ) -> Any:
        assert u is not None  # one uniform per choice
        if isinstance(state, OneRunState):
            return choose_by_cdf(state.row("p", automata), u,  # type: ignore[arg-type]
                                 state.lists.actions[automata])  # type: ignore[index]
        return choose_by_cdf(state["p"][runs, automata], u, self.stage.actions[automata])

    def observe(
        self, state: State, runs: Index, automata: Index, actions: Index, y: Values, n: Any
    ) -> None:
        """(5.18) / (6.10) / (7.2) on the applied actions, Fu's running mean 6.2.1."""
        if isinstance(state, OneRunState):  # one run on Python floats
            lists, o = state.lists, automata * state.width + actions  # type: ignore[operator]
            obs = y
            if lists.accelerates:
                means = state["mean"]
                means[o] = obs = est.running_mean_update(means[o], n, y)  # type: ignore[assignment]
                if not lists.acceleration[automata]:  # type: ignore[index]
                    obs = y
            r = state["reliability"]
            r[o] = est.reliability_update(  # type: ignore[assignment]
                r[o], n, obs, lists.prior[automata][actions],  # type: ignore[index]
                lists.confidence[automata][actions],  # type: ignore[index]
                lists.forgetting_reliability[automata])  # type: ignore[index]
            return
        st = self.stage
        y = np.asarray(y, dtype=float)
        obs = y
        if st.accelerates:  # the running means are kept only where some automaton uses them
            mean = est.running_mean_update(state["mean"][runs, automata, actions], n, y)
            state["mean"][runs, automata, actions] = mean
            obs = np.where(st.acceleration[automata], mean, y)
        reliability = state["reliability"]
        reliability[runs, automata, actions] = est.reliability_update(
            reliability[runs, automata, actions],
            n,
            obs,
            st.prior[automata, actions],
            st.confidence[automata, actions],
            st.forgetting_reliability[automata],
        )

    def reinforce(
        self, state: State, runs: Index, automata: Index, actions: Index, j: np.ndarray, k: Any
    ) -> None:
        """(5.20)/(5.22) at the bottom, (5.24)/(5.26) at the top."""
        if isinstance(state, OneRunState):  # one run: j and p lists of the real actions
            a, lists = automata, state.lists
            if lists.actions[a] == 1:  # type: ignore[index]
                return
            state.set_row("p", a, est.probability_update(  # type: ignore[arg-type]
                state.row("p", a), k, est.winners(j, None),  # type: ignore[arg-type]
                lists.initial[a], lists.forgetting_probability[a]))  # type: ignore[index]
            return
        st = self.stage
        single = st.actions[automata] == 1
        delta = est.winners(j, st.mask[automata])
        p = est.probability_update(
            state["p"][runs, automata],
            k,
            delta,
            st.initial[automata],
            st.forgetting_probability[automata],
        )
        if np.ndim(single) and single.any():
            p = np.where(single[:, None], st.initial[automata], p)
        state["p"][runs, automata] = p

