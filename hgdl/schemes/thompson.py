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
``choice_b`` and ``choice_cost``.  It is computed when read (:meth:`Thompson.probabilities`;
:meth:`Thompson.current` for the bottom automata whose estimates (5.1)/(5.2) the top stage's
choices read), for the rows whose inputs changed since their last computation, never by a
bottom choice or an update: learning itself needs only the samples and those estimates.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from hgdl.schemes.base import Index, Parameter, Scheme, State, Uniforms, Values
from hgdl.schemes.least_j import Rows, real_least_j
from hgdl.schemes.one_run import leading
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
    at = np.nonzero(where)
    out[at] = betaincinv(a[at], b[at], u[at])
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
    #: its update needs no J (:meth:`reinforce` does nothing): the hierarchy skips computing it
    reinforced_by_cost_function: ClassVar[bool] = False
    uniforms_per_choice: int = 1  # set per stage by attach()
    top: bool = False
    depth: int = 1
    #: the state arrays the reported probabilities are a function of, and copies of them as
    #: they were when each row's probabilities were last computed (None: compute every row);
    #: whether an observation or a choice may have changed them since the last reading of all
    #: (a restored state is current: the learner computes the probabilities before it saves)
    _inputs: tuple[str, ...] = ("reliability", "weight")
    _seen: tuple[np.ndarray, ...] | None = None
    _dirty: bool = True

    @property
    def reported(self) -> np.ndarray:
        """The automata whose reported probabilities this scheme computes (several actions)."""
        return self.automata[self.stage.actions[self.automata] > 1]

    def attach(self, program: Any) -> None:
        """One uniform per action, at the top stage one per action and event position; the
        index tables of the choices and of the reported probabilities."""
        st = self.stage
        self.top = program is not None and program.top is self.stage
        self.program = program
        depth = program.top_event_automata.shape[-1] if self.top else 1
        self.depth = max(1, int(depth))
        self.uniforms_per_choice = st.width * self.depth
        self._inputs = ("choice_a", "choice_b", "choice_cost") if self.top else (
            "reliability", "weight")
        self._seen = None
        #: per automaton its real slots first, in order (the first ``actions`` columns)
        self._slots = np.argsort(~st.mask, axis=-1, kind="stable")
        #: whether the real slots are the leading ones (then slices replace the gathers)
        self._leading = leading(st)
        if self.top:
            idx = program.top_event_automata
            self._valid = idx >= 0  # (A, K, L) the event positions of each production
            self._safe = np.where(self._valid, idx, 0)
            self._has = self._valid.any(axis=-1)
            # the bottom automata whose estimates (5.1)/(5.2) this scheme's choices read
            choosing = self.reported
            fed = np.unique(idx[choosing][self._valid[choosing]])
            self._fed = fed[program.bottom.actions[fed] > 1]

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
        self._seen = None
        self.probabilities(state)
        return state

    # ------------------------------------------------------------------ reported probabilities
    def probabilities(self, state: State) -> np.ndarray:
        """The least-J probabilities, recomputed for the automata whose inputs changed."""
        reported = self.reported
        if not reported.size or (self._seen is not None and not self._dirty):
            return state["p"]
        seen = self._seen
        runs = state[self._inputs[0]].shape[0]
        if seen is None or seen[0].shape != state[self._inputs[0]].shape:
            self._seen = tuple(state[key].copy() for key in self._inputs)
            changed = np.ones((runs, len(reported)), dtype=bool)
        else:
            changed = self._changed(state, slice(None), reported)
        if self.top:
            changed &= self._chosen(state, slice(None), reported)
        if changed.any():
            r, k = np.nonzero(changed)
            self._compute(state, r, reported[k])
        self._dirty = False
        return state["p"]

    def current(self, state: State, runs: np.ndarray, automata: np.ndarray) -> None:
        """Bring the reported probabilities of the rows (runs, automata) (index arrays that
        broadcast together; rows of several actions, none twice) up to date."""
        if self._seen is None or self._seen[0].shape != state[self._inputs[0]].shape:
            self.probabilities(state)
            return
        if not self._dirty:
            return
        changed = self._changed(state, runs, automata)
        if self.top:
            changed &= self._chosen(state, runs, automata)
        if changed.any():
            w = np.nonzero(changed)
            shape = changed.shape
            self._compute(state, np.broadcast_to(runs, shape)[w],
                          np.broadcast_to(automata, shape)[w])

    def _changed(self, state: State, runs: Any, automata: np.ndarray) -> np.ndarray:
        """Where the inputs of the rows differ from those of their last computation."""
        assert self._seen is not None
        at = (runs, automata)
        diff = None
        for key, seen in zip(self._inputs, self._seen, strict=True):
            d = state[key][at] != seen[at]
            diff = d if diff is None else (diff | d)
        assert diff is not None
        return diff.any(axis=-1)  # type: ignore[no-any-return]

    def _chosen(self, state: State, runs: Any, automata: np.ndarray) -> np.ndarray:
        """Top stage: the rows whose automaton has chosen once (posteriors recorded)."""
        return (state["choice_a"][runs, automata] > 0).all(  # type: ignore[no-any-return]
            axis=-1, where=self.stage.mask[automata])

    def _compute(self, state: State, runs: np.ndarray, automata: np.ndarray) -> None:
        """The least-J probabilities of rows (runs[i], automata[i]), several actions each and
        none twice, written to ``p``; their inputs recorded as seen."""
        st = self.stage
        real = st.actions[automata]
        counts = np.unique(real)
        places: list[tuple[np.ndarray, ...]] = []
        groups: list[Rows] = []
        for r in counts:
            w = slice(None) if len(counts) == 1 else np.flatnonzero(real == r)
            rr, aa = runs[w], automata[w]
            at = (rr[:, None], aa[:, None], self._slots[aa, :r])
            places.append(at)
            groups.append(self._rows(state, at))
        p = state["p"]
        for place, values in zip(places, real_least_j(groups), strict=True):
            p[place] = values
        assert self._seen is not None
        for key, seen in zip(self._inputs, self._seen, strict=True):
            seen[runs, automata] = state[key][runs, automata]

    def _rows(self, state: State, at: tuple[np.ndarray, ...]) -> Rows:
        """The posteriors (a, b) and costs of the gathered real actions ``at``."""
        if self.top:
            return state["choice_a"][at], state["choice_b"][at], state["choice_cost"][at]
        st = self.stage
        a, b = posterior(state["reliability"][at], state["weight"][at] + st.confidence[at[1:]])
        return a, b, st.cost[at[1:]]

    def reliabilities(self, state: State) -> np.ndarray:
        return state["reliability"]

    # ------------------------------------------------------------------ choice
    def choose(self, state: State, runs: Index, automata: Index, u: Uniforms, context: Any) -> Any:
        """Least sampled J; hierarchical sampling of the events at the top (indirect)."""
        st = self.stage
        one = np.ndim(automata) == 0
        rr = np.atleast_1d(np.asarray(runs))
        aa = np.atleast_1d(np.asarray(automata))
        several = st.actions[aa] > 1  # an automaton with one action has nothing to sample
        choose = self._choose_top if self.top else self._choose_bottom
        if several.all():
            out = choose(state, rr, aa, np.asarray(u, dtype=float), context)
        else:
            out = np.zeros(len(aa), dtype=np.int64)
            if several.any():
                w = np.flatnonzero(several)
                uu = np.asarray(u, dtype=float).reshape(len(aa), -1)[w]
                out[w] = choose(state, rr[w], aa[w], uu, context)
        return int(out[0]) if one else out

    def _choose_bottom(self, state: State, rr: np.ndarray, aa: np.ndarray, u: np.ndarray,
                       context: Any) -> np.ndarray:
        """The action of least ``1 - R~ + C``, R~ sampled from each real action's posterior."""
        from scipy.special import betaincinv

        st = self.stage
        uu = u.reshape(len(aa), st.width)
        real = st.actions[aa]
        r = int(real[0])
        if self._leading and (real == r).all():  # the common case: one event's automata
            rel, w = state["reliability"], state["weight"]
            a, b = posterior(rel[rr, aa, :r], w[rr, aa, :r] + st.confidence[aa, :r])
            j = est.cost_function(betaincinv(a, b, uu[:, :r]), st.cost[aa, :r])
            return np.argmin(j, axis=-1)  # type: ignore[no-any-return]
        mask = st.mask[aa]
        a, b = self._posterior(state, rr, aa)
        r_own = sample_reliability(a, b, uu, mask)
        j = np.where(mask, est.cost_function(r_own, st.cost[aa]), np.inf)
        return np.argmin(j, axis=-1)  # type: ignore[no-any-return]

    def _event_rows(self, context: Any, rr: np.ndarray, safe: np.ndarray, valid: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(5.1)/(5.2) at the event positions ``safe`` (n, K, L) of runs ``rr``: R_e and C_e,
        and the events' observation counts plus confidences (the posteriors' m)."""
        bottom = context.bottom
        rows = rr[:, None, None]
        only = bottom.only
        if isinstance(only, Thompson):  # the probabilities this stage's choices read, only
            only.current(bottom.state, rr[:, None], self._fed[None, :])
            p = bottom.state["p"][rows, safe]
        else:
            p = bottom.probabilities()[rows, safe]
        r_e, c_e = est.event_estimates_of(p, bottom.reliabilities()[rows, safe],
                                          bottom.stage.cost[safe])
        m_e = (bottom.state["observations"][rows, safe] + bottom.stage.confidence[safe]
               ).sum(axis=-1)
        return r_e, c_e, m_e

    def _choose_top(self, state: State, rr: np.ndarray, aa: np.ndarray, u: np.ndarray,
                    context: Any) -> np.ndarray:
        """The production of least ``1 - R~ + C``: R~ the product (5.3) of its events' sampled
        reliabilities (indirect), or sampled from its own posterior (direct); C by (5.5)."""
        st = self.stage
        prog = self.program
        uu = u.reshape(len(aa), st.width, self.depth)
        mask = st.mask[aa]
        real = mask.all()
        direct = prog.direct[aa][:, None]
        some_direct = bool(direct.any())
        valid, safe = self._valid[aa], self._safe[aa]  # (n, K, L)
        r_e, c_e, m_e = self._event_rows(context, rr, safe, valid)
        cost = np.where(valid, c_e, 0.0).sum(axis=-1)
        if some_direct:
            a, b = self._posterior(state, rr, aa)
        if some_direct and direct.all():
            r_tilde = sample_reliability(a, b, uu[..., 0], mask)
            pa, pb = a, b
        else:
            ea, eb = posterior(r_e, m_e)
            r_ev = sample_reliability(ea, eb, uu, valid & mask[..., None])
            has = self._has[aa]
            empty = prog.empty_reliability[aa][:, None]
            r_prod = np.where(has, r_ev.prod(axis=-1), empty)
            r_tilde = (np.where(direct, sample_reliability(a, b, uu[..., 0], direct & mask),
                                r_prod)
                       if some_direct else r_prod)
            # the posterior the reported probability uses: moment-matched to the events' product
            total = ea + eb
            mean_e = ea / total
            second_e = ea * (ea + 1) / (total * (total + 1))
            mean = np.where(has, np.where(valid, mean_e, 1.0).prod(-1), empty)
            second = np.where(has, np.where(valid, second_e, 1.0).prod(-1), mean**2)
            pa, pb = moment_beta(mean, second)
            if some_direct:
                pa, pb = np.where(direct, a, pa), np.where(direct, b, pb)
        j = est.cost_function(r_tilde, cost)
        if real:
            state["choice_a"][rr, aa] = pa
            state["choice_b"][rr, aa] = pb
            state["choice_cost"][rr, aa] = cost
        else:
            j = np.where(mask, j, np.inf)
            state["choice_a"][rr, aa] = np.where(mask, pa, 1.0)
            state["choice_b"][rr, aa] = np.where(mask, pb, 1.0)
            state["choice_cost"][rr, aa] = np.where(mask, cost, 0.0)
        self._dirty = True
        return np.argmin(j, axis=-1)  # type: ignore[no-any-return]

    # ------------------------------------------------------------------ learning
    def observe(
        self, state: State, runs: Index, automata: Index, actions: Index, y: Values, n: Any
    ) -> None:
        """The thesis's estimators, and the (discounted) observation counts."""
        st = self.stage
        Thesis.observe(self, state, runs, automata, actions, y, n)  # type: ignore[arg-type]
        self._dirty = True
        g = st.forgetting_probability[automata]
        weight = state["weight"]
        if np.ndim(g):
            if (g != 1.0).any():  # N <- g N, then + 1 for the applied action (g = 1: exact)
                weight[runs, automata] = weight[runs, automata] * g[:, None]
        elif g != 1.0:
            weight[runs, automata] = weight[runs, automata] * g
        weight[runs, automata, actions] += 1.0

    def reinforce(
        self, state: State, runs: Index, automata: Index, actions: Index, j: Any, k: Any
    ) -> None:
        """Nothing: the samples need only the posteriors, which :meth:`observe` updates (the
        reported probabilities follow them when read)."""
        return None
