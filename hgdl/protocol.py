"""How Python implementations of primitive algorithms and world models plug into hgdl.

An algorithm's ``implementation`` in a ``.hgd`` file names a callable by import path
(``package.module:function``) with keyword parameters from the file.  Two forms are accepted:

**Batched** (fast; mark it with :func:`batched`)::

    @hgdl.batched
    def computed_torque(batch: Batch, *, kp: float, kv: float) -> Mapping[str, ArrayLike]:
        ...  # one call for every run that chose this algorithm in this task run

It receives the :class:`Batch` of runs that chose it and returns, for each output the event
declares, an array of shape ``(len(batch),)`` in SI units.

**Per run** (simple)::

    def my_algorithm(run: Run, *, gain: float) -> Mapping[str, float]:
        ...

It receives one :class:`Run` and returns a mapping of output name to float.

In both forms the event's *specification* turns the outputs into success or failure; an output
that cannot be produced (a solver that did not converge, a result outside the model's valid range)
is returned as ``nan``: the specification then fails and the runtime counts the case as an
*invalid output* of that algorithm.  Randomness must come only from the run's own generator
(``run.rng`` / ``batch.rngs[i]``), so results do not depend on how runs are batched.

A **world model** (``world package.module:Class(key = value, ...)``) is built once per sample
function as ``Class(**parameters)``.  It holds what the events of one sample function share (the
thesis's global variables).  Optional hooks, called by the runtime when they exist:

* ``begin_task(state: Mapping[str, str], rng: numpy.random.Generator) -> None`` before each task
  run, with the *true* environment state (e.g. ``{"lights": "off"}``);
* ``task_verdict() -> bool | None`` after the task: a task-level monitor's verdict for direct
  reinforcement (None: use "every event met its specification");
* ``features() -> Mapping[str, float]`` before each task run, read by the triggers of the
  command process.

A simulation calls these for every run before every task run.  A world model class may also
define their batched forms, called once per task run for all the runs of a process instead
(``begin_tasks(batch: Batch)`` and ``features_of(batch: Batch) -> Mapping[str, ArrayLike]``,
classmethods; see :mod:`hgdl.runtime.world_hooks` for when they are used).

A world model class whose instances share no mutable state with instances of other groups of
runs (no module globals or class attributes that its hooks change; what worlds that begin
their task runs together share belongs to them) may declare so in its own namespace::

    class MyWorld:
        __hgdl_thread_safe__ = True

Then a table-driven machine with that world model (no implementation, no monitor) may run its
groups of runs on threads of one process (:mod:`hgdl.runtime.threads`), each group with its own
worlds, called from that group's thread only.  The declaration is not inherited: a subclass that
keeps the promise declares it again (:func:`is_thread_safe`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

from hgdl.records import frozen

if TYPE_CHECKING:
    import numpy as np

F = TypeVar("F", bound=Callable[..., Any])

BATCHED_ATTRIBUTE = "__hgdl_batched__"


def batched(function: F) -> F:
    """Mark ``function`` as a batched implementation: it takes a whole :class:`Batch` per call."""
    setattr(function, BATCHED_ATTRIBUTE, True)
    return function


def is_batched(function: Callable[..., Any]) -> bool:
    """True when ``function`` was marked with :func:`batched`."""
    return bool(getattr(function, BATCHED_ATTRIBUTE, False))


THREAD_SAFE_ATTRIBUTE = "__hgdl_thread_safe__"


def is_thread_safe(factory: Callable[..., Any]) -> bool:
    """True when the world model ``factory`` (a class) declares ``__hgdl_thread_safe__ = True``
    in its own namespace (module docstring)."""
    return getattr(factory, "__dict__", {}).get(THREAD_SAFE_ATTRIBUTE) is True


@frozen
class Run:
    """One sample function's view when it executes an algorithm.

    Attributes:
        index: the sample function's index (0-based).
        iteration: the task run (0-based).
        world: the run's world model (None if the machine declares none).
        rng: the run's own random generator for plant noise.
        state: the true environment state, variable -> value.
    """

    index: int
    iteration: int
    world: Any
    rng: np.random.Generator
    state: Mapping[str, str]


@frozen
class Batch:
    """The runs that chose one algorithm in one task run.

    Attributes:
        runs: indices of the sample functions, shape ``(b,)``, increasing.
        iteration: the task run (0-based).
        worlds: each run's world model (entries None if the machine declares none).
        rngs: each run's own random generator (a sequence - index it, iterate it, take its
            len; not necessarily a tuple: a world model's batched hooks get one whose
            generators are made when one is first read).
        states: each run's true environment state.
    """

    runs: np.ndarray
    iteration: int
    worlds: tuple[Any, ...]
    rngs: Sequence[np.random.Generator]
    states: tuple[Mapping[str, str], ...]

    def __len__(self) -> int:
        return len(self.runs)

    def __iter__(self):  # type: ignore[no-untyped-def]
        for i in range(len(self.runs)):
            yield self.run(i)

    def run(self, i: int) -> Run:
        """The i-th member of the batch as a :class:`Run`."""
        return Run(int(self.runs[i]), self.iteration, self.worlds[i], self.rngs[i], self.states[i])
