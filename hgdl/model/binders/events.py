"""Binding of primitive events and their algorithms: outputs, specification, probabilities,
parameters in SI, reliability tables, priors, and the costs normalized over groups (Appendix A)."""

from __future__ import annotations

import math

from hgdl.errors import Span
from hgdl.language import expressions as ex
from hgdl.language import syntax as sx
from hgdl.language import units
from hgdl.model import checks as ck
from hgdl.model import machine as m
from hgdl.model.bind_observation import bind_estimates
from hgdl.model.binders.blocks import SettingsBinder
from hgdl.model.binders.context import Binder
from hgdl.model.binders.environment import EnvironmentBinder
from hgdl.model.binders.implementations import ImplementationBinder
from hgdl.model.drafts import AlgorithmDraft, EventDraft

#: The items an event and an algorithm hold at most once, with their names in messages.
_EVENT_ITEMS: tuple[tuple[type, str], ...] = (
    (sx.Sees, "sees"), (sx.Outputs, "outputs"), (sx.Spec, "spec"),
    (sx.OnFailure, "on failure"), (sx.Learning, "learning"))
_ALGORITHM_ITEMS: tuple[tuple[type, str], ...] = (
    (sx.Parameters, "parameters"), (sx.Cost, "cost"), (sx.Reliability, "reliability"),
    (sx.ImportRef, "implementation"), (sx.Prior, "prior"), (sx.Probability, "probability"))


class EventBinder(Binder):
    """Binds the events named ``names`` (in the order of the file)."""

    def __init__(self, d: ck.Diagnostics, source: str | None, names: list[str],
                 settings: SettingsBinder, environment: EnvironmentBinder,
                 implementations: ImplementationBinder) -> None:
        super().__init__(d, source)
        self.names = names
        self.known = frozenset(names)  # membership; the list orders the suggestions
        self.settings = settings
        self.environment = environment
        self.implementations = implementations
        self.sees_broken = False

    def normalize_groups(self, items: list[sx.Normalize]) -> dict[str, int]:
        """Event -> index of its normalization group."""
        groups: dict[str, int] = {}
        where: dict[str, Span] = {}
        for gi, item in enumerate(items):
            for n in item.events:
                if n.text not in self.known:
                    self.d.error(f"unknown event '{n.text}'{ck.suggest(n.text, self.names)}",
                                 n.span)
                elif n.text in groups:
                    self.d.error(f"event '{n.text}' is already normalized (at "
                                 f"{where[n.text].line}:{where[n.text].column})", n.span)
                else:
                    groups[n.text] = gi
                    where[n.text] = n.span
        return groups

    def events(self, events: list[sx.Event], groups: dict[str, int],
                ) -> list[m.PrimitiveEvent]:
        drafts: list[EventDraft] = []
        seen: set[str] = set()
        for e in events:
            if e.name.text in seen:
                continue
            seen.add(e.name.text)
            drafts.append(self._event(e))
        self._costs(drafts, groups)
        return [dft.freeze() for dft in drafts]

    def _event(self, e: sx.Event) -> EventDraft:
        owner = f"event '{e.name.text}'"
        sees_item, outs_item, spec_item, fail_item, learn_item = ck.check_singles(
            e.items, _EVENT_ITEMS, owner, self.d)
        sees: list[str] = []
        self.sees_broken = False
        if sees_item is not None:
            ck.check_unique(sees_item.variables, "variable", self.d, f"'sees' of {owner}")
            for n in sees_item.variables:
                if n.text not in self.environment.domains:
                    self.environment.unknown_variable(n)
                    self.sees_broken = True
                elif n.text not in sees:
                    sees.append(n.text)
        outputs: list[m.Output] = []
        dims: dict[str, units.Dimension] = {}
        if outs_item is not None:
            ck.check_unique((o.name for o in outs_item.outputs), "output", self.d, owner)
            for o in outs_item.outputs:
                if o.name.text in dims:
                    continue
                dims[o.name.text] = self.dimension(o.unit) or units.DIMENSIONLESS
                outputs.append(m.Output(o.name.text, o.unit.text if o.unit else None, o.span))
        spec = None
        if spec_item is not None:
            t = ex.check(spec_item.expr, dims, self.d.items, noun="output", owner=owner,
                         source=self.source)
            if t.known and not t.condition:
                self.d.error("a specification must be a condition (e.g. 'error < 5 mm'), not a "
                             "number", spec_item.expr.span)
            spec = ex.CompiledSpecification(spec_item.source, spec_item.expr,
                                            ex.names_in(spec_item.expr))
        on_failure = "continue"
        if fail_item is not None:
            on_failure = ck.check_choice(fail_item.value, ("continue", "abort"), "on failure",
                                         self.d) or "continue"
        algs_syntax = [i for i in e.items if isinstance(i, sx.Algorithm)]
        ck.check_unique((a.name for a in algs_syntax), "algorithm", self.d, owner)
        if not algs_syntax:
            self.d.error(f"{owner} has no algorithm", e.name.span)
        algorithms: list[AlgorithmDraft] = []
        names: set[str] = set()
        for a in algs_syntax:
            if a.name.text not in names:
                names.add(a.name.text)
                algorithms.append(self._algorithm(e, a, tuple(sees)))
        if spec is None and any(a.implementation is not None for a in algorithms):
            self.d.error(f"{owner} has algorithms with an implementation but no 'spec' to turn "
                         "their outputs into success or failure", e.name.span)
        given = [a.given_probability for a in algorithms]
        probs = ck.check_probabilities(
            [g.value if g is not None else None for g in given],
            [g.span for g in given if g is not None], f"the algorithms of {owner}", e.name.span,
            self.d) if algorithms else ()
        for draft, p in zip(algorithms, probs or (1.0,) * len(algorithms), strict=False):
            draft.probability = p
        overrides = {}
        if learn_item is not None:
            overrides = self.settings.learning_values(learn_item, owner, ("bottom",))
        estimates = bind_estimates(e.items, self.environment.estimators, self.environment.domains,
                                   self.d, owner, sees)
        return EventDraft(
            name=e.name.text, title=e.title.text if e.title else "", description=e.description,
            outputs=tuple(outputs), specification=spec, sees=tuple(sees),
            on_failure=on_failure, span=e.name.span,  # type: ignore[arg-type]
            learning_overrides=overrides,
            algorithms=algorithms, estimates=estimates,
        )

    def _algorithm(self, e: sx.Event, a: sx.Algorithm, sees: tuple[str, ...]) -> AlgorithmDraft:
        owner = f"'{e.name.text}.{a.name.text}'"
        where = f"algorithm {owner}"
        p_item, c_item, r_item, i_item, pr, prob = ck.check_singles(
            a.items, _ALGORITHM_ITEMS, where, self.d)
        params: dict[str, float] = {}
        dims: dict[str, units.Dimension] = {}
        if p_item is not None:
            ck.check_unique((p.name for p in p_item.parameters), "parameter", self.d,
                            f"algorithm {owner}")
            for p in p_item.parameters:
                if p.name.text in params:
                    continue
                dim = self.dimension(p.unit)
                scale = units.resolve(p.unit).scale if dim is not None else 1.0
                params[p.name.text] = p.value.value * scale
                dims[p.name.text] = dim or units.DIMENSIONLESS
        raw, raw_dim, cost_span = 0.0, units.DIMENSIONLESS, a.name.span
        if c_item is not None:
            cost_span = c_item.span
            value, dim = self.value(c_item.expr, params, dims, f"algorithm {owner}", "cost")
            raw = value if value is not None else math.nan
            raw_dim = dim or units.DIMENSIONLESS
        reliability = None
        if r_item is not None and not self.sees_broken:
            reliability = ck.check_reliability_table(r_item, sees, self.environment.domains,
                                                     owner, self.d)
        implementation = self.implementations.implementation(e, a, i_item, params, dims,
                                                             r_item is not None)
        if r_item is None and implementation is None and i_item is None:
            self.d.error(f"algorithm {owner} has neither a reliability table nor an "
                         "implementation", a.name.span)
        if p_item is not None:
            ck.warn_unused_parameters(p_item, c_item, i_item, owner, self.d)
        prior, confidence = None, 0.0
        if pr is not None:
            prior = ck.check_fraction(pr.value, f"prior reliability of {owner}", self.d)
            if pr.confidence.value < 0 or not math.isfinite(pr.confidence.value):
                self.d.error(f"confidence W {pr.confidence.text} of {owner} must be >= 0",
                             pr.confidence.span)
            else:
                confidence = pr.confidence.value
        if prob is not None:
            ck.check_fraction(prob.value, f"probability of {owner}", self.d)
        return AlgorithmDraft(
            name=a.name.text, cost=raw, raw_cost=raw, description=a.description,
            parameters=params, reliability=reliability, implementation=implementation,
            prior=prior, confidence=confidence, span=a.name.span,
            given_probability=prob.value if prob is not None else None,
            cost_dimension=raw_dim, cost_span=cost_span,
        )

    def _costs(self, drafts: list[EventDraft], groups: dict[str, int]) -> None:
        """Appendix A: each raw cost of a group divided by the sum over the group's algorithms."""
        members: dict[int, list[tuple[str, AlgorithmDraft]]] = {}
        for dft in drafts:
            gi = groups.get(dft.name)
            for a in dft.algorithms:
                if gi is None:
                    dim = a.cost_dimension
                    if not dim.dimensionless:
                        self.d.error(f"cost of '{dft.name}.{a.name}' is in "
                                     f"{ex.describe_dimension(dim)}; a cost that is not "
                                     "normalized must have no unit", a.cost_span)
                    elif not math.isnan(a.raw_cost):
                        ck.check_normalized_costs(
                            {f"'{dft.name}.{a.name}'": a.raw_cost},
                            {f"'{dft.name}.{a.name}'": a.cost_span}, self.d,
                            f" (normalize it: normalize cost over {dft.name})")
                else:
                    members.setdefault(gi, []).append((dft.name, a))
        for group in members.values():
            if any(math.isnan(a.raw_cost) for _, a in group):
                continue
            dim0 = group[0][1].cost_dimension
            ok = True
            for ev, a in group[1:]:
                if a.cost_dimension != dim0:
                    self.d.error(f"cost of '{ev}.{a.name}' is in "
                                 f"{ex.describe_dimension(a.cost_dimension)} but the other costs "
                                 f"normalized with it are in {ex.describe_dimension(dim0)}",
                                 a.cost_span)
                    ok = False
            try:
                total = math.fsum(a.raw_cost for _, a in group)
            except OverflowError:
                total = math.inf
            if ok and not math.isfinite(total):
                self.d.error("the raw costs normalized together sum beyond the largest float "
                             "(about 1.8e308); express them in a larger unit",
                             group[0][1].cost_span)
                ok = False
            if not ok:
                continue
            if total == 0.0:
                for _, a in group:
                    a.cost = 0.0
                continue
            costs = {}
            spans = {}
            for ev, a in group:
                a.cost = a.raw_cost / total
                costs[f"'{ev}.{a.name}'"] = a.cost
                spans[f"'{ev}.{a.name}'"] = a.cost_span
            ck.check_normalized_costs(costs, spans, self.d, " after normalization (a negative "
                                      "raw cost?)")
