"""Checks of the learning schemes against the other learning settings in force.

A scheme with a constant step (``pursuit``, ``lri``, ``lrp``: ``forgets_probabilities`` false
in :mod:`hgdl.schemes`) already forgets; the thesis's forgetting of probabilities
(``forgetting { algorithm / production }``, binding choice 3) does not apply to it.  Whether an
automaton combines the two is known only once the settings of the machine, the scenario and the
event's or subset's own ``learning`` block are merged (:func:`hgdl.model.settings
.effective_settings`), so the check runs on the bound machine, under every scenario, and reports
at the setting of the most specific block that brings the combination about.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from hgdl.errors import Span
from hgdl.language import syntax as sx
from hgdl.model.checks import Diagnostics
from hgdl.model.machine import Learning, MachineModel, Scenario, SchemeChoice
from hgdl.model.settings import Settings, effective_settings

__all__ = ["check_constant_steps", "culprit", "every_scenario", "subset_blocks"]

#: the settings in force without a scenario and under each, with the words that say which
Regimes = list[tuple[Scenario | None, Settings, str]]


def every_scenario(machine: MachineModel) -> Regimes:
    """``(scenario, effective settings, " under scenario 'NAME'" or "")`` for the machine alone
    and for each of its scenarios (the checks of the learning settings run under all)."""
    return [(s, effective_settings(machine, s), "" if s is None else f" under scenario '{s.name}'")
            for s in (None, *machine.scenarios)]


def subset_blocks(doc: sx.Document) -> dict[tuple[str, str], sx.Learning]:
    """Each production subset's own ``learning`` block, by (command, premise)."""
    return {
        (c.name.text, i.premise.text): i.learning
        for c in doc.items if isinstance(c, sx.Command)
        for i in c.items if isinstance(i, sx.SubsetLearning)
    }

#: per stage: the keys that set its scheme, its forgetting key and the kind of automata
_STAGES = {
    "bottom": (("scheme", "bottom_scheme"), "forgetting.algorithm", "algorithm"),
    "top": (("scheme", "top_scheme"), "forgetting.production", "production"),
}


def _block(items: Iterable[object]) -> sx.Learning | None:
    return next((i for i in items if isinstance(i, sx.Learning)), None)


def check_constant_steps(doc: sx.Document, machine: MachineModel, diags: Diagnostics,
                         regimes: Regimes) -> None:
    """An error for every setting that gives an automaton a constant-step scheme and the
    forgetting of its probabilities, under any scenario (``regimes``, :func:`every_scenario`;
    each setting reported once)."""
    top_block = _block(doc.items)
    events = {e.name.text: _block(e.items) for e in doc.items if isinstance(e, sx.Event)}
    subsets = subset_blocks(doc)
    scenarios = {s.name.text: _block(s.items) for s in doc.items if isinstance(s, sx.Scenario)}
    reported: set[tuple[int, int]] = set()
    for scenario, settings, under in regimes:
        outer = [top_block] if scenario is None else [scenarios.get(scenario.name), top_block]
        automata: list[tuple[str, str, Learning, sx.Learning | None]] = [
            ("bottom", f"event '{e.name}'", lr, events.get(e.name))
            for e, lr in zip(machine.events, settings.event_learning, strict=True)
        ]
        automata += [("top", f"subset '{premise}' of command '{command}'", lr,
                      subsets.get((command, premise)))
                     for (command, premise), lr in settings.subset_learning.items()]
        for stage, owner, lr, own in automata:
            scheme_keys, forget_key, kind = _STAGES[stage]
            choice = lr.bottom_scheme if stage == "bottom" else lr.top_scheme
            forget = lr.forgetting_algorithm if stage == "bottom" else lr.forgetting_production
            if forget == 1.0 or _forgets_probabilities(choice.name):
                continue
            span = culprit([own, *outer], (*scheme_keys, forget_key))
            where = (span.line, span.column) if span is not None else (0, 0)
            if where in reported:
                continue
            reported.add(where)
            diags.error(f"scheme {choice.name} has a constant step: forgetting {{ {kind} }} does "
                        f"not apply to it (the automata of {owner}{under}; remove the setting "
                        f"or choose another scheme)", span)


def _forgets_probabilities(scheme: str) -> bool:
    """Whether ``scheme`` applies the forgetting of probabilities; the thesis's scheme (the
    default, :class:`hgdl.model.machine.SchemeChoice`) does, and is answered without importing
    the registry (numpy), so that ``hgdl check`` of a machine naming no scheme stays light."""
    if scheme == SchemeChoice().name:
        return True
    from hgdl.schemes import registry

    return registry.scheme_class(scheme).forgets_probabilities


def culprit(blocks: Sequence[sx.Learning | None], keys: tuple[str, ...]) -> Span | None:
    """The span of the first setting among ``keys`` in the most specific block that has one."""
    for block in blocks:
        if block is None:
            continue
        for s in block.settings:
            if s.key in keys:
                return s.span
    return None
