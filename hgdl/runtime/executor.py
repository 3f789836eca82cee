"""Executing primitive algorithms: success or failure from a reliability table or an implementation.

For each event of a task the chosen algorithm runs against the environment (step 5(b) of the
execution algorithm, thesis 5.7) and a monitor reads the outcome y in {0, 1} (step 5(c)):

* **table-driven** algorithms draw a Bernoulli outcome with the true reliability R(a | x) of the
  true state x (case study 1 as the thesis ran it);
* **implemented** algorithms are called with the batch of runs that chose them (see
  :mod:`hgdl.protocol`); the event's specification turns their outputs into y.  NaN
  outputs fail the specification and are counted as *invalid outputs* of that algorithm.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hgdl.errors import HgdlRuntimeError
from hgdl.model.machine import Algorithm, PrimitiveEvent, WorldModel
from hgdl.model.states import seen_states
from hgdl.protocol import Batch
from hgdl.runtime import workers
from hgdl.runtime.arrays import groups
from hgdl.runtime.program import Program
from hgdl.runtime.streams import as_sequence, taken
from hgdl.runtime.verdicts import Verdict, verdict_function


def build_world(world: WorldModel | None) -> Any:
    """A new instance of the machine's world model (None if it declares none).

    A failing constructor is reported as the file's problem, at the line naming the model.
    """
    if world is None:
        return None
    where = f"{world.span}: " if world.span else ""
    workers.calling(f"{where}world model {world.path}")
    try:
        built = world.factory(**world.parameters)
        workers.calling(None)
        return built
    except Exception as exc:
        where = f"{world.span}: " if world.span else ""
        raise HgdlRuntimeError(
            f"{where}world model {world.path} raised {type(exc).__name__}: {exc}"
        ) from exc


def check_verdicts(verdicts: list[Any], world: Any) -> None:
    """A world model's ``task_verdict`` must be True, False (or 0/1) or None; anything else
    (a string, NaN, 2) is the model's error, not a silent success."""
    for v in verdicts:
        if v is None or isinstance(v, (bool, np.bool_)):
            continue
        if isinstance(v, (int, float, np.integer, np.floating)) and v in (0, 1):
            continue
        where = f"{world.span}: " if world is not None and world.span else ""
        raise HgdlRuntimeError(
            f"{where}world model task_verdict returned {v!r}; expected True, False or None"
        )


def _describe(event: PrimitiveEvent, alg: Algorithm) -> str:
    impl = alg.implementation
    where = f"{impl.span}: " if impl is not None and impl.span is not None else ""
    path = f" ({impl.path})" if impl is not None else ""
    return f"{where}implementation of {event.name}.{alg.name}{path}"


def _as_outputs(
    raw: Any, event: PrimitiveEvent, alg: Algorithm, size: int, batched: bool = False
) -> dict[str, np.ndarray]:
    """Check an implementation's return value and make every declared output an array (size,).

    A batched implementation must return arrays of shape (size,) whatever ``size`` is (a scalar
    is refused even for a batch of one); a per-run one returns scalars (or arrays of shape (1,)).
    """
    if not isinstance(raw, Mapping):
        raise HgdlRuntimeError(
            f"{_describe(event, alg)} returned {type(raw).__name__}, expected a mapping of "
            f"output name to values"
        )
    out: dict[str, np.ndarray] = {}
    names = [o.name for o in event.outputs] or list(raw)
    for name in names:
        if name not in raw:
            raise HgdlRuntimeError(
                f"{_describe(event, alg)} did not return output '{name}' "
                f"(it returned: {', '.join(map(str, raw)) or 'nothing'})"
            )
        try:
            value = np.asarray(raw[name], dtype=float)
        except (TypeError, ValueError) as exc:
            raise HgdlRuntimeError(
                f"{_describe(event, alg)} returned a non-numeric '{name}': {exc}"
            ) from exc
        if value.shape != (size,) and (batched or value.shape != () or size != 1):
            raise HgdlRuntimeError(
                f"{_describe(event, alg)} returned '{name}' with shape {value.shape}, "
                f"expected ({size},)"
            )
        out[name] = value if value.shape == (size,) else np.broadcast_to(value, (size,))
    return out


class Executor:
    """Runs the algorithms chosen by a set of runs and reports their outcomes.

    Args:
        program: the compiled machine.
        worlds: each run's world model (None entries if the machine declares none).
        rngs: each run's plant generator (for implementations).
        run_ids: each local run's global index (what implementations see as ``Run.index``).
    """

    def __init__(
        self,
        program: Program,
        worlds: list[Any],
        rngs: Sequence[np.random.Generator],
        run_ids: np.ndarray,
    ) -> None:
        self.program = program
        self.worlds = worlds  # shared with the caller, which may renew its entries
        self.rngs = as_sequence(rngs)  # (a PlantStreams makes its generators when first read)
        self.run_ids = run_ids
        machine = program.machine
        kb = program.bottom.width
        #: the true reliability R(a|x) of each table-driven algorithm slot of every bottom
        #: automaton (its event's algorithm in its event's state x), (A_bottom, K_bottom),
        #: NaN where unknown: an event's outcome in a true full state s reads the row of its
        #: automaton in s (``event_automaton[e, s]``), so nothing is held per full state
        self.reliability = np.full((program.bottom.size, kb), np.nan)
        self.use_table = np.zeros((len(machine.events), kb), dtype=bool)
        for e, event in enumerate(machine.events):
            keys = [key for key, _ in seen_states(program.variables, program.values, event.sees)]
            rows = slice(int(program.event_automaton[e, 0]),
                         int(program.event_automaton[e, 0]) + len(keys))
            for j, alg in enumerate(event.algorithms):
                self.use_table[e, j] = program.uses_table(alg)
                if alg.reliability is None:
                    continue
                self.reliability[rows, j] = [alg.reliability[k] for k in keys]
        self.invalid = np.zeros((len(machine.events), kb), dtype=np.int64)
        #: whether the verdicts per (event, algorithm, true full state) are counted
        #: (:attr:`successes`, :attr:`trials`: Monte Carlo estimates of R(a|x); off by default,
        #: it costs time on the hot path)
        self.count_verdicts = False
        self.executions = np.zeros((len(machine.events), kb), dtype=np.int64)
        #: each specification's verdict, its tree walked once (hgdl.runtime.verdicts)
        self._verdicts: dict[int, Verdict] = {
            id(e.specification): verdict_function(e.specification)
            for e in machine.events if e.specification is not None
        }

    @functools.cached_property
    def successes(self) -> np.ndarray:
        """(events, K_bottom, full states) the successful verdicts counted while
        ``count_verdicts`` is set (made when first counted: dense in the full states)."""
        return self._verdict_counts()

    @functools.cached_property
    def trials(self) -> np.ndarray:
        """(events, K_bottom, full states) the verdicts counted while ``count_verdicts`` is
        set (made when first counted)."""
        return self._verdict_counts()

    def _verdict_counts(self) -> np.ndarray:
        shape = (len(self.program.machine.events), self.program.bottom.width,
                 self.program.n_states)
        return np.zeros(shape, dtype=np.int64)

    @functools.cached_property
    def table(self) -> np.ndarray:
        """The true reliability of each table-driven (event, algorithm slot, full state), NaN
        where unknown, (n_events, K_bottom, n_states): :attr:`reliability` in every full state
        (for the regret of machines of few full states, :mod:`hgdl.runtime.regret`)."""
        return np.moveaxis(self.reliability[self.program.event_automaton], 2, 1)

    def execute(
        self,
        iteration: int,
        event: int,
        runs: np.ndarray,
        algorithms: np.ndarray,
        true_state: np.ndarray,
        true_values: np.ndarray,
        u: np.ndarray,
    ) -> np.ndarray:
        """Outcome y (bool, shape (n,)) of ``event`` for local ``runs`` that chose ``algorithms``.

        Args:
            iteration: the task run (0-based).
            event: the event index.
            runs: local run indices, increasing, shape (n,).
            algorithms: chosen algorithm slot per run, (n,).
            true_state: full-state index of each run's true state, (n,).
            true_values: value indices of each run's true state, (n, V).
            u: one uniform per run for table-driven outcomes, (n,).
        """
        y = np.zeros(len(runs), dtype=bool)
        ev = self.program.machine.events[event]
        for j, sel in groups(algorithms):
            self.executions[event, j] += len(sel)
            if self.use_table[event, j]:
                rows = self.program.event_automaton[event, true_state[sel]]
                y[sel] = u[sel] < self.reliability[rows, j]
                continue
            alg = ev.algorithms[j]
            outputs = self._call(ev, alg, iteration, runs[sel], true_values[sel])
            bad = np.zeros(len(sel), dtype=bool)
            for value in outputs.values():
                bad |= np.isnan(value)
            self.invalid[event, j] += int(bad.sum())
            y[sel] = self._verdict(ev, alg, outputs) & ~bad
        if self.count_verdicts:
            where = (np.full(len(runs), event), algorithms, true_state)
            np.add.at(self.trials, where, 1)  # type: ignore[arg-type]
            np.add.at(self.successes, where, y)  # type: ignore[arg-type]
        return y

    def verdict_of(self, ev: PrimitiveEvent, slot: int, outputs: Mapping[str, Any]) -> bool:
        """The specification's verdict on one set of reported outputs (on-line use)."""
        alg = ev.algorithms[slot]
        arrays = _as_outputs(outputs, ev, alg, 1)
        bad = any(bool(np.isnan(v[0])) for v in arrays.values())
        return bool(self._verdict(ev, alg, arrays)[0]) and not bad

    def _verdict(
        self, ev: PrimitiveEvent, alg: Algorithm, outputs: Mapping[str, np.ndarray]
    ) -> np.ndarray:
        if ev.specification is None:
            if "success" not in outputs:
                raise HgdlRuntimeError(
                    f"{_describe(ev, alg)}: event {ev.name} has no specification, so the "
                    f"implementation must return a 'success' output"
                )
            return np.asarray(outputs["success"], dtype=float) > 0.5
        return np.asarray(self._verdicts[id(ev.specification)](outputs), dtype=bool)

    def _call(
        self,
        ev: PrimitiveEvent,
        alg: Algorithm,
        iteration: int,
        runs: np.ndarray,
        values: np.ndarray,
    ) -> dict[str, np.ndarray]:
        impl = alg.implementation
        assert impl is not None
        states = tuple(self.program.state_dict(v) for v in values)
        batch = Batch(
            runs=self.run_ids[runs],
            iteration=iteration,
            worlds=tuple(self.worlds[r] for r in runs),
            rngs=taken(self.rngs, runs),
            states=states,
        )
        workers.calling(_describe(ev, alg))
        try:
            if impl.batched:
                raw = impl.function(batch, **impl.parameters)
                return _as_outputs(raw, ev, alg, len(runs), batched=True)
            columns: dict[str, list[float]] = {}
            for i in range(len(batch)):
                one = _as_outputs(impl.function(batch.run(i), **impl.parameters), ev, alg, 1)
                for name, value in one.items():
                    columns.setdefault(name, []).append(float(value[0]))
            return {k: np.asarray(v) for k, v in columns.items()}
        except HgdlRuntimeError:
            raise
        except BaseException as exc:  # user code: the file's problem, at its location
            if not isinstance(exc, Exception) and not workers.foreign_exit(exc):
                raise  # a real Ctrl-C
            raise HgdlRuntimeError(
                f"{_describe(ev, alg)} raised {type(exc).__name__}: {exc}".rstrip(": ")
            ) from exc
        finally:
            workers.calling(None)
