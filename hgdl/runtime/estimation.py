"""Steps 8-9 of the execution algorithm (5.7): the state each event and each subset believes.

Before every task run (after the true state has advanced) each estimator of the environment
(:mod:`hgdl.model.observation`) produces one estimate per sample function:

* a sensor draws its reading from its confusion table with one uniform of the run's own sensor
  stream (:func:`hgdl.runtime.streams.sensor_generator`, so the machine's choices are the same
  draws as without the sensor: an identity table gives exactly ``observed yes``); unfiltered, the
  reading is the estimate; filtered, the HMM forward recursion updates the run's belief
  (:mod:`hgdl.theory.filtering`) and the estimate is its most probable value, or (``act by
  belief``) a value drawn from it with one more uniform of the sensor stream, so that every
  automaton that depends on the variable acts, and is reinforced, in the state drawn;
* a monitor is called with the run's world model and plant stream; a call that raises or returns
  a value outside the variable's domain is counted (per estimator and run) and the estimate keeps
  its previous value.

A *view* is one way of composing a full state from sources (true value, initial value or an
estimator, per variable); each event (5.5: the state it sees) and each production subset (its
macro-state, composed as the file declares) reads one view (:mod:`hgdl.runtime.views`, which
finds them).  :meth:`Estimation.believe` returns the full-state index of every view for every
run, shape (views, runs).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hgdl.errors import HgdlRuntimeError
from hgdl.model import observation as ob
from hgdl.runtime.program import Program
from hgdl.runtime.streams import sensor_generator
from hgdl.runtime.views import Views
from hgdl.theory import filtering as flt

_CHUNK = 64  # task runs of sensor uniforms drawn at once per run


def classify(monitor: ob.Monitor, features: Any) -> Any:
    """The value a monitor's classifier gives its features (a mapping of names to numbers);
    anything else raises (and is counted as the monitor's error)."""
    assert monitor.classifier is not None
    if not isinstance(features, Mapping) or not all(
        isinstance(k, str) and isinstance(v, int | float | np.number) for k, v in features.items()
    ):
        raise HgdlRuntimeError(f"monitor '{monitor.name}' returned {features!r}, not features "
                               "(a mapping of names to numbers) for its classifier")
    function, parameters = monitor.classifier
    return function(features, **parameters)


class Estimation(Views):
    """The estimators of a program for ``runs`` sample functions, and the views built on them."""

    def __init__(self, program: Program, run_ids: Sequence[int] | np.ndarray,
                 seed: int | None = None) -> None:
        """``seed``: of the sensor streams (default the program's; an on-line learner's own)."""
        super().__init__(program)  # the views, the estimators they read, their variables
        self.n = len(run_ids)
        self.sensors = [k for k, e in enumerate(self.estimators) if isinstance(e, ob.Sensor)]
        self.monitors = [k for k, e in enumerate(self.estimators) if isinstance(e, ob.Monitor)]
        self.cdf: dict[int, np.ndarray] = {}
        self.confusion: dict[int, np.ndarray] = {}
        self.model: dict[int, np.ndarray] = {}
        for k in self.sensors:
            sensor = self.estimators[k]
            assert isinstance(sensor, ob.Sensor)
            table = np.asarray(sensor.confusion, dtype=float)
            cdf = np.cumsum(table, axis=1)
            cdf[:, -1] = 1.0
            self.cdf[k], self.confusion[k] = cdf, table
            if sensor.model is not None:
                self.model[k] = np.asarray(sensor.model, dtype=float)
        #: filtered sensors acting by their belief: a value drawn from b_n per task run, with
        #: one more uniform of the sensor stream each (after the readings' uniforms)
        self.sampled = [k for k in self.model
                        if getattr(self.estimators[k], "act", "") == "belief"]
        self._width = len(self.sensors) + len(self.sampled)
        initial = program.initial_state
        #: the current estimate of every estimator, (estimators, runs) value indices
        self.estimate = np.array(
            [np.full(self.n, initial[v]) for v in self.variable], dtype=np.int64
        ).reshape(len(self.estimators), self.n)
        #: the HMM belief of every filtered sensor, (runs, d): the point mass on the initial value
        self.belief = {}
        for k in self.model:
            v = self.variable[k]
            self.belief[k] = np.eye(len(program.values[v]))[np.full(self.n, initial[v])]
        #: monitor calls that raised / returned a value outside the domain, (estimators, runs)
        self.errors = np.zeros((len(self.estimators), self.n), dtype=np.int64)
        self.out_of_domain = np.zeros((len(self.estimators), self.n), dtype=np.int64)
        self.last_error: dict[int, str] = {}
        self.rngs = (
            [sensor_generator(program.seed if seed is None else seed, int(r)) for r in run_ids]
            if self.sensors else []
        )
        self._block: np.ndarray | None = None
        self._block_start = 0
        # the view's variables read from each source
        self._columns = [
            [(v, s) for v, s in enumerate(view)] for view in self.views
        ]
        self._index = {e.name: k for k, e in enumerate(self.estimators)}

    # ------------------------------------------------------------------ the estimators
    def _uniforms(self, iteration: int) -> np.ndarray:
        """(runs, sensors) uniforms of this task run from each run's sensor stream (drawn in
        blocks of task runs; one run alone, the on-line learner, draws one task run at a time
        so that its stream's state is exact between episodes)."""
        if self.n == 1 and len(self.rngs) == 1:
            return self.rngs[0].random((1, self._width))
        if self._block is None or iteration - self._block_start >= _CHUNK:
            self._block_start = iteration
            self._block = np.stack(
                [g.random((_CHUNK, self._width)) for g in self.rngs], axis=1
            )
        return self._block[iteration - self._block_start]

    def read(self, iteration: int, state: np.ndarray, worlds: Sequence[Any] = (),
             plant_rngs: Sequence[Any] = (), given: Sequence[int] = ()) -> None:
        """Every estimator's estimate for task run ``iteration`` given the true state (runs, V);
        estimators in ``given`` were set from outside (on-line readings) and are skipped."""
        if self.sensors:
            u = self._uniforms(iteration)
            for c, k in enumerate(self.sensors):
                if k in given:
                    continue
                readings = flt.draw_readings(self.cdf[k], state[:, self.variable[k]], u[:, c])
                self.observe(k, readings, iteration)
            for c, k in enumerate(self.sampled, start=len(self.sensors)):  # act by belief
                self.estimate[k] = flt.sample_belief(self.belief[k], u[:, c])
        for k in self.monitors:
            if k not in given:
                self._monitor(k, worlds, plant_rngs)

    def observe(self, k: int, readings: np.ndarray, iteration: int) -> None:
        """Sensor ``k``'s readings (value indices per run) taken in: the estimate, or the filter
        updated by the forward recursion (prediction only after the first task run)."""
        if k in self.model:
            belief = self.belief[k]
            predicted = flt.predict(belief, self.model[k]) if iteration > 0 else belief
            self.belief[k] = flt.filter_update(predicted, self.confusion[k], readings)
            self.estimate[k] = flt.most_probable(self.belief[k])
        else:
            self.estimate[k] = readings

    def _monitor(self, k: int, worlds: Sequence[Any], plant_rngs: Sequence[Any]) -> None:
        monitor = self.estimators[k]
        assert isinstance(monitor, ob.Monitor)
        domain = self.program.values[self.variable[k]]
        for i in range(self.n):
            world = worlds[i] if i < len(worlds) else None
            rng = plant_rngs[i] if i < len(plant_rngs) else None
            try:
                value = monitor.function(world, rng, **monitor.parameters)
                if monitor.classifier is not None:
                    value = classify(monitor, value)
            except Exception as exc:  # counted and reported, the estimate kept
                self.errors[k, i] += 1
                self.last_error[k] = f"{type(exc).__name__}: {exc}"
                continue
            if isinstance(value, str) and value in domain:
                self.estimate[k, i] = domain.index(value)
            else:
                self.out_of_domain[k, i] += 1
                self.last_error[k] = f"returned {value!r}, not a value of '{monitor.variable}'"

    def give(self, name: str, value: str | Mapping[str, float], iteration: int) -> int:
        """On-line use: a reading given from outside for estimator ``name`` (one run): a sensor's
        goes through its filter (:meth:`observe`), a monitor's value is the estimate; a monitor
        with a classifier also takes its features (a mapping), which the classifier maps to the
        value.  Returns the estimator's index."""
        if name not in self._index:
            known = ", ".join(self._index) or "none in use"
            raise HgdlRuntimeError(f"unknown estimator '{name}' (in use: {known})")
        k = self._index[name]
        domain = self.program.values[self.variable[k]]
        estimator = self.estimators[k]
        if not isinstance(value, str):
            if not isinstance(estimator, ob.Monitor) or estimator.classifier is None:
                raise HgdlRuntimeError(f"estimator '{name}' takes a value of "
                                       f"'{estimator.variable}', not features")
            value = classify(estimator, value)
        if value not in domain:
            raise HgdlRuntimeError(
                f"estimator '{name}': '{value}' is not a value of "
                f"'{self.estimators[k].variable}' (values: {', '.join(domain)})"
            )
        if k in self.sensors:
            self.observe(k, np.array([domain.index(value)]), iteration)
        else:
            self.estimate[k] = domain.index(value)
        return k

    # ------------------------------------------------------------------ views
    def believe(self, state: np.ndarray, true_index: np.ndarray) -> np.ndarray:
        """The full-state index of every view for every run, (views, runs)."""
        prog = self.program
        out = np.empty((len(self.views), self.n), dtype=np.int64)
        initial = prog.initial_state
        for w, columns in enumerate(self._columns):
            if all(s == ob.TRUE for _, s in columns):
                out[w] = true_index
                continue
            values = np.empty((self.n, len(columns)), dtype=np.int64)
            for v, s in columns:
                if s == ob.TRUE:
                    values[:, v] = state[:, v]
                elif s == ob.INITIAL:
                    values[:, v] = initial[v]
                else:
                    values[:, v] = self.estimate[self._index[s]]
            out[w] = prog.state_index(values)
        return out

    def snapshot(self) -> dict[str, np.ndarray]:
        """The raw arrays the results record (:mod:`hgdl.runtime.estimation_report`): every
        estimator's current estimate per run, (runs, estimators); nothing when none is in use."""
        return {"estimates": self.estimate.T.copy()} if self.active else {}

    # ------------------------------------------------------------------ state (learner)
    def state_arrays(self) -> dict[str, np.ndarray]:
        """What continues exactly after a restore: estimates, beliefs, error counts."""
        out = {"estimate": self.estimate.copy(), "errors": self.errors.copy(),
               "out_of_domain": self.out_of_domain.copy()}
        for k, b in self.belief.items():
            out[f"belief.{self.estimators[k].name}"] = b.copy()
        return out

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        self.estimate[...] = arrays["estimate"]
        self.errors[...] = arrays["errors"]
        self.out_of_domain[...] = arrays["out_of_domain"]
        for k in self.belief:
            self.belief[k][...] = arrays[f"belief.{self.estimators[k].name}"]
