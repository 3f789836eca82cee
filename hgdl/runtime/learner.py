"""On-line use: one sample function of a compiled machine, driven from outside (thesis 5.7).

A :class:`Learner` holds the learning state of one sample function in an
:class:`~hgdl.runtime.hlsa.HLSA` with one run, the same object ``simulate`` uses for many, so
the scheme has one implementation (its per-step arithmetic compiled for the thesis's scheme,
:mod:`hgdl.runtime.kernel.learner_step`; on Python numbers for the other one-run schemes,
:mod:`hgdl.runtime.single_run`; same results).  The embedding code's controllers run for real;
the learner chooses the task and the algorithms and learns from each reported success or
failure::

    learner = machine.learner(seed=1)
    episode = learner.start("grab_strut", state={"lights": "on"})
    for step in episode:                   # one step per event of the task, in order
        ok = run_my_controller(step.event, step.algorithm, **step.parameters)
        step.report(success=ok)            # bottom-stage update (5.18)-(5.22)
    episode.finish()                       # top-stage update (5.23)-(5.26)
    learner.save("learned.json")           # atomic; machine.restore("learned.json") resumes
"""

from __future__ import annotations

import json
import threading
import weakref
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl.errors import HgdlRuntimeError
from hgdl.files import write_text_atomic
from hgdl.runtime.detection import Detection
from hgdl.runtime.estimation import Estimation
from hgdl.runtime.executor import Executor
from hgdl.runtime.hlsa import HLSA
from hgdl.runtime.kernel import learner_step
from hgdl.runtime.single_run import SingleRun, single_run
from hgdl.runtime.state_file import STATE_SCHEMA, scheme_record, state_extras
from hgdl.runtime.streams import choice_generator, plant_generator
from hgdl.theory import estimators as est

if TYPE_CHECKING:
    from hgdl.machine import Machine

_ONE = np.zeros(1, dtype=np.int64)
_BLOCK = 64  # uniforms drawn from the choice stream at once
_STATES_KEPT = 256  # state mappings remembered as checked


class UniformBlock:
    """A learner's choice stream read one uniform at a time, drawn in blocks.

    ``Generator.random(n)`` gives the same doubles as ``n`` calls of ``random()``, so the
    learner's choices are those of drawing one by one; :attr:`state` is the generator's state
    after the uniforms taken so far (what a state file saves), not after the block.
    """

    def __init__(self, generator: np.random.Generator) -> None:
        self.generator = generator
        self._values: list[float] = []
        self._next = 0
        self._start: Any = generator.bit_generator.state

    def one(self) -> float:
        """The next uniform."""
        i = self._next
        if i >= len(self._values):
            self._start = self.generator.bit_generator.state
            self._values = self.generator.random(_BLOCK).tolist()
            i = 0
        self._next = i + 1
        return self._values[i]

    def draw(self, count: int) -> Callable[[], Any]:
        """A function giving ``count`` uniforms a call: a float for one, an array for
        several, None for none."""
        if count == 1:
            return self.one
        if count == 0:
            return lambda: None
        return lambda: np.array([self.one() for _ in range(count)])

    @property
    def state(self) -> Any:
        """The generator's state after the uniforms taken."""
        replay = np.random.Generator(type(self.generator.bit_generator)())
        replay.bit_generator.state = self._start
        replay.random(self._next)
        return replay.bit_generator.state  # type: ignore[no-any-return]

    @state.setter
    def state(self, value: Any) -> None:
        self.generator.bit_generator.state = value
        self._start = self.generator.bit_generator.state
        self._values, self._next = [], 0


class Step:
    """One event of an episode's task: the algorithm chosen for it and a way to report back.

    Attributes:
        index: position in the task (0-based).
        event: the event's name.
        algorithm: the chosen algorithm's name.
        parameters: the algorithm's keyword parameters from the file (SI units; a new dict at
            each reading).
        success: the verdict once reported (None before).
    """

    __slots__ = ("_episode", "_learner", "index", "_event", "_automaton", "_slot", "success")

    def __init__(self, episode: weakref.ref[Episode], learner: Learner, index: int, event: int,
                 automaton: int, slot: int) -> None:
        #: the episode by a weak reference (it holds its steps: no reference cycle, so steps
        #: and episodes are freed when dropped, without the cycle collector); it is gone only
        #: once finished and dropped, as the learner holds it while open
        self._episode = episode
        self._learner = learner
        self.index = index
        self._event = event
        self._automaton = automaton
        self._slot = slot
        self.success: bool | None = None

    @property
    def event(self) -> str:
        return self._learner._event_names[self._event]

    @property
    def algorithm(self) -> str:
        return self._learner._algorithms[self._event][self._slot][0]

    @property
    def parameters(self) -> dict[str, float]:
        return dict(self._learner._algorithms[self._event][self._slot][1])

    def __repr__(self) -> str:
        return f"Step({self.index}: {self.event} -> {self.algorithm}, success={self.success})"

    def report(
        self, success: bool | None = None, outputs: Mapping[str, float] | None = None
    ) -> bool:
        """Report the outcome: a verdict, or the outputs the event's specification judges.

        Returns the verdict.  Updates the event's automaton at once (step 5(c)).
        """
        if self.success is not None:
            raise HgdlRuntimeError(f"step {self.index} ({self.event}) was already reported")
        ep = self._episode()
        if ep is None or ep.finished:
            raise HgdlRuntimeError("the episode is finished; start a new one")
        lr = self._learner
        if outputs is None:
            if success is None:
                raise HgdlRuntimeError(
                    "report either success=... or outputs=..., not both or neither")
            verdict = bool(success)
        elif success is not None:
            raise HgdlRuntimeError("report either success=... or outputs=..., not both or neither")
        else:
            ev = lr.machine.model.events[self._event]
            verdict = bool(lr._executor.verdict_of(ev, self._slot, outputs))
        self.success = verdict
        ep._open = False
        lr._update_event(0, self._automaton, self._slot, 1.0 if verdict else 0.0)
        if lr._detection.active:
            lr._detection.observe(ep.number, _ONE, np.array([self._automaton]),
                                  np.array([float(verdict)]))
            lr._restarted()
        if not verdict:
            ep._met = False
            if lr._aborts[self._event]:
                ep._aborted = True
        return verdict

    def execute(self) -> bool:
        """Run the algorithm as the file defines it (table or implementation) and report it."""
        ep = self._episode()
        if ep is None:  # finished and dropped: report() raises, naming the misuse
            return self.report(success=False)
        lr = self._learner
        s = lr._true_index
        y = lr._executor.execute(
            ep.number,
            self._event,
            _ONE,
            np.array([self._slot]),
            np.array([s]),
            np.array(lr._true_values, dtype=np.int64)[None, :],
            np.array([lr._stream.one()]),
        )
        return self.report(success=bool(y[0]))


class Episode:
    """One task run: the derived task, its steps in order, and the top-stage update at the end."""

    __slots__ = ("learner", "number", "_events", "_derivation", "_believed", "_steps",
                 "_aborted", "finished", "_task", "_open", "_met", "_ref", "__weakref__")

    def __init__(
        self,
        learner: Learner,
        number: int,
        events: list[int],
        derivation: list[tuple[int, int]],
        believed: list[int],
    ) -> None:
        """``believed``: the full state of each view (hgdl.runtime.estimation), (views,)."""
        self.learner = learner
        self.number = number
        self._events = events
        self._derivation = derivation
        self._believed = believed
        self._steps: list[Step] = []
        self._aborted = False
        self.finished = False
        self._task: tuple[str, ...] | None = None
        #: a step was handed out and not reported yet; every step reported so far succeeded
        self._open = False
        self._met = True
        #: what its steps hold it by
        self._ref = weakref.ref(self)

    @property
    def task(self) -> tuple[str, ...]:
        """The derived task: its events' names, in order."""
        if self._task is None:
            names = self.learner._event_names
            self._task = tuple([names[e] for e in self._events])
        return self._task

    @property
    def productions(self) -> tuple[int, ...]:
        """The ids of the productions of the derivation, in order."""
        machine = self.learner.machine
        return tuple(int(machine.program_subset_production(a, k)) for a, k in self._derivation)

    def __repr__(self) -> str:
        return f"Episode({self.number}: {' '.join(self.task) or '(empty)'})"

    def __iter__(self) -> Iterator[Step]:
        """The steps, each from :meth:`next_step` when the loop asks for it."""
        return iter(self.next_step, None)

    def next_step(self) -> Step | None:
        """The next step (its algorithm chosen now, as in 5.7), or None when the task is done."""
        if self._open or self.finished:
            if self.finished:
                raise HgdlRuntimeError("the episode is finished; start a new one")
            last = self._steps[-1]
            raise HgdlRuntimeError(f"report step {last.index} ({last.event}) before the next one")
        steps = self._steps
        i = len(steps)
        if i >= len(self._events) or self._aborted:
            return None
        lr = self.learner
        e = self._events[i]
        a = lr._event_automaton[e][self._believed[lr._event_view[e]]]
        step = Step(self._ref, lr, i, e, a, lr._choose_algorithm(0, a, lr._draw_bottom()))
        steps.append(step)
        self._open = True
        return step

    @property
    def steps(self) -> tuple[Step, ...]:
        return tuple(self._steps)

    def finish(self, task_success: bool | None = None) -> bool:
        """The top-stage update (steps 6-7); ``task_success`` feeds direct reinforcement.

        Default: every event of the task met its specification.  Returns the task verdict.
        """
        with self.learner._lock:
            return self._finish(task_success)

    def _finish(self, task_success: bool | None) -> bool:
        if self.finished:
            raise HgdlRuntimeError("the episode was already finished")
        if self._open or (not self._aborted and len(self._steps) < len(self._events)):
            done = len(self._steps)
            missing = self._events[done] if done < len(self._events) else self._steps[-1]._event
            name = self.learner.machine.model.events[missing].name
            raise HgdlRuntimeError(
                f"event {name} of the task was not reported; report every step before finish()"
            )
        y = self._met if task_success is None else bool(task_success)
        learner = self.learner
        update = learner._update_subset
        top = learner._subset_detection
        value = 1.0 if y else 0.0
        active = top.active
        for a, k in self._derivation:
            update(0, a, k, value)
            if active:
                top.observe(self.number, _ONE, np.array([a]), np.array([value]))
        self.finished = True
        learner._episode = None
        learner.episodes += 1
        return y


class Learner:
    """One on-line sample function of a compiled machine."""

    def __init__(self, machine: Machine, seed: int = 0) -> None:
        self.machine = machine
        self.seed = seed
        self._hlsa = HLSA(machine.program, 1)
        self._rng = choice_generator(seed, 0)
        self._stream = UniformBlock(self._rng)
        self._plant_rng = plant_generator(seed, 0)
        self._world = machine.make_world()
        self._executor = Executor(
            machine.program, [self._world], [self._plant_rng], np.zeros(1, dtype=np.int64)
        )
        self._episode: Episode | None = None
        #: one episode open at a time, whatever thread starts or finishes it
        self._lock = threading.Lock()
        self.episodes = 0
        prog = machine.program
        model = machine.model
        #: the state variables: name -> (position, value -> index); the initial values
        self._variables = {name: (v, {x: i for i, x in enumerate(prog.values[v])})
                           for v, name in enumerate(prog.variables)}
        self._initial: list[int] = prog.initial_state.tolist()
        self._true_values = list(self._initial)
        self._true_index = self._initial_index = self._index_of(self._true_values)
        #: steps 8-9 (docs/state.md): sensors draw from the learner's own sensor stream
        self._estimation = Estimation(prog, [0], seed=seed)
        self._detection = Detection(prog, self._hlsa.bottom, 1)
        self._subset_detection = Detection(prog, self._hlsa.top, 1, "top")
        # the compiled tables the episodes read, as Python lists
        self._commands = {c.name: i for i, c in enumerate(model.commands)}
        self._start_symbol: list[int] = prog.start.tolist()
        self._event_names = [e.name for e in model.events]
        self._algorithms = [[(a.name, dict(a.parameters)) for a in e.algorithms]
                            for e in model.events]
        self._aborts = [e.on_failure == "abort" for e in model.events]
        self._event_automaton: list[list[int]] = prog.event_automaton.tolist()
        self._event_view: list[int] = self._estimation.event_view.tolist()
        self._subset_view: list[int] = self._estimation.subset_view.tolist()
        self._production_events: list[list[int]] = [
            [e for e in row if e >= 0] for row in prog.production_events.tolist()
        ]
        #: the uniforms of one choice at each stage (a float for one, as the thesis's draws)
        self._draw_top = self._stream.draw(self._hlsa.top.uniforms)
        self._draw_bottom = self._stream.draw(self._hlsa.bottom.uniforms)
        self._has_begin_task = self._world is not None and hasattr(self._world, "begin_task")
        #: the HLSA's one-run path: compiled (the thesis's scheme; from episode _compile_at
        #: on, see learner_step.attach), else on Python numbers where every scheme has it,
        #: else the HLSA itself (same results on each)
        compiled, self._compile_at = learner_step.attach(self._hlsa, 0)
        self._use(single_run(self._hlsa) if compiled is None else compiled)
        self._max_derivation = model.max_derivation_steps
        self._max_task_length = model.max_task_length
        #: the state mappings ``start`` was given, checked once: items -> (values, index)
        self._states: dict[tuple[Any, ...], tuple[list[int], int]] = {}

    def __repr__(self) -> str:
        state = "episode open" if self._episode is not None else "no episode open"
        return (
            f"<hgdl.Learner {self.machine.name!r} seed={self.seed}: "
            f"{self.episodes} episode{'s' if self.episodes != 1 else ''} finished, {state}>"
        )

    def _use(self, core: Any) -> None:
        """Episodes call ``core``'s methods from now on (integers in and out on every path)."""
        self._core: Any = core
        self._choose_algorithm = core.choose_algorithm
        self._update_event = core.update_event
        self._update_subset = core.update_subset
        #: after a change detector may have restarted automata in the arrays
        self._restarted: Callable[[], None] = (
            core.forget if isinstance(core, SingleRun) else lambda: None)
        self._derive: Callable[[int, int, int, Any], tuple[int, int, int, int]] = (
            self._derive_on_arrays if core is self._hlsa else core.derive_production)

    def _compile(self) -> None:
        """Take the compiled step (:mod:`hgdl.runtime.kernel.learner_step`) if it is to be had
        at this episode; the arrays stay the state, so the switch changes no result."""
        compiled, self._compile_at = learner_step.attach(self._hlsa, self.episodes)
        if compiled is not None:
            self._use(compiled)

    # ------------------------------------------------------------------ episodes
    def _derive_on_arrays(self, runs: int, nonterminal: int, state: int,
                          u: Any) -> tuple[int, int, int, int]:
        """:meth:`HLSA.derive_production` on arrays of one run, as Python integers."""
        a, k, pid, nt = self._hlsa.derive_production(runs, nonterminal, state, u)
        return int(a), int(k), int(pid), int(nt)

    def _index_of(self, values: list[int]) -> int:
        """The full state's mixed-radix index (:meth:`Program.state_index`)."""
        return int(self.machine.program.state_index(np.array(values, dtype=np.int64)))

    def _state_values(self, state: Mapping[str, str] | None) -> list[int]:
        values = list(self._initial)
        if not state:
            return values
        known = self._variables
        for name, value in state.items():
            got = known.get(name)
            if got is None:
                raise HgdlRuntimeError(
                    f"unknown state variable '{name}' "
                    f"(known: {', '.join(known) or 'none'})"
                )
            v, allowed = got
            i = allowed.get(value) if isinstance(value, str) else None
            if i is None:
                raise HgdlRuntimeError(
                    f"unknown value '{value}' of {name} (known: {', '.join(allowed)})"
                )
            values[v] = i
        return values

    def start(
        self,
        command: str | None = None,
        state: Mapping[str, str] | None = None,
        readings: Mapping[str, str | Mapping[str, float]] | None = None,
    ) -> Episode:
        """Derive a task for ``command`` (default: the first) by random choice (step 4).

        ``state`` is what the machine observes (e.g. ``{"lights": "off"}``); variables not given
        keep their initial values.  It is also the true state table-driven steps execute in.
        Where the file estimates a variable (docs/state.md), ``state`` is the true state only
        and the machine believes its estimators: ``readings`` gives a sensor's reading (through
        its filter, if any) or a monitor's value (or, for a monitor with a classifier, its features,
        a mapping of names to numbers), by estimator name; estimators not given read
        as in a simulation (a sensor from its table, a monitor from the world model).
        Learners may be shared by threads: a second episode cannot start while one is open.
        """
        with self._lock:
            return self._start(command, state, readings)

    def _believe(self, values: list[int], true_index: int,
                 readings: Mapping[str, str | Mapping[str, float]] | None) -> list[int]:
        """Steps 8-9 for this episode: the full state of every view, (views,)."""
        est = self._estimation
        if not est.active:
            if readings:
                raise HgdlRuntimeError("readings given, but this machine estimates no variable")
            return [true_index]
        given = [est.give(name, value, self.episodes) for name, value in (readings or {}).items()]
        row = np.array(values, dtype=np.int64)[None, :]
        est.read(self.episodes, row, [self._world], [self._plant_rng], given)
        return est.believe(row, np.array([true_index]))[:, 0].tolist()  # type: ignore[no-any-return]

    def _start(self, command: str | None, state: Mapping[str, str] | None,
               readings: Mapping[str, str | Mapping[str, float]] | None = None) -> Episode:
        if self._episode is not None:
            raise HgdlRuntimeError("the previous episode was not finished; call finish() first")
        if self.episodes >= self._compile_at:
            self._compile()
        if command is None:
            c_idx = 0
        else:
            got = self._commands.get(command)
            if got is None:
                raise HgdlRuntimeError(
                    f"unknown command '{command}' (known: {', '.join(self._commands)})")
            c_idx = got
        if not state:
            values, believed = list(self._initial), self._initial_index
        else:
            try:
                key = tuple(state.items())
                known = self._states.get(key)
            except TypeError:  # an unhashable value: refused below with the usual message
                key, known = None, None
            if known is None:
                values = self._state_values(state)
                known = (values, self._index_of(values))
                if key is not None:
                    if len(self._states) >= _STATES_KEPT:
                        self._states.clear()
                    self._states[key] = known
            values, believed = known
        self._true_values = values
        self._true_index = believed
        if self._has_begin_task:
            self._world.begin_task(self.machine.program.state_dict(np.array(values)),
                                  self._plant_rng)
        views = (self._believe(values, believed, readings)
                 if readings or self._estimation.active else [believed])
        derive, draw = self._derive, self._draw_top
        subset_view, production_events = self._subset_view, self._production_events
        nt = self._start_symbol[c_idx]
        events: list[int] = []
        derivation: list[tuple[int, int]] = []
        left = self._max_derivation
        while nt >= 0 and left > 0:
            a, k, pid, nt = derive(0, nt, views[subset_view[nt]], draw())
            derivation.append((a, k))
            events += production_events[pid]
            left -= 1
        if len(events) > self._max_task_length:
            events = events[: self._max_task_length]
        episode = self._episode = Episode(self, self.episodes, events, derivation, views)
        return episode

    # ------------------------------------------------------------------ state
    def snapshot(self) -> dict[str, Any]:
        """Current probabilities, reliability estimates and J of every automaton.

        ``{"productions": {id: {state: {"probability", "reliability", "cost", "cost_function"}}},
        "algorithms": {event: {algorithm: {state: {"probability", "reliability", "cost",
        "cost_function"}}}}, "episodes": n}``; state keys are labels like ``"lights=on"``
        or ``"-"``.
        """
        prog = self.machine.program
        h = self._hlsa
        out: dict[str, Any] = {"productions": {}, "algorithms": {}, "episodes": self.episodes}
        r_p, c_p = h.production_estimates()
        p_top, p_bottom = h.top.probabilities(), h.bottom.probabilities()
        r_bottom = h.bottom.reliabilities()
        for pid in range(len(self.machine.model.productions)):
            per: dict[str, Any] = {}
            for a, k in prog.production_automata(pid):
                per[prog.top.state_labels[a] or "-"] = {
                    "probability": float(p_top[0, a, k]),
                    "reliability": float(r_p[0, a, k]),
                    "cost": float(c_p[0, a, k]),
                    "cost_function": float(est.cost_function(r_p[0, a, k], c_p[0, a, k])),
                }
            out["productions"][pid] = per
        for a, name in enumerate(prog.bottom.names):
            event = self.machine.model.event(name)
            algs = out["algorithms"].setdefault(name, {})
            for j, alg in enumerate(event.algorithms):
                r = float(r_bottom[0, a, j])
                algs.setdefault(alg.name, {})[prog.bottom.state_labels[a] or "-"] = {
                    "probability": float(p_bottom[0, a, j]),
                    "reliability": r,
                    "cost": alg.cost,
                    "cost_function": float(est.cost_function(r, alg.cost)),
                }
        return out

    def to_state(self) -> dict[str, Any]:
        """Everything needed to continue exactly: learning arrays and random-generator states."""
        if self._episode is not None:
            raise HgdlRuntimeError("finish the current episode before saving")
        for stage in (self._hlsa.bottom, self._hlsa.top):
            stage.probabilities()  # a scheme that computes them when read brings them up to date
        return {
            "schema": STATE_SCHEMA,
            "machine": self.machine.model.name,
            "fingerprint": self.machine.fingerprint,
            "scenario": self.machine.scenario,
            "seed": self.seed,
            "episodes": self.episodes,
            "schemes": {
                "bottom": scheme_record(self._hlsa.bottom),
                "top": scheme_record(self._hlsa.top),
            },
            "bottom": {k: v.tolist() for k, v in self._hlsa.bottom.state.items()},
            "top": {k: v.tolist() for k, v in self._hlsa.top.state.items()},
            "rng": self._stream.state,
            "plant_rng": self._plant_rng.bit_generator.state,
            **state_extras(self),
        }

    def save(self, path: str | Path) -> None:
        """Write the learner's state to ``path`` (versioned JSON), atomically."""
        try:
            text = json.dumps(self.to_state(), allow_nan=False)
        except ValueError as exc:  # a NaN or infinity: refuse to write a file restore refuses
            raise HgdlRuntimeError(f"{path}: the learner state holds non-finite values") from exc
        write_text_atomic(path, text + "\n")

    @classmethod
    def from_state(cls, machine: Machine, data: Any, source: str) -> Learner:
        """Rebuild a learner from :meth:`to_state` output; every inconsistency is an HgdlError
        (validation: :mod:`hgdl.runtime.state_file`)."""
        from hgdl.runtime.state_file import restore

        return restore(cls, machine, data, source)


def read_state(path: str | Path) -> Any:
    """Read a learner state file (bounded; see :func:`hgdl.runtime.state_file.read_state`)."""
    from hgdl.runtime.state_file import read_state as read

    return read(path)
