"""Model checking exported machines with Storm (through stormpy, the optional extra ``verify``).

:func:`check` builds a PRISM text (:mod:`hgdl.export.prism`) with Storm and evaluates its
properties; a property of the form ``filter(avg, PHI, "LABEL")`` is PHI's value averaged over the
states labelled LABEL (one state for the ``"begin_..."`` labels hgdl writes), anything else its
value in the initial states (averaged when there are several).

Interval models (``[low, high]`` probabilities): Storm checks them as interval DTMCs/MDPs, with
nature resolving the intervals against the property's direction for a DTMC (``Pmin`` takes the
lowest, ``Pmax`` the highest) and *robustly* for an MDP (the scheduler optimises, nature takes
the worst).  Storm requires graph-preserving intervals (lower ends above 0); an interval that
touches 0 or 1 (no or all successes observed) is refused by it, and :func:`check` says so
(:class:`GraphNotPreserved`).
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hgdl.errors import HgdlError

__all__ = ["INSTALL", "StormMissing", "GraphNotPreserved", "PropertyValue", "check", "stormpy"]

INSTALL = "pip install 'hgdl[verify]'   (or: pip install stormpy)"


class StormMissing(HgdlError):
    """stormpy is not installed."""

    exit_code = 2

    def __init__(self) -> None:
        super().__init__(f"hgdl verify needs Storm's Python bindings: {INSTALL}")


class GraphNotPreserved(HgdlError):
    """Storm refuses interval models whose intervals can make a transition vanish."""

    exit_code = 1


def stormpy() -> Any:
    """The stormpy module, imported only here; :class:`StormMissing` when absent."""
    try:
        import stormpy as sp
    except ImportError:
        raise StormMissing() from None
    return sp


@contextlib.contextmanager
def _quiet() -> Iterator[list[str]]:
    """Silence Storm's C++ log lines (file descriptors 1 and 2); yield what it wrote."""
    import sys

    captured: list[str] = []
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        saved = [os.dup(1), os.dup(2)]
        os.dup2(tmp.fileno(), 1)
        os.dup2(tmp.fileno(), 2)
        try:
            yield captured
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            tmp.seek(0)
            captured.append(tmp.read().decode("utf-8", "replace"))


@dataclass(frozen=True)
class PropertyValue:
    """One property's name, text and value."""

    name: str
    formula: str
    value: float


_FILTER = re.compile(r'^\s*filter\(\s*avg\s*,\s*(.*)\s*,\s*"([^"]+)"\s*\)\s*$', re.S)
_NAMED = re.compile(r'^\s*"([^"]+)"\s*:\s*(.*)$', re.S)
_DIRECTION = re.compile(r"^\s*(?:P|R(?:\{[^}]*\})?)(min|max)\s*=", re.S)


def split_properties(text: str) -> list[tuple[str, str]]:
    """(name, formula) of each property of a properties file (``//`` comments, ``;`` ends)."""
    body = "\n".join(line.split("//", 1)[0] for line in text.splitlines())
    out = []
    for i, chunk in enumerate(p.strip() for p in body.split(";")):
        if not chunk:
            continue
        m = _NAMED.match(chunk)
        out.append((m.group(1), m.group(2).strip()) if m else (str(i + 1), chunk))
    return out


def check(
    model_text: str,
    properties: Sequence[tuple[str, str]],
    *,
    intervals: bool = False,
    kind: str = "dtmc",
) -> list[PropertyValue]:
    """Build ``model_text`` with Storm and evaluate ``properties`` ((name, formula) pairs).

    Raises:
        StormMissing: stormpy is not installed.
        GraphNotPreserved: an interval model with an interval touching 0.
        HgdlError: Storm rejected the model or a property (its message).
    """
    sp = stormpy()
    with tempfile.TemporaryDirectory(prefix="hgdl-verify-") as folder:
        path = Path(folder) / "model.prism"
        path.write_text(model_text, encoding="utf-8", errors="surrogateescape")
        with _quiet():
            try:
                program = sp.parse_prism_program(str(path))
                options = sp.BuilderOptions(build_full=True)
                value_type = sp.Interval if intervals else float
                model = sp.build_model[value_type](program, options=options)
            except RuntimeError as exc:
                raise HgdlError(f"Storm rejected the model: {exc}") from None
        results = []
        for name, formula in properties:
            m = _FILTER.match(formula)
            inner, label = (m.group(1), m.group(2)) if m else (formula, None)
            with _quiet():
                try:
                    prop = sp.parse_properties(inner, program)[0]
                    mode = None
                    if intervals:
                        direction = _DIRECTION.match(inner)
                        modes = sp.UncertaintyResolutionMode
                        if kind == "mdp":
                            mode = modes.ROBUST
                        elif direction is None:
                            raise HgdlError(
                                f"property {name}: an interval DTMC needs Pmin/Pmax or "
                                "Rmin/Rmax (which end nature takes)"
                            )
                        else:
                            mode = (modes.MINIMIZE if direction.group(1) == "min"
                                    else modes.MAXIMIZE)
                    result = sp.model_checking(model, prop.get_raw_formula(),
                                               uncertainty_resolution_mode=mode)
                except RuntimeError as exc:
                    text = str(exc)
                    if "graph-preservation" in text:
                        raise GraphNotPreserved(
                            "Storm checks interval models only when no interval reaches 0 "
                            "(graph preservation); an algorithm with no or all successes "
                            "observed has an interval touching 0 or 1"
                        ) from None
                    raise HgdlError(f"Storm: property {name}: {text}") from None
            states = (list(model.labeling.get_states(label)) if label is not None
                      else list(model.initial_states))
            if not states:
                raise HgdlError(f"property {name}: no state labelled {label!r}")
            value = sum(float(result.get_value(s)) for s in states) / len(states)
            results.append(PropertyValue(name, formula, value))
    return results


# --------------------------------------------------------------------------- reports


@dataclass(frozen=True)
class StateReport:
    """What ``hgdl verify`` reports for one true state (label ``state``)."""

    state: str
    occupancy: float
    values: dict[str, float]


def _label(prep: Any, key: tuple[str, ...]) -> str:
    names = prep.process.variable_names
    return ",".join(f"{v}={x}" for v, x in zip(names, key, strict=True)) or "-"


def _by_state(prep: Any, results: Sequence[PropertyValue]) -> dict[str, dict[str, float]]:
    """State label -> {property kind: value} for hgdl's properties ``"<kind>_<state>"``."""
    suffixes = {label[len("begin"):]: _label(prep, key) for key, label in _begin_labels(prep)}
    out: dict[str, dict[str, float]] = {lab: {} for lab in suffixes.values()}
    for r in results:
        kind, _, rest = r.name.partition("_")
        state = suffixes.get(f"_{rest}" if rest else "")
        if state is not None:
            out[state][kind] = r.value
    return out


def _begin_labels(prep: Any) -> list[tuple[tuple[str, ...], str]]:
    names = prep.process.variable_names
    return [(k, "begin" + "".join(f"_{v}_{x}" for v, x in zip(names, k, strict=True)))
            for k in prep.process.states]


def design_report(prep: Any) -> list[StateReport]:
    """Per true state: hgdl's optimal J, Storm's value of hgdl's optimal policy (a DTMC), Storm's
    global minimum over all policies (the MDP), the price of the hierarchical decomposition
    (their difference), and the success probabilities."""
    from hgdl.export.design import header_lines
    from hgdl.export.prism import render
    from hgdl.export.sources import optimal_policy

    head = header_lines(prep, "prism")
    mdp = render(prep.process, header=head)
    dtmc = render(prep.process, policy=optimal_policy(prep.optimum), header=head)
    glob = _by_state(prep, check(mdp.model, split_properties(mdp.properties), kind="mdp"))
    pol = _by_state(prep, check(dtmc.model, split_properties(dtmc.properties)))
    reports = []
    for key, px in zip(prep.process.states, prep.process.occupancy, strict=True):
        lab = _label(prep, key)
        cmd = prep.optimum.command(prep.process.command, None if lab == "-" else lab)
        j_hgdl = sum(t.optimal_probability * t.cost_function for t in cmd.tasks)
        reports.append(StateReport(lab, px, {
            "hgdl_J": j_hgdl,
            "storm_J_policy": pol[lab]["J"],
            "storm_J_min": glob[lab]["Jmin"],
            "price": pol[lab]["J"] - glob[lab]["Jmin"],
            "storm_P_policy": pol[lab]["P"],
            "storm_P_max": glob[lab]["Pmax"],
        }))
    return reports


def learned_report(prep: Any) -> list[StateReport]:
    """Per true state: Storm's and hgdl's success probability and J of the learned DTMC."""
    from hgdl.export.design import header_lines
    from hgdl.export.prism import render
    from hgdl.export.process import evaluate

    dtmc = render(prep.process, policy=prep.policy, header=header_lines(prep, "prism dtmc"))
    storm = _by_state(prep, check(dtmc.model, split_properties(dtmc.properties)))
    own = evaluate(prep.process, prep.policy)
    return [
        StateReport(_label(prep, k), px, {
            "storm_P": storm[_label(prep, k)]["P"],
            "storm_J": storm[_label(prep, k)]["J"],
            "hgdl_P": own[k].success,
            "hgdl_J": own[k].cost_function,
        })
        for k, px in zip(prep.process.states, prep.process.occupancy, strict=True)
    ]


def interval_report(prep: Any) -> tuple[list[StateReport], str]:
    """Per true state: the bounds the intervals allow, by hgdl's value iteration at the
    intervals' ends (:func:`hgdl.export.process.robust_values`) and by Storm where it accepts
    the interval model (no interval touching 0).

    With a policy (a learned machine, an interval DTMC): the least and greatest success
    probability and J.  Without (the design MDP): the robust values, best policy against the
    worst reliabilities: the greatest guaranteed success probability and the least guaranteed J.
    """
    from hgdl.export.design import header_lines
    from hgdl.export.prism import render
    from hgdl.export.process import robust_values

    assert prep.intervals is not None
    policy = prep.policy
    note = "Storm checked the interval model"
    storm: dict[str, dict[str, float]] | None = None
    model = render(prep.process, policy=policy, intervals=prep.intervals,
                   header=header_lines(prep, "prism interval"))
    try:
        storm = _by_state(prep, check(model.model, split_properties(model.properties),
                                      intervals=True, kind=model.kind))
    except GraphNotPreserved as err:
        note = f"Storm refused the interval model: {err.message}; hgdl's value iteration only"
    if policy is None:
        wanted = {"Pmax": ("success", "min"), "Jmin": ("J", "max")}
    else:
        wanted = {"Pmin": ("success", "min"), "Pmax": ("success", "max"),
                  "Jmin": ("J", "min"), "Jmax": ("J", "max")}
    own = {name: robust_values(prep.process, prep.intervals, policy=policy, objective=o,
                               nature=n) for name, (o, n) in wanted.items()}
    prefix = "robust_" if policy is None else ""
    reports = []
    for k, px in zip(prep.process.states, prep.process.occupancy, strict=True):
        lab = _label(prep, k)
        vals = {f"hgdl_{prefix}{name}": own[name][k] for name in wanted}
        if storm is not None:
            vals.update({f"storm_{prefix}{name}": storm[lab][name] for name in wanted})
        reports.append(StateReport(lab, px, vals))
    return reports, note
