"""What the results record about the estimated state and change detection (docs/state.md).

Series (recorded only when the machine estimates some variable, or detects changes), as means
over runs per iteration:

* ``event_state_correct`` (iterations, events): how often the state an event saw (the values of
  the variables it sees, as its estimators gave them) equals the true one;
* ``subset_state_correct`` (iterations, subsets): the same for each production subset's
  macro-state;
* ``estimate_frequency`` (iterations, estimators, values): how often each estimator returned
  each value of its variable (a sensor's reading or its filter's estimate, a monitor's value or
  its classifier's; thesis design step 9, what the monitoring algorithms give the World Model);
* ``detector_alarms`` (iterations, bottom automata) and ``subset_detector_alarms``
  (iterations, top automata): alarms so far per run.

Per run (``final``): monitor calls that raised or returned a value outside the domain, per
estimator; the first alarm at or after each scheduled switch; the alarms before the first
switch.  :func:`state_fields` turns them into the ``state_estimation`` and ``change_detection``
sections of the results document, with the detection delay's mean and 95 % interval over runs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from hgdl.runtime.json_series import json_series
from hgdl.runtime.views import Views

if TYPE_CHECKING:
    from hgdl.runtime.estimation import Estimation
    from hgdl.runtime.lockstep import Lockstep
    from hgdl.runtime.program import Program
    from hgdl.runtime.results import Results

__all__ = ["belief_measures", "estimation_final", "state_fields", "summary_lines"]


def belief_measures(prog: Program, est: Views | None, detecting: bool,
                    raw: dict[str, np.ndarray],
                    subset_detecting: bool = False) -> dict[str, np.ndarray]:
    """The series of the module docstring from raw snapshots of any leading shape."""
    out: dict[str, np.ndarray] = {}
    if est is not None and est.active:
        believed, true = raw["believed"], raw["true"][..., None]
        events = np.arange(prog.event_automaton.shape[0])
        seen = believed[..., est.event_view]  # (..., n, E) full states
        out["event_state_correct"] = (
            prog.event_automaton[events, seen] == prog.event_automaton[events, true]
        ).astype(float)
        subsets = np.arange(prog.subset_automaton.shape[0])
        macro = believed[..., est.subset_view]
        out["subset_state_correct"] = (
            prog.subset_automaton[subsets, macro] == prog.subset_automaton[subsets, true]
        ).astype(float)
        if est.estimators:  # what each estimator returned: its values' frequencies
            width = max(len(prog.values[v]) for v in est.variable)
            out["estimate_frequency"] = (
                raw["estimates"][..., None] == np.arange(width)).astype(float)
    if detecting:
        out["detector_alarms"] = raw["alarms"]
    if subset_detecting:
        out["subset_detector_alarms"] = raw["subset_alarms"]
    return out


def estimation_final(lockstep: Lockstep) -> dict[str, np.ndarray]:
    """Per-run counts kept at the end of a simulation (merged over processes by run)."""
    det, top = lockstep.detection, lockstep.subset_detection
    out: dict[str, np.ndarray] = {}
    if lockstep.estimation.active:  # (the views read estimators: an Estimation)
        est = cast("Estimation", lockstep.estimation)
        out["estimator_errors"] = est.errors.T.copy()
        out["estimator_out_of_domain"] = est.out_of_domain.T.copy()
    if det is not None:
        out["detection_first_alarm"] = det.first_alarm.copy()
        out["detection_false_alarms"] = det.false_alarms.copy()
    if top is not None:
        out["subset_detection_first_alarm"] = top.first_alarm.copy()
        out["subset_detection_false_alarms"] = top.false_alarms.copy()
    return out


def _interval(values: np.ndarray) -> dict[str, Any]:
    """Mean with a 95 % normal interval (1.96 standard errors, ddof 1) over runs."""
    n = len(values)
    if n == 0:
        return {"runs": 0, "mean": None, "low": None, "high": None}
    mean = float(values.mean())
    half = 1.96 * float(values.std(ddof=1)) / math.sqrt(n) if n > 1 else float("nan")
    return {"runs": n, "mean": mean,
            "low": None if math.isnan(half) else mean - half,
            "high": None if math.isnan(half) else mean + half}


def state_fields(results: Results, doc: dict[str, Any]) -> None:
    """Add ``state_estimation`` / ``change_detection`` to a results document when recorded."""
    prog, means, final = results.program, results.means, results.final
    if "event_state_correct" in means:
        names = [e.name for e in prog.machine.events]
        errors = final.get("estimator_errors")
        odd = final.get("estimator_out_of_domain")
        estimators = Views(prog).estimators
        doc["state_estimation"] = {
            "events": [
                {"event": n, "sees": list(prog.machine.events[i].sees),
                 "believed_true": json_series(means["event_state_correct"][:, i])}
                for i, n in enumerate(names)
            ],
            "subsets": [
                {"command": c, "premise": p,
                 "believed_true": json_series(means["subset_state_correct"][:, i])}
                for i, (c, p) in enumerate(prog.nonterminals)
            ],
            "estimators": [
                {"name": e.name, "variable": e.variable, "kind": type(e).__name__.lower(),
                 "errors": int(errors[:, k].sum()) if errors is not None else 0,
                 "out_of_domain": int(odd[:, k].sum()) if odd is not None else 0,
                 "frequency": {
                     value: json_series(means["estimate_frequency"][:, k, j])
                     for j, value in enumerate(prog.values[prog.variables.index(e.variable)])
                 }}
                for k, e in enumerate(estimators)
            ],
        }
    for section, prefix, series in (("change_detection", "", "detector_alarms"),
                                    ("subset_change_detection", "subset_",
                                     "subset_detector_alarms")):
        if f"{prefix}detection_false_alarms" in final:
            doc[section] = _detection_fields(results, final[f"{prefix}detection_first_alarm"],
                                             final[f"{prefix}detection_false_alarms"],
                                             means[series])


def _detection_fields(results: Results, first: np.ndarray, false: np.ndarray,
                      alarms: np.ndarray) -> dict[str, Any]:
    """One stage's detectors: alarms per run, false alarms, each switch's detection delay."""
    switches = sorted({s.iteration for s in results.program.schedule})
    delays = []
    for s, at in enumerate(switches):
        hit = first[:, s] >= 0
        delays.append({"switch": at, "detected_runs": int(hit.sum()),
                       "delay": _interval((first[hit, s] - at).astype(float))})
    before = switches[0] if switches else results.iterations
    return {
        "alarms_per_run": json_series(alarms.sum(axis=-1)),
        "false_alarms": int(false.sum()),
        "false_alarms_per_1000_tasks": (1000.0 * float(false.mean()) / before
                                        if before else None),
        "switches": delays,
    }


def summary_lines(results: Results) -> list[str]:
    """Lines of the simulate summary: how often each event believed the true state, monitor
    errors (counted, never raised), and change detection's delays and false alarms."""
    doc: dict[str, Any] = {}
    state_fields(results, doc)
    lines: list[str] = []
    est = doc.get("state_estimation")
    if est is not None:
        lines += ["", "believed state = true state (mean over runs and task runs):"]
        for e in est["events"]:
            if e["sees"]:
                lines.append(f"  {e['event']:<20} {float(np.mean(e['believed_true'])):.3f}")
        for k in est["estimators"]:
            if k["errors"] or k["out_of_domain"]:
                lines.append(
                    f"  warning: {k['kind']} {k['name']}: {k['errors']} calls raised, "
                    f"{k['out_of_domain']} returned a value outside '{k['variable']}' "
                    "(the estimate kept its previous value)"
                )
    for section, whose in (("change_detection", ""),
                           ("subset_change_detection", " of the subsets' automata")):
        det = doc.get(section)
        if det is None:
            continue
        lines += ["", f"change detection{whose}: {det['false_alarms']} false alarms before the "
                      "first switch" + (f" ({det['false_alarms_per_1000_tasks']:.2f} per 1000 "
                                        "tasks)" if det["false_alarms_per_1000_tasks"]
                                        is not None else "")]
        for sw in det["switches"]:
            d = sw["delay"]
            mean = "-" if d["mean"] is None else f"{d['mean']:.1f}"
            interval = "" if d["low"] is None else f" [{d['low']:.1f}, {d['high']:.1f}]"
            lines.append(f"  switch at {sw['switch']}: detected in {sw['detected_runs']} of "
                         f"{results.runs} runs, delay {mean}{interval} task runs")
    return lines


