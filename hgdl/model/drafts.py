"""Typed intermediate records of the binding stage: an event and its algorithms as bound from the
syntax, before the costs of their normalization groups are normalized (Appendix A) and the
algorithms' choice probabilities filled (Jaynes' principle), then frozen into the model."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import field
from typing import Any

from hgdl.errors import Span
from hgdl.language import syntax as sx
from hgdl.language import units
from hgdl.model import machine as m
from hgdl.records import record

__all__ = ["AlgorithmDraft", "EventDraft"]


@record
class AlgorithmDraft:
    """An algorithm bound from its syntax: its raw cost (with its dimension and where it was
    written) and the probability the file gives, if any; ``cost`` and ``probability`` are
    filled by the event's binding."""

    name: str
    raw_cost: float
    cost_dimension: units.Dimension
    cost_span: Span
    given_probability: sx.Number | None
    description: str = ""
    parameters: Mapping[str, float] = field(default_factory=dict)
    reliability: Mapping[m.StateKey, float] | None = None
    implementation: m.Implementation | None = None
    prior: float | None = None
    confidence: float = 0.0
    span: Span | None = None
    cost: float = math.nan
    probability: float = 0.0

    def freeze(self) -> m.Algorithm:
        """The model's algorithm (a cost left unknown by an error counts as 0)."""
        cost, raw = (0.0, 0.0) if math.isnan(self.cost) else (self.cost, self.raw_cost)
        return m.Algorithm(
            name=self.name, cost=cost, raw_cost=raw, probability=self.probability,
            description=self.description, parameters=self.parameters,
            reliability=self.reliability, implementation=self.implementation, prior=self.prior,
            confidence=self.confidence, span=self.span,
        )


@record
class EventDraft:
    """A primitive event bound from its syntax, with its algorithms' drafts."""

    name: str
    algorithms: list[AlgorithmDraft]
    title: str = ""
    description: str = ""
    outputs: tuple[m.Output, ...] = ()
    specification: Any = None
    sees: tuple[str, ...] = ()
    on_failure: m.OnFailure = "continue"
    span: Span | None = None
    learning_overrides: Mapping[str, Any] = field(default_factory=dict)
    estimates: Mapping[str, str] = field(default_factory=dict)

    def freeze(self) -> m.PrimitiveEvent:
        return m.PrimitiveEvent(
            name=self.name, algorithms=tuple(a.freeze() for a in self.algorithms),
            title=self.title, description=self.description, outputs=self.outputs,
            specification=self.specification, sees=self.sees, on_failure=self.on_failure,
            span=self.span, learning_overrides=self.learning_overrides,
            estimates=self.estimates,
        )
