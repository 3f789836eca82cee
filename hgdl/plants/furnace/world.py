"""The furnace's world model: the true plant, the machine's on-line estimators, the set points.

One :class:`FurnaceWorld` is built per sample function (``world hgdl.plants.furnace:FurnaceWorld``
in ``examples/furnace.hgd``).  It holds what the four events share - the thesis's global
variables: the true fuel composition, the current fuel-flow and excess-air set points, the state
of the recursive least-squares estimators of (M1)-(M3) (they persist across task runs: they are
on-line estimators), and the measurements of the current task run's window.

A task run covers ``samples`` sensor samples ``sample_period`` apart while the set points are
held (with a small identification dither) and the air preheat follows the regenerator cycle; the
estimators (e1, e2) learn from that window; an optimizer (e3 or e4) then moves the set points and
the plant settles at the new ones.  Randomness comes only from each run's own generator.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property
from typing import TYPE_CHECKING, Any, Generic, TypeVar

import numpy as np

from hgdl.errors import HgdlRuntimeError
from hgdl.plants.furnace.batch import NonMelted, features_of
from hgdl.plants.furnace.draws import settle
from hgdl.plants.furnace.estimators import (
    MW,
    PPM,
    RecursiveLeastSquares,
    design_models,
    energy_regressors,
    flame_regressors,
    no_regressors,
)
from hgdl.plants.furnace.model import (
    DESIGN,
    STEFAN_BOLTZMANN,
    FurnaceDesign,
    FurnaceState,
    steady_state,
)
from hgdl.protocol import Batch
from hgdl.records import frozen

#: Standard normals drawn per window sample: flame offset, T_gas, T_crown, T_glass, flame length,
#: O2, NO analyzer.
_SAMPLE_NOISES = 7


@frozen
class Window:
    """One task run's window of samples for a batch of runs; arrays (b, N) unless stated.

    ``truth`` is the plant's true state at each sample; the other fields are what the machine
    measures or sets.
    """

    fuel_flow: np.ndarray
    excess_air: np.ndarray
    preheat: np.ndarray
    truth: FurnaceState
    gas_temperature: np.ndarray
    crown_temperature: np.ndarray
    glass_temperature: np.ndarray
    flame_length: np.ndarray
    oxygen: np.ndarray
    nitric_oxide: np.ndarray


_T = TypeVar("_T")


class _Begun:
    """A group of worlds that began their task runs together (one batch's tuple of worlds,
    with its generators and states), and how many it began since its worlds joined it (each
    world owes the draws of those: ``FurnaceWorld._undrawn``).

    ``resting``: no world had set points applied (no batch balance to advance); ``fresh``: no
    field that beginning a task run sets or reads was set on a world of the group since it was
    formed (:class:`_Counted` clears it); ``aggregates``: the worlds' :class:`NonMelted`, looked
    up once while the group is fresh (:meth:`FurnaceWorld.features_of`).

    A group is the state its worlds share, and nothing else is: worlds of different groups
    (other simulations, or groups of runs on threads, :mod:`hgdl.runtime.threads`) share no
    mutable state.
    """

    def __init__(self, worlds: tuple[Any, ...], rngs: Sequence[Any],
                 states: tuple[Mapping[str, str], ...]) -> None:
        self.worlds, self.rngs, self.states = worlds, rngs, states
        self.begun = 0
        self.resting = True
        self.fresh = False
        self.aggregates: tuple[NonMelted, ...] | None = None


class _Counted(Generic[_T]):
    """A field whose every setting marks the world's group (:class:`_Begun`) no longer fresh
    (after the field is set).  It defines no ``__get__`` (only its type, for mypy): reading the
    field is a plain read of the instance's dict."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __set__(self, obj: Any, value: _T) -> None:
        obj.__dict__[self.name] = value
        group = obj.__dict__.get("_group")
        if group is not None:
            group.fresh = False

    if TYPE_CHECKING:
        def __get__(self, obj: Any, owner: Any = None) -> _T: ...


class FurnaceWorld:
    """World model of the glass-furnace case (thesis section 7.1), one per sample function.

    Args:
        nitrogen_fraction: N2 mole fraction of the fuel in state ``methane_n2``.
        preheat_low, preheat_high: air preheat at the end and start of a regenerator firing
            period, K.
        demand_low, demand_high: range of the heat-to-glass demand Qg_d of a task run (the pull
            schedule), W.
        samples: sensor samples per task run (the estimators' window).
        sample_period, reversal_period: s.
        dither_flow: relative fuel-flow dither during the window.  dither_air: excess-air dither.
        flame_noise: standard deviation of the flame-zone temperature offset (burner turbulence), K.
        exchange_noise: standard deviation of ln kappa per task run (batch-blanket coverage).
        temperature_noise: thermocouple / pyrometer standard deviation, K.
        length_noise: relative standard deviation of the vision system's flame length.
        oxygen_noise: standard deviation of the O2 probe (mole fraction).
        analyzer_noise: relative standard deviation of the NO analyzer.
        forgetting: forgetting factor of the three RLS estimators (per sample).
        initial_covariance: P(0) = this times the identity, for each estimator.
        melting_energy, glass_flow, start_distance: the non-melted batch model
            (:mod:`hgdl.plants.furnace.batch`): J/kg, m/s, m.
    """

    #: each world's state is its own or its group's (:class:`_Begun`), never this module's:
    #: groups of runs may run on threads (:func:`hgdl.protocol.is_thread_safe`)
    __hgdl_thread_safe__ = True

    def __init__(
        self,
        *,
        nitrogen_fraction: float = 0.2,
        preheat_low: float = 1250.0,
        preheat_high: float = 1450.0,
        demand_low: float = 3.0e6,
        demand_high: float = 4.5e6,
        samples: int = 20,
        sample_period: float = 30.0,
        reversal_period: float = 1200.0,
        dither_flow: float = 0.03,
        dither_air: float = 0.01,
        flame_noise: float = 3.0,
        exchange_noise: float = 0.02,
        temperature_noise: float = 5.0,
        length_noise: float = 0.03,
        oxygen_noise: float = 5e-4,
        analyzer_noise: float = 0.03,
        forgetting: float = 0.97,
        initial_covariance: float = 1.0,
        melting_energy: float = 2.6e6,
        glass_flow: float = 2.8e-4,
        start_distance: float = 3.0,
    ) -> None:
        checks = {
            "nitrogen_fraction": 0.0 <= nitrogen_fraction < 1.0,
            "preheat_high": DESIGN.glass_temperature > preheat_high > preheat_low > 300.0,
            "demand_high": demand_high > demand_low > 0.0,
            "samples": int(samples) == samples and samples >= 4,
            "forgetting": 0.0 < forgetting <= 1.0,
            "initial_covariance": initial_covariance > 0.0,
        }
        for name, ok in checks.items():
            if not ok:
                raise HgdlRuntimeError(f"FurnaceWorld: parameter {name} out of range")
        self.design: FurnaceDesign = DESIGN
        self.nitrogen_fraction = float(nitrogen_fraction)
        self.preheat_range = (float(preheat_low), float(preheat_high))
        self.demand_range = (float(demand_low), float(demand_high))
        self.samples = int(samples)
        self.sample_period = float(sample_period)
        self.reversal_period = float(reversal_period)
        self.dither = (float(dither_flow), float(dither_air))
        self.flame_noise = float(flame_noise)
        self.exchange_noise = float(exchange_noise)
        self.temperature_noise = float(temperature_noise)
        self.length_noise = float(length_noise)
        self.oxygen_noise = float(oxygen_noise)
        self.analyzer_noise = float(analyzer_noise)
        #: P(0) / I and mu of the three estimators (built when an algorithm first reads one)
        self._rls_settings = (initial_covariance, forgetting)
        # The plant starts at the nominal point.
        self.fuel_flow = DESIGN.fuel_flow_ref
        self.excess_air = 1.05
        self.nitrogen = 0.0
        # Per task run (drawn for begin_task when the plant first needs them: draws.py).
        self._phase = 0.0
        self._exchange = 1.0
        self._demand = 0.5 * (demand_low + demand_high)
        #: the draws owed as of ``_mark`` begun task runs of ``_group`` (see ``_undrawn``)
        self._group: _Begun | None = None
        self._owed = 0
        self._mark = 0
        #: this world's place among the generators of ``_group`` (its generator is read when a
        #: draw is made: a batch's generators may be made only then,
        #: hgdl.runtime.streams.PlantStreams)
        self._at = 0
        self.window = None
        self.non_melted = NonMelted(melting_energy=float(melting_energy),
                                    flow=float(glass_flow), start_distance=float(start_distance),
                                    distance=float(start_distance))
        self.applied_heat = None

    def _rls(self, theta: np.ndarray) -> RecursiveLeastSquares:
        """An estimator starting from the design model's ``theta``: P(0) a multiple of I."""
        covariance, forgetting = self._rls_settings
        n = theta.size
        return RecursiveLeastSquares(theta[None, :].copy(), covariance * np.eye(n)[None],
                                     forgetting)

    # The on-line estimators of (M1)-(M3), each built from the design models (estimators.py) when
    # first read: a table-driven scenario, whose world only feeds the triggers, builds none.
    @cached_property
    def energy(self) -> RecursiveLeastSquares:
        """The RLS estimator of the energy-balance model (M1)."""
        return self._rls(design_models(*self.preheat_range).theta)

    @cached_property
    def flame(self) -> RecursiveLeastSquares:
        """The RLS estimator of the flame-length model (M2)."""
        return self._rls(design_models(*self.preheat_range).gamma)

    @cached_property
    def pollutant(self) -> RecursiveLeastSquares:
        """The RLS estimator of the nitric-oxide model (M3)."""
        return self._rls(design_models(*self.preheat_range).beta)

    # The fields a task run's beginning sets or reads (besides the draws owed): setting one marks
    # the world's group not fresh, after the field, so that begin_tasks sees it changed.
    #: N2 mole fraction of the fuel in the current task run.
    nitrogen = _Counted[float]()
    #: N2 mole fraction of the fuel in state ``methane_n2``.
    nitrogen_fraction = _Counted[float]()
    #: The current task run's measurements (None until :func:`measure_windows`).
    window = _Counted[Window | None]()
    #: The aggregates of this sample function (:mod:`hgdl.plants.furnace.batch`).
    non_melted = _Counted[NonMelted]()
    #: The true heat to the glass at the last optimizer's set points, which hold until the
    #: next one moves them (None: none ran yet), W.
    applied_heat = _Counted[float | None]()

    @property
    def _undrawn(self) -> int:
        """Task runs begun whose draws are still to be made, from generator ``_rng``: those
        owed when the world last joined its group, and the group's task runs begun since."""
        group = self._group
        return self._owed if group is None else self._owed + group.begun - self._mark

    @_undrawn.setter
    def _undrawn(self, value: int) -> None:
        self._owed = value
        self._mark = 0 if self._group is None else self._group.begun

    # ------------------------------------------------------------------ runtime hooks
    def begin_task(self, state: Mapping[str, str], rng: np.random.Generator) -> None:
        """Start a task run: true fuel, regenerator phase, heat demand, batch-blanket factor.

        One run (the on-line learner, which saves its generator's state with its own) draws
        them at once; :meth:`begin_tasks` when the plant first needs them.
        """
        type(self).begin_tasks(Batch(np.zeros(1, dtype=np.int64), 0, (self,), (rng,), (state,)))
        settle([self])

    @classmethod
    def begin_tasks(cls, batch: Batch) -> None:
        """:meth:`begin_task` of every world of ``batch`` in one call (the batched hook of
        :mod:`hgdl.runtime.world_hooks`).

        The task run's random quantities (regenerator phase, heat demand, batch-blanket factor)
        are drawn from the run's generator when the plant first needs them (:func:`settle`),
        in the order and with the values of drawing them here: a table-driven scenario, where
        the world only gives the triggers their features, draws none.

        While no world's fuel, fuel fraction, window, aggregates or applied set points were set
        since the last call for the same worlds (the same tuple), generators and states, and
        no optimizer applied set points to them (no batch balance to advance), a task run begun
        changes only the draws owed: one count for the whole group (:class:`_Begun`), not a
        loop over the worlds.
        """
        if not batch.worlds:
            return
        group = batch.worlds[0]._group
        if (group is not None and group.fresh and group.resting
                and group.worlds is batch.worlds and group.rngs is batch.rngs
                and group.states == batch.states):
            group.begun += 1
            return
        rngs = batch.rngs
        group = _Begun(batch.worlds, rngs, batch.states)
        if len(rngs) != len(batch.worlds):
            raise ValueError(f"FurnaceWorld.begin_tasks: {len(batch.worlds)} worlds, "
                             f"{len(rngs)} generators")
        # (setting ``nitrogen`` first marks the world's last group not fresh: it leaves it)
        for i, (w, state) in enumerate(zip(batch.worlds, batch.states, strict=True)):
            fuel = state.get("fuel", "methane")
            if fuel == "methane":
                w.nitrogen = 0.0
            elif fuel == "methane_n2":
                w.nitrogen = w.nitrogen_fraction
            else:
                raise HgdlRuntimeError(f"FurnaceWorld: unknown fuel state '{fuel}'")
            if w.applied_heat is not None:  # the last task run's batch balance
                w.non_melted.advance(w.demand, w.applied_heat, w.task_duration)
                group.resting = False
            last = w._group
            if (w._undrawn and last is not None and (last.rngs is not rngs or w._at != i)
                    and last.rngs[w._at] is not rngs[i]):
                settle([w])  # another generator: the draws due from the last one first
            owed = w._undrawn + 1
            w._at = i
            w._group = group
            w._owed, w._mark = owed, 0
            w.window = None
        group.fresh = True

    @property
    def _rng(self) -> np.random.Generator | None:
        """The generator of this world's draws (None before its first task run)."""
        group = self._group
        return None if group is None else group.rngs[self._at]

    def _draw(self) -> float:
        """Make the draws of the task runs begun so far; returns ln kappa of the last one."""
        rng, log_kappa = self._rng, 0.0
        assert rng is not None
        low, high = self.demand_range
        for _ in range(self._undrawn):
            self._phase = rng.random()
            self._demand = low + (high - low) * rng.random()  # rng.uniform(low, high), bit for bit
            log_kappa = self.exchange_noise * rng.standard_normal()
        self._undrawn = 0
        return log_kappa

    @property
    def phase(self) -> float:
        """Regenerator phase at the window's first sample, in firing periods (per task run)."""
        if self._undrawn:
            settle([self])
        return self._phase

    @phase.setter
    def phase(self, value: float) -> None:
        if self._undrawn:
            settle([self])
        self._phase = value

    @property
    def demand(self) -> float:
        """Heat-to-glass demand Qg_d of the task run, W."""
        if self._undrawn:
            settle([self])
        return self._demand

    @property
    def exchange(self) -> float:
        """Batch-blanket factor kappa of the task run (ln kappa ~ N(0, exchange_noise^2))."""
        if self._undrawn:
            settle([self])
        return self._exchange

    @property
    def task_duration(self) -> float:
        """The time a task run covers, s."""
        return self.samples * self.sample_period

    def features(self) -> dict[str, float]:
        """The vision system's features of the non-melted aggregates (``commands`` triggers)."""
        return self.non_melted.features()

    @classmethod
    def features_of(cls, batch: Batch) -> dict[str, np.ndarray]:
        """:meth:`features` of every world of ``batch`` as arrays (the batched hook).

        The worlds' aggregates are looked up once for the tuple of worlds that began their
        task runs together while no field of theirs was set (a new ``non_melted``, say): they
        are kept by the group (:class:`_Begun`), not by this module, so groups of runs on
        threads share nothing."""
        worlds = batch.worlds
        group = worlds[0]._group if worlds else None
        if group is None or not group.fresh or group.worlds is not worlds:
            return features_of(tuple(w.non_melted for w in worlds))
        if group.aggregates is None:
            group.aggregates = tuple(w.non_melted for w in worlds)
        return features_of(group.aggregates)

    def measured(self) -> Window:
        """The current task run's window (after :func:`measure_windows`)."""
        if self.window is None:
            raise HgdlRuntimeError("FurnaceWorld: no measurements yet in this task run")
        return self.window

    # ------------------------------------------------------------------ plant
    def preheat_at(self, sample: np.ndarray | float) -> np.ndarray:
        """Air preheat at a sample index of the current window: the regenerator cools linearly
        from ``preheat_high`` to ``preheat_low`` over each firing period, then reverses."""
        low, high = self.preheat_range
        t = self.phase + np.asarray(sample, dtype=float) * self.sample_period / self.reversal_period
        return high - (high - low) * np.mod(t, 1.0)

    @property
    def application_preheat(self) -> float:
        """Air preheat when the optimizer's set points are applied (end of the window), K."""
        return float(self.preheat_at(self.samples))

    def glass_radiation(self, gas: np.ndarray, crown: np.ndarray, glass: np.ndarray) -> np.ndarray:
        """Heat-to-glass soft sensor from the gas, crown and glass temperatures, W.

        Inverts (F6)-(F7) with the design exchange area: the gas temperature's fourth power is
        taken as the mean of the gas reading's and the one implied by the crown reading.
        """
        a = self.design.crown_weight
        g4 = glass**4
        te4 = 0.5 * (gas**4 + (crown**4 - (1.0 - a) * g4) / a)
        return STEFAN_BOLTZMANN * self.design.exchange_area * (te4 - g4)


def measure_windows(worlds: Sequence[FurnaceWorld], rngs: Sequence[np.random.Generator]) -> None:
    """Make sure every world has its current task run's :class:`Window` (vectorized over runs).

    Each run's noise is drawn from its own generator, in a fixed order, so the result does not
    depend on which runs share the call.  Worlds that already have a window keep it.
    """
    settle(worlds)
    todo = [i for i, w in enumerate(worlds) if w.window is None]
    if not todo:
        return
    ws = [worlds[i] for i in todo]
    n = ws[0].samples
    if any(w.samples != n for w in ws):  # pragma: no cover - one machine, one world setting
        for i in todo:
            measure_windows([worlds[i]], [rngs[i]])
        return
    noise = np.stack([rngs[i].standard_normal((n, _SAMPLE_NOISES)) for i in todo])
    signs = np.stack([2.0 * rngs[i].integers(0, 2, (n, 2)) - 1.0 for i in todo])
    col = np.array
    v0 = col([w.fuel_flow for w in ws])[:, None]
    lam0 = col([w.excess_air for w in ws])[:, None]
    dv = col([w.dither[0] for w in ws])[:, None]
    dl = col([w.dither[1] for w in ws])[:, None]
    design = ws[0].design
    v = np.clip(v0 * (1.0 + dv * signs[..., 0]), design.fuel_flow_min, design.fuel_flow_max)
    lam = np.clip(lam0 + dl * signs[..., 1], design.excess_air_min, design.excess_air_max)
    k = np.arange(n)
    ta = np.stack([w.preheat_at(k) for w in ws])
    z = col([w.nitrogen for w in ws])[:, None]
    kappa = col([w.exchange for w in ws])[:, None]
    flame_sd = col([w.flame_noise for w in ws])[:, None]
    truth = steady_state(v, lam, ta, z, kappa, flame_sd * noise[..., 0], design)
    t_sd = col([w.temperature_noise for w in ws])[:, None]
    window = Window(
        fuel_flow=v,
        excess_air=lam,
        preheat=ta,
        truth=truth,
        gas_temperature=truth.gas_temperature + t_sd * noise[..., 1],
        crown_temperature=truth.crown_temperature + t_sd * noise[..., 2],
        glass_temperature=design.glass_temperature + t_sd * noise[..., 3],
        flame_length=truth.flame_length
        * (1.0 + col([w.length_noise for w in ws])[:, None] * noise[..., 4]),
        oxygen=truth.oxygen + col([w.oxygen_noise for w in ws])[:, None] * noise[..., 5],
        nitric_oxide=truth.nitric_oxide
        * (1.0 + col([w.analyzer_noise for w in ws])[:, None] * noise[..., 6]),
    )
    for j, w in enumerate(ws):
        w.window = _row(window, j)


def _row(window: Window, j: int) -> Window:
    """Run j's part of a batched window, kept with a leading axis of length 1."""
    def take(a: np.ndarray) -> np.ndarray:
        return a[j : j + 1]

    truth = FurnaceState(**{f: take(getattr(window.truth, f))
                            for f in window.truth.__dataclass_fields__})
    fields = {f: take(getattr(window, f)) for f in window.__dataclass_fields__ if f != "truth"}
    return Window(truth=truth, **fields)


def stacked(worlds: Sequence[FurnaceWorld], field: str) -> np.ndarray:
    """A window field of several worlds, shape (b, N)."""
    return np.concatenate([getattr(w.measured(), field) for w in worlds])


def stacked_truth(worlds: Sequence[FurnaceWorld], field: str) -> np.ndarray:
    """A field of the windows' true plant states, shape (b, N)."""
    return np.concatenate([getattr(w.measured().truth, field) for w in worlds])


def gather(worlds: Sequence[FurnaceWorld], name: str) -> RecursiveLeastSquares:
    """The named estimator of several worlds as one batched RLS (copies)."""
    parts = [getattr(w, name) for w in worlds]
    return RecursiveLeastSquares(
        np.concatenate([p.theta for p in parts]),
        np.concatenate([p.covariance for p in parts]),
        parts[0].forgetting,
        parts[0].trace_limit,
    )


def scatter(worlds: Sequence[FurnaceWorld], name: str, rls: RecursiveLeastSquares) -> None:
    """Store a batched RLS back into the worlds, row by row."""
    for j, w in enumerate(worlds):
        est = getattr(w, name)
        est.theta = rls.theta[j : j + 1].copy()
        est.covariance = rls.covariance[j : j + 1].copy()


def window_regressors(worlds: Sequence[FurnaceWorld]) -> dict[str, np.ndarray]:
    """Regressors of (M1)-(M3) over the windows, shapes (b, N, n)."""
    v = stacked(worlds, "fuel_flow")
    lam = stacked(worlds, "excess_air")
    ta = stacked(worlds, "preheat")
    o2 = np.maximum(stacked(worlds, "oxygen"), 1e-4)
    length = np.maximum(stacked(worlds, "flame_length"), 0.1)
    return {
        "energy": np.stack(energy_regressors(v, lam, ta), axis=-1),
        "flame": np.stack(flame_regressors(v, lam), axis=-1),
        "pollutant": np.stack(no_regressors(o2, length, ta), axis=-1),
    }


__all__ = [
    "FurnaceWorld",
    "MW",
    "PPM",
    "Window",
    "gather",
    "measure_windows",
    "scatter",
    "settle",
    "stacked",
    "stacked_truth",
    "window_regressors",
]
