"""Checks of change detection on production subsets against the other learning settings.

A detector on a subset's automata (``detect`` in the subset's own ``learning`` block) restarts,
on an alarm, their estimates from their priors, and with ``restart all`` their probabilities.
Under indirect reinforcement a subset's automata have no estimates of their own: each
production's reliability and cost are its events' ((5.3)-(5.5), the J of (5.23)), so a restart
of estimates alone would change nothing; the language refuses it (under every scenario, since
the reinforcement may come from the scenario's learning) and asks for ``restart all`` or direct
reinforcement.
"""

from __future__ import annotations

from hgdl.language import syntax as sx
from hgdl.model.checks import Diagnostics
from hgdl.model.scheme_checks import Regimes, culprit, subset_blocks

__all__ = ["check_subset_detectors"]


def check_subset_detectors(doc: sx.Document, diags: Diagnostics, regimes: Regimes) -> None:
    """An error at each subset's ``detect`` that would restart nothing (module docstring),
    under every scenario (``regimes``, :func:`hgdl.model.scheme_checks.every_scenario`)."""
    blocks = subset_blocks(doc)
    reported: set[tuple[str, str]] = set()
    for _scenario, settings, under in regimes:
        for key, lr in settings.subset_learning.items():
            if lr.detector is None or lr.detector.reset_probabilities or key in reported:
                continue
            if lr.reinforcement == "direct":
                continue
            reported.add(key)
            span = culprit([blocks.get(key)], ("detect",))
            command, premise = key
            diags.error(
                f"detect in subset '{premise}' of command '{command}' restarts its estimates, "
                f"but under indirect reinforcement{under} its productions' estimates are its "
                "events' (5.23): write 'restart all' (its probabilities too) or "
                "'reinforcement direct'", span)
