"""How the machine observes the state of its environment: the estimators a file declares.

Thesis 5.5 and steps 8-9 of the execution algorithm (5.7): each primitive event determines the
state it sees before its reinforcement, and each production subset composes its macro-state from
the estimates of the events it depends on.  A state variable is seen in one of four ways:

* the true value (``observed yes``), or the initial value forever (``observed no``);
* a :class:`Sensor`: a noisy reading drawn from a confusion table Pr{reading | true value},
  taken as the value, or (``filter``) fed to a hidden-Markov-model filter over the machine's own
  model of the variable's chain, the machine acting on the most probable value or (``act by
  belief``) on a value drawn from the belief (:mod:`hgdl.theory.filtering`);
* a :class:`Monitor`: a Python callable (the thesis's monitoring algorithm, design step 9) that
  receives the run's world model and returns the estimated value.

``estimate VARIABLE by NAME`` in the environment says which estimator every event and subset
that sees the variable uses; in an event it overrides that for the event; in a command,
``estimate PREMISE VARIABLE from EVENT`` makes the subset's macro-state take the event's estimate.
This module holds the frozen declarations; :mod:`hgdl.model.bind_observation` checks them and
:mod:`hgdl.runtime.estimation` runs them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import field
from typing import Any

from hgdl.errors import Span
from hgdl.records import frozen

__all__ = ["ACTS", "Estimator", "Monitor", "Sensor", "Source", "TRUE", "INITIAL", "source_of"]

#: what a filtered sensor's machine acts on (``act by NAME``); the first is the default
ACTS = ("most_probable", "belief")


@frozen
class Sensor:
    """``sensor NAME of VARIABLE { value: [...], ... } [filter [{ ... }]] [act by belief]``.

    ``confusion[i][k]`` = Pr{reading = value k | true value i}, in the variable's value order.
    ``model`` is the machine's own transition matrix for the HMM filter (the variable's declared
    chain when ``filter`` has no rows), None for an unfiltered sensor.
    """

    name: str
    variable: str
    confusion: tuple[tuple[float, ...], ...]
    model: tuple[tuple[float, ...], ...] | None = None
    span: Span | None = None
    #: what the machine acts on (filtered sensors): ``most_probable`` argmax_j b_n(j), or
    #: ``belief`` a state drawn from b_n with one uniform of the sensor stream (docs/state.md)
    act: str = ACTS[0]

    @property
    def filtered(self) -> bool:
        return self.model is not None

    @property
    def perfect(self) -> bool:
        """An identity confusion table: the reading is the true value."""
        return all(
            row[i] == 1.0 and sum(row) == 1.0 for i, row in enumerate(self.confusion)
        )


@frozen
class Monitor:
    """``monitor NAME of VARIABLE package.module:function(parameters)``.

    ``function(world, rng, **parameters)`` returns the variable's estimated value (one of its
    values, as text), or, with a ``classify`` clause, its features (a mapping of names to
    numbers) that ``classifier = (classify, its parameters)`` maps to the value as
    ``classify(features, **parameters)`` (thesis design step 9: monitoring algorithms whose
    outputs are features); it is called once per task run of every sample function, after the
    world model's ``begin_task``.
    """

    name: str
    variable: str
    path: str
    function: Callable[..., Any]
    parameters: Mapping[str, float] = field(default_factory=dict)
    span: Span | None = None
    classifier: tuple[Callable[..., Any], Mapping[str, float]] | None = None
    #: the classifier's import path (``package.module:function``), "" without one
    classifier_path: str = ""


Estimator = Sensor | Monitor

#: Where a variable's believed value comes from: the true value, the initial value, or an
#: estimator (its name).
Source = str
TRUE: Source = "=true"
INITIAL: Source = "=initial"


def source_of(
    variable: str,
    observed: bool,
    environment: Mapping[str, str],
    own: Mapping[str, str] | None = None,
) -> Source:
    """The source of ``variable`` for one event or subset: its own ``estimate`` declaration,
    else the environment's, else the true value (``observed yes``) or the initial one."""
    if own and variable in own:
        return own[variable]
    if variable in environment:
        return environment[variable]
    return TRUE if observed else INITIAL
