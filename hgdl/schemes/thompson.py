"""Thompson sampling on J with Beta posteriors (Thompson 1933; Chapelle and Li 2011).

Posterior of action k's reliability: ``Beta(1 + R^_k m_k, 1 + (1 - R^_k) m_k)``, with R^_k the
thesis's estimate (5.18)/(6.10)/(7.2) and ``m_k = N_k + W_k``: the file's prior R0 with its
confidence W acts as W pseudo-observations on top of the uniform Beta(1, 1), N_k the (discounted)
number of observations.  With W = 0 and no forgetting this is Beta(1 + successes, 1 + failures),
the standard Bernoulli Thompson sampler.  ``forgetting { algorithm g }`` (``production g`` at the
top) discounts the counts at every observation of the automaton, ``N <- g N + 1{k applied}``
(discounted Thompson sampling, Raj and Kalyani 2017); ``forgetting { reliability l }`` makes R^
the weighted mean (7.1).

Choice (one uniform per sampled reliability, by the inverse Beta CDF): each action's reliability
is sampled, ``J~_k = 1 - R~_k + C_k``, and the action of least J~ is chosen.  At the top stage
C_k is the production's cost (5.5).  Under indirect reinforcement the top stage does not sample
a production's reliability from a posterior of its own: each event of the production is sampled
from the event's posterior ``Beta(1 + R_e m_e, 1 + (1 - R_e) m_e)`` (R_e of (5.1), m_e the
event automaton's observations plus confidences) and the samples are propagated through (5.3)
(product over the events; a production with no events keeps the empty reliability), so the
productions are sampled hierarchically; the thesis propagates the estimates' means instead.
Under direct reinforcement the production's own posterior is sampled.

Probability of an action: the probability that it has the least sampled J
(:func:`hgdl.schemes.least_j.least_j_probabilities`: exact for two actions of equal cost with
integer posterior parameters, a logit-normal quadrature otherwise).  At the bottom stage it is
that of the current posteriors; at the top stage that of the choice the automaton made last,
with the posteriors of that moment (under indirect reinforcement a production's posterior is the
Beta with the mean and variance of its events' product), kept in the arrays ``choice_a``,
``choice_b`` and ``choice_cost``.  It is computed when read (:meth:`Thompson.probabilities`),
for the automata whose inputs changed since the last reading, never during a choice or an
update: learning itself needs only the samples.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from hgdl.schemes.base import Index, Parameter, Scheme, State, Uniforms, Values
from hgdl.schemes.least_j import least_j_probabilities
from hgdl.schemes.thesis import Thesis
from hgdl.theory import estimators as est


def posterior(r: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Beta(1 + R m, 1 + (1 - R) m)."""
    r = np.minimum(np.maximum(r, 0.0), 1.0)
    return 1.0 + r * m, 1.0 + (1.0 - r) * m


def sample_reliability(
    a: np.ndarray, b: np.ndarray, u: np.ndarray, where: np.ndarray | None = None
) -> np.ndarray:
    """Inverse Beta CDF at u: a Beta(a, b) sample from one uniform; with ``where``, only
    there (1 elsewhere: the inverse CDF is the costly part of a choice)."""
    from scipy.special import betaincinv

    if where is None:
        return betaincinv(a, b, u)  # type: ignore[no-any-return]
    a, b, u = np.broadcast_arrays(a, b, u)
    out = np.ones(a.shape)
    out[where] = betaincinv(a[where], b[where], u[where])
    return out


def moment_beta(mean: np.ndarray, second: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Beta with the given mean and second moment (a degenerate variance is floored)."""
    var = np.maximum(second - mean**2, 1e-12)
    mean = np.clip(mean, 1e-9, 1 - 1e-9)
    common = np.maximum(mean * (1 - mean) / var - 1.0, 1e-6)
    return mean * common, (1 - mean) * common


class Thompson(Scheme):
    """Beta-Bernoulli Thompson sampling on J, hierarchical at the top stage."""

    name: ClassVar[str] = "thompson"
    title: ClassVar[str] = "Thompson sampling on J, Beta posteriors (Chapelle-Li 2011)"
    parameters: ClassVar[tuple[Parameter, ...]] = ()
    arrays: ClassVar[dict[str, str]] = {
        "p": "action",
        "reliability": "action",
        "mean": "action",
        "weight": "action",
        # the top stage's posteriors at the last choice (0 before the first; unused at the bottom)
        "choice_a": "action",
        "choice_b": "action",
        "choice_cost": "action",
    }
    uniforms_per_choice: int = 1  # set per stage by attach()
    top: bool = False
    depth: int = 1
    #: the inputs of the reported probabilities when last computed, and whether an observation
    #: or a choice may have changed them since (a restored state is current: the learner
    #: computes the probabilities before it saves)
    _used: tuple[np.ndarray, ...] | None = None
    _dirty: bool = True

    @property
    def reported(self) -> np.ndarray:
        """The automata whose reported probabilities this scheme computes (several actions)."""
        return self.automata[self.stage.actions[self.automata] > 1]

    def attach(self, program: Any) -> None:
        """One uniform per action, at the top stage one per action and event position."""
        self.top = program is not None and program.top is self.stage
        self.program = program
        depth = program.top_event_automata.shape[-1] if self.top else 1
        self.depth = max(1, int(depth))
        self.uniforms_per_choice = self.stage.width * self.depth
        self._used = None

    def _posterior(self, state: State, runs: Index, automata: Index) -> tuple[Any, Any]:
        st = self.stage
        m = state["weight"][runs, automata] + st.confidence[automata]
        return posterior(state["reliability"][runs, automata], m)

    def initial(self, runs: int) -> State:
        st = self.stage
        shape = (runs, st.size, st.width)
        base = Thesis(st).initial(runs)
        state = {
            "p": np.broadcast_to(st.initial, shape).copy(),
            "reliability": base["reliability"],
            "mean": base["mean"],
            "weight": np.zeros(shape),
            "choice_a": np.zeros(shape),
            "choice_b": np.zeros(shape),
            "choice_cost": np.zeros(shape),
        }
        self._used = None
        self.probabilities(state)
        return state

    def _inputs(self, state: State, aa: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The posteriors (a, b) and costs the reported probabilities of ``aa`` depend on."""
        if self.top:
            return state["choice_a"][:, aa], state["choice_b"][:, aa], state["choice_cost"][:, aa]
        st = self.stage
        a, b = posterior(state["reliability"][:, aa], state["weight"][:, aa] + st.confidence[aa])
        return a, b, np.broadcast_to(st.cost[aa], a.shape)

    def probabilities(self, state: State) -> np.ndarray:
        """The least-J probabilities, recomputed for the automata whose inputs changed."""
        reported = self.reported
        if not reported.size or (self._used is not None and not self._dirty):
            return state["p"]
        a, b, c = self._inputs(state, reported)
        used = self._used
        if used is None or used[0].shape != a.shape:
            changed = np.ones(a.shape[:2], dtype=bool)
        else:
            changed = ((a != used[0]) | (b != used[1]) | (c != used[2])).any(axis=-1)
        if self.top:
            changed &= (a > 0).all(axis=-1, where=self.stage.mask[reported])  # chosen once
        if changed.any():
            runs, k = np.nonzero(changed)
            aut = reported[k]
            state["p"][runs, aut] = least_j_probabilities(
                a[runs, k], b[runs, k], c[runs, k], self.stage.mask[aut])
        self._used = (a.copy(), b.copy(), np.array(c))
        self._dirty = False
        return state["p"]

    def reliabilities(self, state: State) -> np.ndarray:
        return state["reliability"]

    def choose(self, state: State, runs: Index, automata: Index, u: Uniforms, context: Any) -> Any:
        """Least sampled J; hierarchical sampling of the events at the top (indirect)."""
        st = self.stage
        one = np.ndim(automata) == 0
        rr = np.atleast_1d(np.asarray(runs))
        aa = np.atleast_1d(np.asarray(automata))
        several = st.actions[aa] > 1  # an automaton with one action has nothing to sample
        out = np.zeros(len(aa), dtype=np.int64)
        if several.all():
            out = self._choose(state, rr, aa, np.asarray(u, dtype=float), context)
        elif several.any():
            w = np.flatnonzero(several)
            uu = np.asarray(u, dtype=float).reshape(len(aa), -1)[w]
            out[w] = self._choose(state, rr[w], aa[w], uu, context)
        return int(out[0]) if one else out

    def _choose(self, state: State, rr: np.ndarray, aa: np.ndarray, u: np.ndarray,
                context: Any) -> np.ndarray:
        st = self.stage
        uu = u.reshape(len(aa), st.width, self.depth)
        mask = st.mask[aa]
        a, b = self._posterior(state, rr, aa)
        if not self.top:
            r_own = sample_reliability(a, b, uu[..., 0], mask)
            j = np.where(mask, est.cost_function(r_own, st.cost[aa]), np.inf)
            return np.argmin(j, axis=-1)  # type: ignore[no-any-return]
        prog = self.program
        direct = prog.direct[aa][:, None]
        r_e, c_e = context.event_estimates(rr)  # (n, A_bottom) by (5.1)/(5.2)
        idx = prog.top_event_automata[aa]  # (n, K, L)
        valid = idx >= 0
        safe = np.where(valid, idx, 0)
        rows = np.arange(len(aa))[:, None, None]
        cost = np.where(valid, c_e[rows, safe], 0.0).sum(axis=-1)
        if direct.all():
            r_tilde = sample_reliability(a, b, uu[..., 0], mask)
            pa, pb = a, b
        else:
            bottom = context.bottom
            m_e = (bottom.state["observations"][rr] + bottom.stage.confidence).sum(axis=-1)
            ea, eb = posterior(r_e[rows, safe], m_e[rows, safe])
            r_ev = sample_reliability(ea, eb, uu, valid & mask[..., None])
            has = valid.any(axis=-1)
            empty = prog.empty_reliability[aa][:, None]
            r_prod = np.where(has, r_ev.prod(axis=-1), empty)
            r_tilde = (np.where(direct, sample_reliability(a, b, uu[..., 0], direct & mask),
                                r_prod)
                       if direct.any() else r_prod)
            # the posterior the reported probability uses: moment-matched to the events' product
            mean_e = ea / (ea + eb)
            second_e = ea * (ea + 1) / ((ea + eb) * (ea + eb + 1))
            mean = np.where(has, np.where(valid, mean_e, 1.0).prod(-1), empty)
            second = np.where(has, np.where(valid, second_e, 1.0).prod(-1), mean**2)
            pa, pb = moment_beta(mean, second)
            pa, pb = np.where(direct, a, pa), np.where(direct, b, pb)
        j = np.where(mask, est.cost_function(r_tilde, cost), np.inf)
        state["choice_a"][rr, aa] = np.where(mask, pa, 1.0)
        state["choice_b"][rr, aa] = np.where(mask, pb, 1.0)
        state["choice_cost"][rr, aa] = np.where(mask, cost, 0.0)
        self._dirty = True
        return np.argmin(j, axis=-1)  # type: ignore[no-any-return]

    def observe(
        self, state: State, runs: Index, automata: Index, actions: Index, y: Values, n: Any
    ) -> None:
        """The thesis's estimators, and the (discounted) observation counts."""
        st = self.stage
        Thesis.observe(self, state, runs, automata, actions, y, n)  # type: ignore[arg-type]
        self._dirty = True
        g = st.forgetting_probability[automata]
        w = state["weight"][runs, automata] * (np.asarray(g)[..., None] if np.ndim(g) else g)
        state["weight"][runs, automata] = w + (
            np.arange(st.width) == np.asarray(actions)[..., None]
        )

    def reinforce(
        self, state: State, runs: Index, automata: Index, actions: Index, j: np.ndarray, k: Any
    ) -> None:
        """Nothing: the samples need only the posteriors, which :meth:`observe` updates (the
        reported probabilities follow them when read)."""
        return None
