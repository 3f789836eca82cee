"""The learning-scheme interface, shared by the lockstep simulation and the learner.

The two-stage hierarchy (:mod:`hgdl.runtime.hlsa`) decides *when* an automaton learns and *what
its actions are worth*: the bottom stage after each event with J of (5.19), the top stage after
the task with J propagated by (5.1)-(5.5) (or from its own estimate under direct
reinforcement).  A :class:`Scheme` decides *how*: which per-automaton arrays it keeps, how many
uniforms one choice consumes, how it chooses, how it takes in an observed outcome, how it
updates from the actions' J, and what it reports as each action's probability and reliability
(for the results, the entropies, the optimality report and the learner's snapshot).

State is a dict of arrays, runs first: the hierarchy's counts (``observations`` (runs, A, K)
and ``updates`` (runs, A), which every scheme can read and none writes) and the arrays the
scheme declares in :attr:`Scheme.arrays` (created by :meth:`Scheme.initial`).  The learner's
state file serializes them by name.

Methods take ``runs`` and automaton / action indices either as equal-length integer arrays
(many runs at once, each run at most once per call) or as plain integers (one run, on-line use).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar, Protocol

import numpy as np

from hgdl.records import frozen

#: run / automaton / action indices: equal-length integer arrays, or plain integers (one run)
Index = np.ndarray | int
#: outcomes: an array (many runs) or a float (one run)
Values = np.ndarray | float
#: the uniforms of one choice: an array (many runs, or several per choice), a float (one run,
#: one per choice), or None (a scheme that draws none)
Uniforms = np.ndarray | float | None
#: a stage's learning state: array name -> array (runs first)
State = dict[str, np.ndarray]

#: the hierarchy's counts, present in every state and written by the hierarchy only
COUNTS = ("observations", "updates")


@frozen
class Parameter:
    """A parameter a scheme declares: its name, default and open/closed range."""

    name: str
    default: float
    low: float = -math.inf
    high: float = math.inf
    low_inclusive: bool = True
    high_inclusive: bool = True
    doc: str = ""

    def problem(self, value: float) -> str | None:
        """Why ``value`` is not allowed (None if it is)."""
        below = value < self.low or (value == self.low and not self.low_inclusive)
        above = value > self.high or (value == self.high and not self.high_inclusive)
        if not (below or above):
            return None
        lo = "[" if self.low_inclusive else "("
        hi = "]" if self.high_inclusive else ")"
        return f"must be in {lo}{self.low:g}, {self.high:g}{hi}, not {value:g}"


class StageArrays(Protocol):
    """What a scheme reads of its compiled stage (:class:`hgdl.runtime.program.Stage`)."""

    @property
    def mask(self) -> np.ndarray: ...  # (A, K) bool: real actions

    @property
    def cost(self) -> np.ndarray: ...  # (A, K) normalized costs (0 at the top stage)

    @property
    def initial(self) -> np.ndarray: ...  # (A, K) p(0)

    @property
    def prior(self) -> np.ndarray: ...  # (A, K) R0 of (6.10)

    @property
    def confidence(self) -> np.ndarray: ...  # (A, K) W of (6.10)

    @property
    def forgetting_reliability(self) -> np.ndarray: ...  # (A,)

    @property
    def forgetting_probability(self) -> np.ndarray: ...  # (A,)

    @property
    def acceleration(self) -> np.ndarray: ...  # (A,) bool: Fu's acceleration

    @property
    def actions(self) -> np.ndarray: ...  # (A,) number of real actions

    @property
    def accelerates(self) -> bool: ...

    @property
    def size(self) -> int: ...

    @property
    def width(self) -> int: ...


class Scheme(ABC):
    """One learning scheme bound to one stage, with its parameters' values.

    Subclasses set :attr:`name`, :attr:`title`, :attr:`parameters`, :attr:`arrays` and
    :attr:`uniforms_per_choice`, and implement the methods below.  A scheme touches only the
    automata the hierarchy hands it, so several schemes can share one stage's state.
    """

    #: the name the language accepts (``scheme NAME``)
    name: ClassVar[str]
    #: one line for ``hgdl check`` and the docs
    title: ClassVar[str]
    #: the parameters it accepts (``scheme NAME { key value ... }``)
    parameters: ClassVar[tuple[Parameter, ...]] = ()
    #: the arrays it keeps: name -> per-action (``"action"``, (runs, A, K)) or per-automaton
    #: (``"automaton"``, (runs, A))
    arrays: ClassVar[Mapping[str, str]] = {}
    #: uniforms in [0, 1) one choice consumes (0: a deterministic choice); a scheme may set it
    #: per stage in :meth:`attach`
    uniforms_per_choice: int = 1
    #: whether the methods also accept, in place of the state, one run's view of it on Python
    #: floats (:class:`hgdl.schemes.one_run.OneRunState`; ``runs`` 0, automata and actions plain
    #: integers, ``j`` a list of the automaton's real actions): the on-line learner's fast path.
    #: Where :meth:`probabilities` and :meth:`reliabilities` return one of the view's own flat
    #: arrays, the hierarchy reads it in place (else it asks at each reading).  A scheme without
    #: it runs in the learner on arrays of one run, through the same methods (slower, same
    #: results).
    one_run: ClassVar[bool] = False
    #: whether ``forgetting { algorithm / production }`` means something to the scheme (a
    #: machine that sets it for a scheme that does not is refused)
    forgets_probabilities: ClassVar[bool] = True
    #: whether :meth:`reinforce` reads the actions' J it is given (a scheme whose update needs
    #: none is handed None, and the hierarchy skips computing it)
    reinforced_by_cost_function: ClassVar[bool] = True

    def __init__(self, stage: StageArrays, values: Mapping[str, float] | None = None) -> None:
        self.stage = stage
        given = dict(values or {})
        self.values = {p.name: float(given.pop(p.name, p.default)) for p in self.parameters}
        if given:
            raise ValueError(f"scheme {self.name} has no parameter {', '.join(given)}")
        #: the automata of the stage this scheme serves (set by the hierarchy before
        #: :meth:`attach` when several schemes share the stage)
        self.automata: np.ndarray = np.arange(stage.size)

    def attach(self, program: Any) -> None:
        """Called once with the compiled program before :meth:`initial` (default: nothing)."""
        return None

    @abstractmethod
    def initial(self, runs: int) -> State:
        """The declared arrays before any update, for every automaton of the stage."""

    @abstractmethod
    def probabilities(self, state: State) -> np.ndarray:
        """Each action's probability of being chosen now, (runs, A, K), summing to 1."""

    @abstractmethod
    def reliabilities(self, state: State) -> np.ndarray:
        """Each action's reliability estimate R^, (runs, A, K), in [0, 1]."""

    @abstractmethod
    def choose(
        self, state: State, runs: Index, automata: Index, u: Uniforms, context: Any
    ) -> Any:
        """One action per (run, automaton); ``u`` holds :attr:`uniforms_per_choice` uniforms per
        row (a vector when it is 1, shape (n, m) when m > 1, None when 0); ``context`` is the
        hierarchy (for schemes whose choice needs the other stage)."""

    @abstractmethod
    def observe(
        self, state: State, runs: Index, automata: Index, actions: Index, y: Values, n: Any
    ) -> None:
        """Take in the outcome ``y`` of the applied actions, of which ``n`` were seen before."""

    @abstractmethod
    def reinforce(
        self, state: State, runs: Index, automata: Index, actions: Index, j: np.ndarray, k: Any
    ) -> None:
        """Update whole automata from their actions' J (shape (n, K); None where
        :attr:`reinforced_by_cost_function` is false); ``actions`` were applied; ``k`` is the
        number of updates each automaton had before."""

    def problem(self, state: State, automata: np.ndarray) -> str | None:
        """Why a restored ``state`` is not a state of this scheme on ``automata`` (or None)."""
        p = self.probabilities(state)[:, automata]
        mask = self.stage.mask[automata]
        if np.any(p < -1e-12) or np.any(p > 1 + 1e-12):
            return "probabilities outside [0, 1]"
        if np.any(np.abs(np.where(mask, p, 0).sum(axis=-1) - 1) > 1e-9):
            return "probabilities do not sum to 1"
        r = self.reliabilities(state)[:, automata]
        if np.any(r < -1e-12) or np.any(r > 1 + 1e-12):
            return "reliability estimates outside [0, 1]"
        return None
