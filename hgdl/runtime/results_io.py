"""The parts of ``hgdl.results/1`` beyond the mean series: spreads, sample functions, which
automata learned; and reading a results file back into :class:`hgdl.runtime.results.Results`.

Fields added to the JSON (the schema allows more than its required fields):

- top level: ``spread`` (``quantiles``: the fractions, ``std``: how it is computed, ``series``:
  the series gathered, ``sample_runs``: the indices of the sample functions kept);
  ``task_cost_function_spread`` and ``cumulative_success_spread``: ``{"std": series, "q05":
  series, "q25", "q50", "q75", "q95"}``; ``task_cost_function_samples`` and
  ``cumulative_success_samples``: one series per sample run;
- in each production and algorithm entry: ``probability_spread`` (as above) and
  ``probability_samples``; in each production, algorithm and event entry: ``visited`` (whether
  its automaton was updated in some run; automata of states the machine never believed in are
  not).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl.errors import HgdlRuntimeError, HgdlUsageError
from hgdl.runtime import spread as spr
from hgdl.runtime.entropies import read_entropy_json
from hgdl.runtime.json_series import Distinct
from hgdl.runtime.json_series import json_series as _series

if TYPE_CHECKING:
    from hgdl.machine import Machine
    from hgdl.runtime.results import Results

SCHEMA = "hgdl.results/1"




def quantile_key(q: float) -> str:
    """``0.05`` -> ``"q05"``."""
    return f"q{round(q * 100):02d}"


_QUANTILE_KEYS = [quantile_key(q) for q in spr.QUANTILES]


def spread_json(sp: spr.Spread, index: tuple[int, ...] = (), *,
                series: Callable[[np.ndarray], list[Any]] = _series) -> dict[str, list[Any]]:
    """One series' spread as ``{"std": ..., "q05": ..., ...}``; ``index`` selects a slot;
    ``series``: how a slice becomes a list (``Distinct.series`` for a spread of codes)."""
    sel: tuple[Any, ...] = (slice(None), *index)
    out = {"std": series(sp.std[sel])}
    for i, key in enumerate(_QUANTILE_KEYS):
        at: tuple[Any, ...] = (i, *sel)
        out[key] = series(sp.quantiles[at])
    return out


def samples_json(values: np.ndarray, index: tuple[int, ...] = (), *,
                 series: Callable[[np.ndarray], list[Any]] = _series) -> list[list[Any]]:
    """(iterations, N, ...) sample functions as one series per run (``series`` as in
    :func:`spread_json`)."""
    sel: list[tuple[Any, ...]] = [(slice(None), r, *index) for r in range(values.shape[1])]
    return [series(values[s]) for s in sel]


def add_fields(results: Results, doc: dict[str, Any], distinct: Distinct | None) -> None:
    """Add the spread, sample and visited fields of the module docstring to ``doc``; the
    entries' spreads and samples (slices of wide arrays) made by ``distinct`` (None: the
    entries have them already, :mod:`hgdl.runtime.json_entries`)."""
    sp, sm = results.spread, results.samples
    n_samples = next(iter(sm.values())).shape[1] if sm else 0
    if distinct is not None:
        _entry_fields(results, doc, distinct)
    if not sp:
        return
    doc["spread"] = {
        "quantiles": list(spr.QUANTILES),
        "std": "standard deviation over runs (ddof 0)",
        "series": sorted(sp),
        "sample_runs": list(range(n_samples)),
    }
    for name in (spr.TASK_SERIES[0], spr.CUMULATIVE_SUCCESS):
        if name in sp:
            doc[f"{name}_spread"] = spread_json(sp[name])
        if name in sm:
            doc[f"{name}_samples"] = samples_json(sm[name])


def _entry_fields(results: Results, doc: dict[str, Any], distinct: Distinct) -> None:
    """The production, algorithm and event entries' fields of :func:`add_fields`."""
    top, bottom = results.visited("top"), results.visited("bottom")
    sp, sm = results.spread, results.samples
    for kind, entries, name, visited in (
        ("productions", results.production_entries(), "production_probability", top),
        ("algorithms", results.algorithm_entries(), "algorithm_probability", bottom),
    ):
        # every entry's spread and samples are slices: their arrays rounded once, whole
        spread = (spr.Spread(distinct.codes(sp[name].std), distinct.codes(sp[name].quantiles))
                  if name in sp else None)
        samples = distinct.codes(sm[name]) if name in sm else None
        for out, e in zip(doc[kind], entries, strict=True):
            slot = (e["automaton"], e["slot"])
            out["visited"] = bool(visited[e["automaton"]])
            if spread is not None:
                out["probability_spread"] = spread_json(spread, slot, series=distinct.series)
            if samples is not None:
                out["probability_samples"] = samples_json(samples, slot,
                                                          series=distinct.series)
    for out, e in zip(doc["events"], results.event_entries(), strict=True):
        out["visited"] = bool(bottom[e["automaton"]])


# ---------------------------------------------------------------------- reading
def _fail(path: str | Path, message: str) -> HgdlRuntimeError:
    return HgdlRuntimeError(f"{path}: {message}")


def read_document(path: str | Path) -> dict[str, Any]:
    """The JSON of a results file.  Unreadable: usage error (2); not results: error (1)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise HgdlUsageError(f"{path}: cannot read ({reason})") from exc
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise _fail(path, f"not JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from exc
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise _fail(path, f'not an {SCHEMA} file (no "schema": "{SCHEMA}")')
    for key in ("machine", "file", "runs", "iterations", "seed", "productions", "algorithms",
                "events", "tasks", "success_rate"):
        if key not in doc:
            raise _fail(path, f"no field '{key}'")
    return doc


def load_results(path: str | Path, machine: Machine, results_class: type[Results]) -> Results:
    """Rebuild :class:`Results` from a results file (its mean series, spreads, samples).

    The machine is ``machine``, compiled with the file's scenario (:func:`hgdl.load_results`
    finds the ``.hgd`` file the results name).  Series are as
    stored (rounded to 12 significant digits); ``final`` holds only which automata learned.
    """
    path = Path(path)
    doc = read_document(path)
    if doc.get("scenario") != machine.scenario:
        machine = machine.with_scenario(doc.get("scenario"))
    if machine.name != doc["machine"]:
        raise _fail(path, f"results of machine '{doc['machine']}', not '{machine.name}'")
    prog = machine.program
    its = int(doc["iterations"])
    runs = int(doc["runs"])
    if its < 0 or runs < 1:
        raise _fail(path, "runs or iterations out of range")
    if prog.seed != doc["seed"]:
        prog = prog.with_seed(int(doc["seed"]))
    a_t, k_t = prog.top.mask.shape
    a_b, k_b = prog.bottom.mask.shape
    means: dict[str, np.ndarray] = {}
    for name in ("probability", "cost_function", "reliability", "cost"):
        means[f"production_{name}"] = np.zeros((its, a_t, k_t))
    for name in ("probability", "cost_function", "reliability"):
        means[f"algorithm_{name}"] = np.zeros((its, a_b, k_b))
    for name in ("reliability", "cost", "entropy"):
        means[f"event_{name}"] = np.zeros((its, a_b))
    visited = {"top": np.zeros(a_t, dtype=bool), "bottom": np.zeros(a_b, dtype=bool)}
    spreads: dict[str, dict[str, np.ndarray]] = {}
    samples: dict[str, np.ndarray] = {}

    def series(value: Any, where: str) -> np.ndarray:
        arr = np.asarray(value, dtype=float) if isinstance(value, list) else None
        if arr is None or arr.shape != (its,):
            raise _fail(path, f"{where}: expected a series of {its} numbers")
        return arr

    def take_spread(name: str, obj: Any, index: tuple[int, ...], where: str, shape: tuple) -> None:
        if not isinstance(obj, dict):
            return
        sp = spreads.setdefault(
            name, {"std": np.zeros((its, *shape)),
                   "q": np.zeros((len(spr.QUANTILES), its, *shape))}
        )
        sel: tuple[Any, ...] = (slice(None), *index)
        sp["std"][sel] = series(obj.get("std"), where + ".std")
        for i, q in enumerate(spr.QUANTILES):
            key = quantile_key(q)
            at: tuple[Any, ...] = (i, *sel)
            sp["q"][at] = series(obj.get(key), f"{where}.{key}")

    def take_samples(name: str, obj: Any, index: tuple[int, ...], where: str,
                     shape: tuple) -> None:
        if not isinstance(obj, list):
            return
        arr = samples.setdefault(name, np.zeros((its, len(obj), *shape)))
        for r, s in enumerate(obj):
            at: tuple[Any, ...] = (slice(None), r, *index)
            arr[at] = series(s, f"{where}[{r}]")

    def entries(kind: str, mine: list[dict[str, Any]]) -> list[Any]:
        theirs = doc[kind]
        if not isinstance(theirs, list) or len(theirs) != len(mine):
            raise _fail(path, f"'{kind}' does not match the machine {machine.name}")
        return list(zip(theirs, mine, strict=True))

    results = results_class(
        prog, runs, its, int(doc.get("requested_iterations", its)), int(doc["seed"]),
        bool(doc.get("complete", True)), float(doc.get("elapsed_seconds", 0.0)), means, {}, {},
        np.zeros(its), np.zeros((len(machine.model.events), k_b), dtype=np.int64),
        np.zeros((len(machine.model.events), k_b), dtype=np.int64),
    )
    for i, (out, e) in enumerate(entries("productions", results.production_entries())):
        where = f"productions[{i}]"
        if not isinstance(out, dict) or out.get("id") != e["id"] or out.get("state") != e["state"]:
            raise _fail(path, f"{where} does not match the machine {machine.name}")
        a, k = e["automaton"], e["slot"]
        for name in ("probability", "cost_function", "reliability", "cost"):
            means[f"production_{name}"][:, a, k] = series(out.get(name), f"{where}.{name}")
        visited["top"][a] |= bool(out.get("visited", True))
        take_spread("production_probability", out.get("probability_spread"), (a, k), where,
                    (a_t, k_t))
        take_samples("production_probability", out.get("probability_samples"), (a, k), where,
                     (a_t, k_t))
    ev_index = {ev.name: n for n, ev in enumerate(machine.model.events)}
    # per-automaton executions (summed over runs) come back as the observation counts of one row
    executions = np.zeros((1, a_b, k_b), dtype=np.int64)
    results.final["algorithm_observations"] = executions
    for i, (out, e) in enumerate(entries("algorithms", results.algorithm_entries())):
        where = f"algorithms[{i}]"
        if (not isinstance(out, dict) or out.get("event") != e["event"]
                or out.get("algorithm") != e["algorithm"] or out.get("state") != e["state"]):
            raise _fail(path, f"{where} does not match the machine {machine.name}")
        a, k = e["automaton"], e["slot"]
        for name in ("probability", "cost_function", "reliability"):
            means[f"algorithm_{name}"][:, a, k] = series(out.get(name), f"{where}.{name}")
        visited["bottom"][a] |= bool(out.get("visited", True))
        results.invalid[ev_index[e["event"]], k] = int(out.get("invalid_outputs", 0))
        executions[0, a, k] = int(out.get("executions", 0))
        results.executions[ev_index[e["event"]], k] += executions[0, a, k]
        take_spread("algorithm_probability", out.get("probability_spread"), (a, k), where,
                    (a_b, k_b))
        take_samples("algorithm_probability", out.get("probability_samples"), (a, k), where,
                     (a_b, k_b))
    for i, (out, e) in enumerate(entries("events", results.event_entries())):
        where = f"events[{i}]"
        if not isinstance(out, dict) or out.get("event") != e["event"]:
            raise _fail(path, f"{where} does not match the machine {machine.name}")
        for name in ("reliability", "cost", "entropy"):
            means[f"event_{name}"][:, e["automaton"]] = series(out.get(name), f"{where}.{name}")
    for name in ("task_cost", "task_cost_function", "task_entropy"):
        means[name] = series(doc[name], name) if name in doc else np.full(its, np.nan)
    results.success_rate[:] = series(doc["success_rate"], "success_rate")
    tasks = doc["tasks"]
    if not isinstance(tasks, list):
        raise _fail(path, "'tasks' is not a list")
    for i, t in enumerate(tasks):
        if not isinstance(t, dict) or not isinstance(t.get("events"), list):
            raise _fail(path, f"tasks[{i}] has no events")
        results.tasks[tuple(str(x) for x in t["events"])] = series(
            t.get("frequency"), f"tasks[{i}].frequency"
        )
    for name in (spr.TASK_SERIES[0], spr.CUMULATIVE_SUCCESS):
        take_spread(name, doc.get(f"{name}_spread"), (), name + "_spread", ())
        take_samples(name, doc.get(f"{name}_samples"), (), name + "_samples", ())
    results.final["subset_updates"] = visited["top"][None].astype(np.int64)
    results.final["event_updates"] = visited["bottom"][None].astype(np.int64)
    results.spread = {k: spr.Spread(v["std"], v["q"]) for k, v in spreads.items()}
    results.samples = samples
    if isinstance(doc.get("entropy"), dict):
        try:
            results.fixed_task = read_entropy_json(prog, doc["entropy"], its, means)
        except ValueError as exc:
            raise _fail(path, str(exc)) from exc
    for report in ("optimality", "regret"):  # the design-time reports, as the file holds them
        if isinstance(doc.get(report), dict):
            results.extra[report] = doc[report]
    return results
