"""Where each uniform of a task run comes from: a head of fixed positions, then an overflow stream.

Every task run of run ``r`` reads one row of :attr:`Layout.size` uniforms from the run's choice
stream (:func:`hgdl.runtime.streams.choice_generator`), drawn in blocks of task runs.  The row
holds, in this order: the choices of the first :attr:`Layout.derivation` derivation steps (step 4,
``top`` uniforms each), the algorithm choices of the first :attr:`Layout.positions` task positions
(step 5(a), ``bottom`` each), their table outcomes (one each), the Markov chains' steps, and the
command process's uniform.

The head covers the first ``min(bound, HEAD)`` derivation steps and every position they can
derive (``min(longest task, steps x longest production)``), so a machine whose derivations have
at most :data:`HEAD` steps (every example and scenario hgdl ships, and every grammar that is not
recursive or has a ``bound`` of at most 64) lays its uniforms out exactly as if all were in the
head.  A recursive grammar with a large ``bound`` is not laid out for the bound: its rows hold
:data:`HEAD` steps, and a derivation that does go beyond them draws the rest from the run's
overflow stream
(:func:`hgdl.runtime.streams.overflow_generator`), in the order the run needs them: ``top``
uniforms at each derivation step past the head, then, once the task is derived, ``bottom + 1``
uniforms (the choice, then the outcome) for each of its positions past the head, whether or not
an abort leaves them unexecuted.  What a run draws depends on its own trajectory only, so the
results stay the same whatever the batching or ``--jobs``, and a shorter simulation is a prefix
of a longer one.
"""

from __future__ import annotations

from dataclasses import field

import numpy as np

from hgdl.model.cost import HEAD, head_layout, task_width
from hgdl.records import record
from hgdl.runtime.streams import overflow_generator

__all__ = ["HEAD", "Layout", "Overflow", "TaskUniforms", "pick", "task_width", "widened"]


@record
class Layout:
    """Where each uniform of one task run sits in a run's row: the derivation's choices
    (``top`` uniforms each), the events' choices (``bottom`` each), their outcomes, the chains.

    ``top`` and ``bottom`` are the stages' schemes' uniforms per choice (1 for the thesis's).
    ``derivation`` and ``positions`` are the steps and positions of the head;
    ``steps`` and ``length`` the grammar's bound and longest task (at least the head's; the
    same for every machine within :data:`HEAD`).
    """

    derivation: int
    positions: int
    chains: int
    top: int = 1
    bottom: int = 1
    issue: int = 0  # the command process's uniform (hgdl.runtime.commands), last
    steps: int = field(default=-1)
    length: int = field(default=-1)

    def __post_init__(self) -> None:
        self.steps = max(self.steps, self.derivation)
        self.length = max(self.length, self.positions)

    @classmethod
    def of(cls, steps: int, length: int, chains: int, top: int = 1, bottom: int = 1,
           issue: int = 0, production: int = 1) -> Layout:
        """The layout of a grammar of at most ``steps`` derivation steps, ``length`` events and
        ``production`` events per production: the first :data:`HEAD` steps, and every position
        they can derive."""
        derivation, positions = head_layout(steps, length, production)
        return cls(derivation, positions, chains, top, bottom, issue, steps, length)

    @property
    def overflows(self) -> bool:
        """Whether a derivation may go beyond the head (then :class:`Overflow` supplies it)."""
        return self.steps > self.derivation or self.length > self.positions

    @property
    def size(self) -> int:
        return (self.derivation * self.top + self.positions * (self.bottom + 1) + self.chains
                + self.issue)

    def issue_choice(self) -> int | slice | None:
        return self._slot(self.size - self.issue, self.issue)

    @staticmethod
    def _slot(start: int, width: int) -> int | slice | None:
        if width == 1:
            return start
        return None if width == 0 else slice(start, start + width)

    def production_choice(self, d: int) -> int | slice | None:
        return self._slot(d * self.top, self.top)

    def choice(self, l: int) -> int | slice | None:
        return self._slot(self.derivation * self.top + l * self.bottom, self.bottom)

    def outcome(self, l: int) -> int:
        return self.derivation * self.top + self.positions * self.bottom + l

    def chain(self) -> slice:
        start = self.derivation * self.top + self.positions * (self.bottom + 1)
        return slice(start, start + self.chains)


def pick(u: np.ndarray, rows: np.ndarray, where: int | slice | None) -> np.ndarray | None:
    """The uniforms of one choice for ``rows`` (None for a scheme that draws none)."""
    return None if where is None else u[rows, where]


def widened(rows: np.ndarray, width: int) -> np.ndarray:
    """``rows`` (n, w) padded with -1 to ``width`` columns."""
    out = np.full((rows.shape[0], width), -1, dtype=rows.dtype)
    out[:, : rows.shape[1]] = rows
    return out


class Overflow:
    """The overflow streams of a group of runs, each opened the first time its run needs it."""

    def __init__(self, seed: int, run_ids: np.ndarray) -> None:
        self.seed = seed
        self.run_ids = run_ids
        self._generators: dict[int, np.random.Generator] = {}

    def draw(self, rows: np.ndarray, count: int) -> np.ndarray:
        """(len(rows), count): the next ``count`` uniforms of each row's run, in row order."""
        out = np.empty((len(rows), count))
        for i, row in enumerate(rows.tolist()):
            g = self._generators.get(row)
            if g is None:
                g = self._generators[row] = overflow_generator(self.seed, int(self.run_ids[row]))
            out[i] = g.random(count)
        return out


def _width(values: np.ndarray, width: int) -> np.ndarray | None:
    """``values`` (rows, width) as one choice's uniforms: (rows,) for one, None for none."""
    if width == 0:
        return None
    return values[:, 0] if width == 1 else values


class TaskUniforms:
    """One task run's uniforms for a group of runs: the rows ``u`` (n, layout.size), and past
    the head, the overflow streams (see the module docstring for the order)."""

    def __init__(self, u: np.ndarray, layout: Layout, overflow: Overflow) -> None:
        self.u = u
        self.layout = layout
        self.overflow = overflow
        self._tail: np.ndarray | None = None  # (n, positions past the head, bottom + 1)

    def production(self, rows: np.ndarray, d: int) -> np.ndarray | None:
        """The uniforms of derivation step ``d`` for ``rows``."""
        lay = self.layout
        if d < lay.derivation:
            return pick(self.u, rows, lay.production_choice(d))
        return _width(self.overflow.draw(rows, lay.top), lay.top) if lay.top else None

    def derived(self, lengths: np.ndarray) -> None:
        """The task is derived (``lengths`` (n,)): draw the positions past the head."""
        lay = self.layout
        past = lengths - lay.positions
        if not lay.overflows or past.max(initial=0) <= 0:
            return
        per = lay.bottom + 1
        tail = np.zeros((len(lengths), int(past.max()), per))
        for row in np.flatnonzero(past > 0):
            tail[row, : past[row]] = self.overflow.draw(np.array([row]), past[row] * per)[
                0].reshape(-1, per)
        self._tail = tail

    def choice(self, rows: np.ndarray, l: int) -> np.ndarray | None:
        """The uniforms of the algorithm choice at position ``l`` for ``rows``."""
        lay = self.layout
        if l < lay.positions:
            return pick(self.u, rows, lay.choice(l))
        assert self._tail is not None
        return _width(self._tail[rows, l - lay.positions, : lay.bottom], lay.bottom)

    def outcome(self, rows: np.ndarray, l: int) -> np.ndarray:
        """The uniform of the table outcome at position ``l`` for ``rows``."""
        lay = self.layout
        if l < lay.positions:
            return self.u[rows, lay.outcome(l)]
        assert self._tail is not None
        return self._tail[rows, l - lay.positions, lay.bottom]
