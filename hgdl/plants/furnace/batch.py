"""Non-melted batch in the furnace and the second command's algorithms (thesis section 7.1.1).

The thesis: "Monitoring the location and motion of non melted materials which may be located
in, or moving towards, forbidden regions is possible through a video camera momentarily entering
the furnace. A barrier of air bubblers is used to prevent the flow of those aggregates of non
melted material to reach the furnace outlet. ... The differential control provided to each
furnace burner can also be used to melt the aggregates", and the command *Remove Non Melted
Materials* "will be activated only if the materials are too big and too close to the Fining
Area".  It does not give the task of that command ("This information is to be used later by the
task translating Remove Non Melted Materials"); hgdl's model and algorithms below are its own.

Model (per sample function, updated at the start of every task run from the last one):

* the batch fed during a task run needs the demanded heat Qg_d to melt; what the glass did not
  receive, ``(Qg_d - Qg) dt``, leaves ``(Qg_d - Qg) dt / melting_energy`` kg unmelted, and a
  surplus melts that much of the aggregates: ``M <- max(0, M + (Qg_d - Qg) dt / h)`` with ``Qg``
  the true heat to the glass at the set points the last optimizer (regular operation) applied,
  held while the other command runs, and Qg_d the demand of the task run that just ended;
* the aggregates float as a layer ``layer`` m thick of bulk density ``density``: area
  ``A = M / (density layer)``;
* they drift with the glass's forward flow towards the fining area, ``D <- D - v dt`` while
  ``M > 0`` (a fresh set starts at ``start_distance`` from it).

Features (``FurnaceWorld.features()``): ``unmelted_area`` m^2 and ``fining_distance`` m, the
vision system's "area" and "the extent of the danger of reaching the neighborhood of the
bubblers".

Algorithms of *Remove Non Melted Materials* (batched implementations):

* a51 ``locate_non_melted``: a camera pass; outputs the area estimate's error (relative noise
  ``camera_noise``, 10 %);
* a61 ``raise_bubbler_barrier``: more bubbler air holds the aggregates back: the drift of this
  task run is cancelled and they are pushed ``push`` m back (with 30 % spread); outputs the
  distance to the fining area;
* a71 ``differential_firing``: the burners over the aggregates fire a fraction ``boost`` (50 %)
  of the demand more for the task run; that heat, times a melting efficiency with 30 % spread, melts
  ``boost Qg_d dt eff / h`` kg; outputs the remaining area.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hgdl.plants.furnace.draws import settle
from hgdl.protocol import Batch, batched


class _Found:
    """:func:`features_of`'s arrays for one tuple of aggregates, ``valid`` while no field of any
    of them was set since (each :class:`NonMelted` refers to the one that holds it, as
    ``_found``, and a field set clears it): the states' own, not this module's, so groups of
    runs on threads share nothing."""

    __slots__ = ("states", "arrays", "valid")

    def __init__(self, states: tuple[NonMelted, ...], arrays: dict[str, np.ndarray]) -> None:
        self.states, self.arrays, self.valid = states, arrays, True


@dataclass
class NonMelted:
    """The aggregates of one sample function and the model's constants."""

    melting_energy: float = 2.6e6  # J/kg, batch to glass (soda-lime: about 2.2-2.7 MJ/kg)
    density: float = 1500.0  # kg/m^3, bulk density of batch
    layer: float = 0.05  # m, thickness of the floating aggregates
    flow: float = 2.8e-4  # m/s, forward flow of the glass surface (about 1 m/h)
    start_distance: float = 3.0  # m, from a fresh set of aggregates to the fining area
    camera_noise: float = 0.1
    push: float = 0.3  # m, bubbler barrier
    boost: float = 0.5  # extra firing fraction over the aggregates
    mass: float = 0.0  # kg
    distance: float = 3.0  # m
    held: bool = False  # the bubblers held the aggregates in the current task run

    def __setattr__(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)
        found = self.__dict__.get("_found")  # after the field: its arrays no longer hold
        if found is not None:
            found.valid = False

    @property
    def area(self) -> float:
        return self.mass / (self.density * self.layer)

    def advance(self, demand: float, heat_to_glass: float, duration: float) -> None:
        """One task run's balance and drift (module docstring)."""
        self.mass = max(0.0, self.mass + (demand - heat_to_glass) * duration
                        / self.melting_energy)
        if self.mass == 0.0:
            self.distance = self.start_distance
        elif not self.held:
            self.distance = max(0.0, self.distance - self.flow * duration)
        self.held = False

    def features(self) -> dict[str, float]:
        return {"unmelted_area": self.area, "fining_distance": self.distance}


def features_of(states: Sequence[NonMelted]) -> dict[str, np.ndarray]:
    """:meth:`NonMelted.features` of several sample functions, as arrays (the same values).

    The arrays are read-only: while no field of these states was set since the last call for
    the same states (a table-driven scenario, where nothing moves the aggregates), the same
    arrays are returned again (:class:`_Found`).
    """
    last = states[0].__dict__.get("_found") if len(states) else None
    if (last is not None and last.valid
            and (last.states is states or (len(last.states) == len(states)
                                           and all(map(operator.is_, last.states, states))))):
        return last.arrays
    arrays = {"unmelted_area": np.array([s.area for s in states], dtype=float),
              "fining_distance": np.array([s.distance for s in states], dtype=float)}
    for column in arrays.values():
        column.flags.writeable = False
    found = _Found(states if isinstance(states, tuple) else tuple(states), arrays)
    for s in found.states:
        before = s.__dict__.get("_found")
        if before is not None:  # it no longer hears of this state's fields
            before.valid = False
        s.__dict__["_found"] = found
    return arrays


def _worlds(batch: Batch) -> list:
    worlds = list(batch.worlds)
    if not all(hasattr(w, "non_melted") for w in worlds):
        from hgdl.errors import HgdlRuntimeError

        raise HgdlRuntimeError(
            "the furnace algorithms need the world model hgdl.plants.furnace:FurnaceWorld")
    settle(worlds)  # the begun task runs' draws before this algorithm's
    return worlds


def _batch(batch: Batch) -> list[NonMelted]:
    return [w.non_melted for w in _worlds(batch)]


@batched
def locate_non_melted(batch: Batch) -> dict[str, np.ndarray]:
    """a51: the camera's area estimate; returns its error |A^ - A|, m^2."""
    states = _batch(batch)
    noise = np.array([rng.standard_normal() for rng in batch.rngs])
    area = np.array([s.area for s in states])
    sd = np.array([s.camera_noise for s in states])
    return {"area_error": np.abs(area * sd * noise)}


@batched
def raise_bubbler_barrier(batch: Batch) -> dict[str, np.ndarray]:
    """a61: the bubbler barrier holds and pushes the aggregates back; returns the distance to
    the fining area, m."""
    states = _batch(batch)
    out = []
    for s, rng in zip(states, batch.rngs, strict=True):
        if s.mass > 0.0:
            s.distance = min(s.start_distance,
                             s.distance + s.push * max(0.0, 1.0 + 0.3 * rng.standard_normal()))
            s.held = True
        out.append(s.distance)
    return {"fining_distance": np.array(out)}


@batched
def differential_firing(batch: Batch) -> dict[str, np.ndarray]:
    """a71: extra firing over the aggregates melts part of them; returns the remaining area,
    m^2."""
    worlds = _worlds(batch)
    out = []
    for w, rng in zip(worlds, batch.rngs, strict=True):
        s = w.non_melted
        efficiency = max(0.0, 1.0 + 0.3 * rng.standard_normal())
        melted = s.boost * w.demand * w.task_duration * efficiency / s.melting_energy
        s.mass = max(0.0, s.mass - melted)
        out.append(s.area)
    return {"unmelted_area": np.array(out)}
