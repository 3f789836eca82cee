"""How the true environment state evolves over task runs: fixed, scheduled switches, Markov chains.

The state of every sample function is an array of value indices, shape (runs, V), one column per
state variable (Def. 3.1.2: the transition x(n+1) = H(x(n), ...)).  Before task run n (0-based):

1. each Markov chain moves its variable by one transition (for n > 0), using one uniform per run;
2. each scheduled switch ``at n: variable = value`` is applied.
"""

from __future__ import annotations

import numpy as np

from hgdl.runtime.program import Program


class StateDynamics:
    """The true-state process of a compiled program, vectorized over runs."""

    def __init__(self, program: Program) -> None:
        self.program = program
        var_index = {name: i for i, name in enumerate(program.variables)}
        self.switches: dict[int, list[tuple[int, int]]] = {}
        for sw in program.schedule:
            v = var_index[sw.variable]
            self.switches.setdefault(sw.iteration, []).append(
                (v, program.values[v].index(sw.value))
            )
        #: each chain's variable and the columns of its cumulative transition matrix but the
        #: last (1.0, never below a uniform in [0, 1)), one value per state moved from
        self.chains: list[tuple[int, tuple[np.ndarray, ...]]] = []
        for chain in program.chains:
            v = var_index[chain.variable]
            cdf = np.cumsum(np.asarray(chain.matrix, dtype=float), axis=1)
            cdf[:, -1] = 1.0
            self.chains.append((v, tuple(np.ascontiguousarray(c) for c in cdf.T[:-1])))

    @property
    def uniforms_per_task(self) -> int:
        """How many uniforms per run one call of :meth:`advance` consumes."""
        return len(self.chains)

    def initial(self, runs: int) -> np.ndarray:
        """The initial state of every run, shape (runs, V)."""
        return np.broadcast_to(
            self.program.initial_state, (runs, len(self.program.variables))
        ).copy()

    def advance(self, state: np.ndarray, iteration: int, u: np.ndarray) -> np.ndarray:
        """The true state for task run ``iteration``, given the previous one (modified in place).

        Args:
            state: (runs, V) value indices before this task run.
            iteration: the task run about to start (0-based).
            u: (runs, uniforms_per_task) uniforms in [0, 1).
        """
        if iteration > 0:
            for c, (v, columns) in enumerate(self.chains):
                # the next value: how many of the current row's cumulative probabilities are
                # at most the uniform (the last, 1.0, never is)
                current, uniform = state[:, v], u[:, c]
                count = np.zeros(len(state), dtype=np.int64)
                for column in columns:
                    count += column[current] <= uniform
                state[:, v] = count
        for v, value in self.switches.get(iteration, ()):
            state[:, v] = value
        return state
