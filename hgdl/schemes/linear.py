"""Linear reward-inaction and reward-epsilon-penalty automata, S-model (Narendra-Thathachar 1989).

The environment's response to the applied action i is the S-model's beta in [0, 1] (1 the best):
``beta = 1 - min(1, j)`` with the trial's cost function ``j = 1 - y + C`` (y the observed
outcome, C the action's cost), so cost counts as it does in J (5.19).  The hierarchy hands the
scheme every action's current J (J_i = 1 - R^_i + C_i); the trial's j is recovered as
``J_i + R^_i - y`` with the R^_i that J used, which at the bottom stage is 1 - y + C.  At the top
stage under indirect reinforcement nothing is observed and the trial's j is the chosen
production's propagated J of (5.23).

* L_R-I (``lri { step a }``): ``p <- p + a beta (e_i - p)``;
* L_R-eP (``lrp { reward a  penalty b }``, b small against a):
  ``p <- p + a beta (e_i - p) + b (1 - beta) ((1 - e_i) / (r - 1) - p)``, r the number of actions.

Both keep the thesis's reliability estimates (5.18)/(6.10)/(7.2) for J and for the top stage's
propagation; choice is random by p (one uniform).  The probability of an action is p.
``forgetting { algorithm / production }`` does not apply and is refused.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from hgdl.schemes.base import Index, Parameter, State, Values
from hgdl.schemes.one_run import OneRunState
from hgdl.schemes.thesis import Thesis


class LinearRewardInaction(Thesis):
    """L_R-I on the S-model response beta = 1 - min(1, 1 - y + C)."""

    name: ClassVar[str] = "lri"
    title: ClassVar[str] = "linear reward-inaction, S-model (Narendra-Thathachar 1989)"
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("step", 0.05, 0.0, 1.0, low_inclusive=False, doc="reward step a"),
    )
    arrays: ClassVar[dict[str, str]] = {
        "p": "action",
        "reliability": "action",
        "mean": "action",
        "outcome": "automaton",
        "observed": "automaton",
    }
    forgets_probabilities: ClassVar[bool] = False
    one_run: ClassVar[bool] = True

    def initial(self, runs: int) -> State:
        out = super().initial(runs)
        out["outcome"] = np.zeros((runs, self.stage.size))
        out["observed"] = np.zeros((runs, self.stage.size))
        return out

    def observe(
        self, state: State, runs: Index, automata: Index, actions: Index, y: Values, n: Any
    ) -> None:
        """The thesis's estimators, and the trial's outcome kept for the response."""
        super().observe(state, runs, automata, actions, y, n)
        if isinstance(state, OneRunState):  # one run: automaton arrays indexed by automaton
            state["outcome"][automata] = y
            state["observed"][automata] = 1.0
            return
        state["outcome"][runs, automata] = y
        state["observed"][runs, automata] = 1.0

    def _rates(self) -> tuple[float, float]:
        return self.values["step"], 0.0

    def reinforce(
        self, state: State, runs: Index, automata: Index, actions: Index, j: np.ndarray, k: Any
    ) -> None:
        """The linear update on the applied action's response beta."""
        if isinstance(state, OneRunState):
            self._reinforce_one(state, automata, actions, j)  # type: ignore[arg-type]
            return
        st = self.stage
        r_hat = state["reliability"][runs, automata, actions]
        j_applied = np.take_along_axis(
            np.atleast_2d(j), np.atleast_1d(np.asarray(actions))[:, None], axis=-1
        )[:, 0]
        observed = np.atleast_1d(state["observed"][runs, automata]) > 0
        trial = np.where(
            observed,
            j_applied + np.atleast_1d(r_hat) - np.atleast_1d(state["outcome"][runs, automata]),
            j_applied,
        )
        beta = 1.0 - np.minimum(1.0, trial)
        p = np.atleast_2d(state["p"][runs, automata])
        mask = np.atleast_2d(st.mask[automata])
        e = np.arange(p.shape[-1]) == np.atleast_1d(np.asarray(actions))[:, None]
        a, b = self._rates()
        new = p + a * beta[:, None] * (e - p)
        if b:
            r = np.atleast_1d(st.actions[automata]).astype(float)
            other = np.where(mask & ~e, 1.0 / np.maximum(r - 1.0, 1.0)[:, None], 0.0)
            new = new + b * (1.0 - beta)[:, None] * (other - np.where(mask, p, 0.0))
        new = np.where(mask, new, 0.0)
        single = np.atleast_1d(st.actions[automata] == 1)
        if single.any():
            new = np.where(single[:, None], np.atleast_2d(st.initial[automata]), new)
        if np.ndim(automata) == 0:
            new = new[0]
        state["p"][runs, automata] = new
        state["observed"][runs, automata] = 0.0

    def _reinforce_one(self, state: OneRunState, a: int, i: int, j: list[float]) -> None:
        """:meth:`reinforce` for one run on Python floats (``j`` and p: the real actions), the
        array path's operations in its order."""
        observed = state["observed"]
        actions = state.lists.actions[a]
        if actions == 1:
            state.set_row("p", a, state.lists.initial[a])
            observed[a] = 0.0
            return
        trial = j[i]
        if observed[a] > 0:
            trial = trial + state["reliability"][state.offset[a] + i] - state["outcome"][a]
        beta = 1.0 - (trial if trial < 1.0 else 1.0)
        p = state.row("p", a)
        rate, penalty = self._rates()
        gain = rate * beta
        new = [x + gain * ((1.0 if k == i else 0.0) - x) for k, x in enumerate(p)]
        if penalty:
            loss = penalty * (1.0 - beta)
            share = 1.0 / max(actions - 1.0, 1.0)
            new = [y + loss * ((0.0 if k == i else share) - x)
                   for k, (x, y) in enumerate(zip(p, new, strict=True))]
        state.set_row("p", a, new)
        observed[a] = 0.0


class LinearRewardPenalty(LinearRewardInaction):
    """L_R-eP: L_R-I plus a small penalty step b toward the other actions on a poor response."""

    name: ClassVar[str] = "lrp"
    title: ClassVar[str] = "linear reward-epsilon-penalty, S-model (Narendra-Thathachar 1989)"
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("reward", 0.05, 0.0, 1.0, low_inclusive=False, doc="reward step a"),
        Parameter("penalty", 0.005, 0.0, 1.0, doc="penalty step b (epsilon a)"),
    )

    def _rates(self) -> tuple[float, float]:
        return self.values["reward"], self.values["penalty"]
