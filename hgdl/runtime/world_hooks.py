"""Calling the world models' hooks (:mod:`hgdl.protocol`) for every run of a lockstep group.

Every sample function has its own world model.  Before each task run the runtime calls its
``begin_task(state, rng)`` with the true environment state, and, when the commands have
triggers, reads its ``features()``.  A world model class may also define the *batched* forms
of these hooks, called once per task run for all the runs of a group instead of once per run:

* ``begin_tasks(batch: Batch) -> None`` (a classmethod): the same as
  ``batch.worlds[i].begin_task(batch.states[i], batch.rngs[i])`` for every i;
* ``features_of(batch: Batch) -> Mapping[str, ArrayLike]`` (a classmethod): every feature
  as an array of shape ``(len(batch),)``, the same values as each world's ``features()``.

A batched form is used when every world of the group is an instance of one class and the class
defines the batched form no less specifically than the per-run one (a subclass that overrides
only ``begin_task`` gets its own ``begin_task`` called per run).  The states a batched hook
receives are read-only mappings shared by the runs in the same state.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from hgdl.errors import HgdlRuntimeError
from hgdl.protocol import Batch
from hgdl.runtime import workers
from hgdl.runtime.program import Program
from hgdl.runtime.streams import as_sequence

#: per-run hook -> its batched form
BATCHED_FORMS = {"begin_task": "begin_tasks", "features": "features_of"}


def _defining_class(cls: type, name: str) -> type | None:
    """The class of ``cls``'s MRO whose own namespace defines ``name``."""
    return next((k for k in cls.__mro__ if name in vars(k)), None)


def batched_form(worlds: list[Any], hook: str) -> Callable[[Batch], Any] | None:
    """The batched form of ``hook`` shared by every world of ``worlds``, or None (module
    docstring: one class, which defines the batched form no less specifically)."""
    if not worlds or any(type(w) is not type(worlds[0]) for w in worlds):
        return None
    return class_form(type(worlds[0]), hook)


def class_form(cls: type, hook: str) -> Callable[[Batch], Any] | None:
    """The batched form of ``hook`` of class ``cls``'s instances, or None (module docstring:
    the class defines it no less specifically than ``hook``)."""
    batched = BATCHED_FORMS[hook]
    owner = _defining_class(cls, batched)
    if owner is None:
        return None
    single = _defining_class(cls, hook)
    if single is not None and not issubclass(owner, single):
        return None
    found = getattr(cls, batched)
    return found if callable(found) else None


def hands_generators(factory: Callable[..., Any]) -> bool:
    """Whether world models built by ``factory`` are handed their plant generators at every
    task run: ``begin_task(state, rng)`` called per run (no batched form, whose batch holds
    the generators unmade), or a factory that is not a class (its models' hooks unknown
    before they are built)."""
    if not isinstance(factory, type):
        return True
    return _defining_class(factory, "begin_task") is not None and class_form(
        factory, "begin_task") is None


class WorldHooks:
    """The hooks of a group's world models: batched where the model provides it, else per run.

    Args:
        program: the compiled program (its state variables and world declaration).
        worlds: each run's world model, shared with the caller (which may renew its entries:
            call :meth:`renewed` then).
        rngs: each run's plant generator (a sequence the batches hold as it is: a
            :class:`~hgdl.runtime.streams.PlantStreams` makes its generators when first read).
        run_ids: each run's sample-function index.
    """

    def __init__(self, program: Program, worlds: list[Any], rngs: Sequence[np.random.Generator],
                 run_ids: np.ndarray) -> None:
        self.program = program
        self.worlds = worlds
        self.rngs = as_sequence(rngs)
        self.run_ids = run_ids
        world = program.machine.world
        self.where = f"{world.span}: " if world is not None and world.span else ""
        #: full-state index -> its read-only {variable: value}
        self._states: dict[int, Mapping[str, str]] = {}
        #: the last :meth:`states_of`: the full-state indices' bytes and the states
        self._last_states: tuple[bytes, tuple[Mapping[str, str], ...]] = (b"", ())
        #: the last :meth:`batch`
        self._batch: Batch | None = None
        self.renewed()

    def renewed(self) -> None:
        """Find the hooks again (after the caller gave the runs new world models)."""
        self.forms = {hook: batched_form(self.worlds, hook) for hook in BATCHED_FORMS}
        #: the worlds as every batch holds them: one tuple, so that a batched hook can tell
        #: the same group of worlds from its last call by identity
        self.world_tuple = tuple(self.worlds)

    def _raised(self, hook: str, exc: Exception) -> HgdlRuntimeError:
        return HgdlRuntimeError(
            f"{self.where}world model {hook} raised {type(exc).__name__}: {exc}")

    def states_of(self, values: np.ndarray, true_s: np.ndarray) -> tuple[Mapping[str, str], ...]:
        """Each run's true state (value indices ``values`` (n, V), full-state indices
        ``true_s`` (n,)) as a read-only mapping, one per full state."""
        key = true_s.tobytes()
        if key == self._last_states[0]:  # the same states as the last task run's: one tuple
            return self._last_states[1]
        keys = true_s.tolist()
        cache = self._states
        if not cache.keys() >= set(keys):
            for i, s in enumerate(keys):
                if s not in cache:
                    cache[s] = MappingProxyType(self.program.state_dict(values[i]))
        found = tuple(map(cache.__getitem__, keys))
        self._last_states = (key, found)
        return found

    def batch(self, iteration: int, states: tuple[Mapping[str, str], ...]) -> Batch:
        """The group's :class:`Batch` of task run ``iteration``: one for the features and the
        beginning of a task run (the same states tuple), built once (a record costs more than
        the hook it is passed to here)."""
        last = self._batch
        if (last is not None and last.iteration == iteration and last.states is states
                and last.worlds is self.world_tuple):
            return last
        self._batch = Batch(self.run_ids, iteration, self.world_tuple, self.rngs, states)
        return self._batch

    def begin_task(self, iteration: int, values: np.ndarray, true_s: np.ndarray) -> None:
        """``begin_task`` of every run with its true state (values (n, V), indices (n,))."""
        states = self.states_of(values, true_s)
        workers.calling("world model begin_task")
        try:
            form = self.forms["begin_task"]
            if form is not None:
                form(self.batch(iteration, states))
            else:
                for w, state, rng in zip(self.worlds, states, self.rngs, strict=True):
                    f = getattr(w, "begin_task", None)
                    if f is not None:
                        f(dict(state), rng)
        except Exception as exc:
            raise self._raised("begin_task", exc) from exc
        workers.calling(None)

    def features(self, iteration: int, names: tuple[str, ...], values: np.ndarray | None = None,
                 true_s: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The declared features ``names`` of every run, each an array (n,); the batched form's
        :class:`Batch` holds the runs' true states when they are given (values (n, V), indices
        (n,): then :meth:`begin_task` of the same task run is passed the same batch)."""
        n = len(self.worlds)
        form = self.forms["features"]
        states = () if values is None or true_s is None else self.states_of(values, true_s)
        workers.calling("world model features")
        try:
            rows: list[Any] | None = None
            if form is not None:
                found: Any = form(self.batch(iteration, states))
            else:
                rows = [None if (f := getattr(w, "features", None)) is None else f()
                        for w in self.worlds]
        except Exception as exc:
            raise self._raised("features", exc) from exc
        workers.calling(None)
        if rows is None:
            return self._columns(found, names, n)
        columns = {}
        for name in names:
            column = []
            for f in rows:
                column.append(self._number(self._present(f, name)[name], name))
            columns[name] = np.array(column)
        return columns

    def _present(self, found: Any, name: str) -> Mapping[str, Any]:
        if not isinstance(found, Mapping) or name not in found:
            raise HgdlRuntimeError(
                f"{self.where}world model features() must return a dict with every declared "
                f"feature; '{name}' is missing")
        return found

    def _number(self, value: Any, name: str) -> float:
        try:
            return float(value)
        except (TypeError, ValueError) as exc:
            raise HgdlRuntimeError(
                f"{self.where}world model feature '{name}' is not a number: {value!r}"
            ) from exc

    def _columns(self, found: Any, names: tuple[str, ...], n: int) -> dict[str, np.ndarray]:
        """Check a batched ``features_of`` result: every feature an array of n numbers."""
        columns = {}
        for name in names:
            value = self._present(found, name)[name]
            try:
                column = np.asarray(value, dtype=float)
            except (TypeError, ValueError) as exc:
                raise HgdlRuntimeError(
                    f"{self.where}world model feature '{name}' is not a number array: "
                    f"{value!r}") from exc
            if column.shape != (n,):
                raise HgdlRuntimeError(
                    f"{self.where}world model features_of returned '{name}' of shape "
                    f"{column.shape}; expected ({n},)")
            columns[name] = column
        return columns

    def task_verdict(self) -> list[Any]:
        """``task_verdict()`` of every run (None where the model lacks it)."""
        out: list[Any] = []
        workers.calling("world model task_verdict")
        try:
            for w in self.worlds:
                f = getattr(w, "task_verdict", None)
                out.append(None if f is None else f())
        except Exception as exc:
            raise self._raised("task_verdict", exc) from exc
        workers.calling(None)
        return out
