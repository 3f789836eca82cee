"""Simulation results: mean series per automaton, the ``hgdl.results/1`` JSON, CSV and a summary.

Every series has one value per iteration: entry n is the mean over runs after task run n+1 (after
its updates).  Series are numpy arrays; :meth:`Results.to_dict` gives the JSON layout.
"""

from __future__ import annotations

import io
import math
from dataclasses import field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl.files import atomic_path, write_set_atomic
from hgdl.records import record
from hgdl.runtime import spread as spr
from hgdl.runtime.accumulation import Partial, mean_of_sums

if TYPE_CHECKING:  # (imported where CSV is written: not by every simulation)
    from pathlib import Path
from hgdl.runtime.entropies import entropy_json, entropy_series
from hgdl.runtime.json_series import Distinct
from hgdl.runtime.json_series import json_series as _series
from hgdl.runtime.program import Program
from hgdl.runtime.recorded import recorded
from hgdl.runtime.subset_means import final_estimates, subset_means
from hgdl.runtime.subset_series import DERIVED, LEARNING

SCHEMA = "hgdl.results/1"

#: the mean series the production, algorithm and event entries hold
_ENTRY_SERIES = frozenset({
    "production_probability", "production_cost_function", "production_reliability",
    "production_cost", "algorithm_probability", "algorithm_cost_function",
    "algorithm_reliability", "event_reliability", "event_cost", "event_entropy"})


@record
class Results:
    """What a simulation produced.

    Attributes:
        program: the compiled machine (with its scenario).
        runs, iterations, seed: as simulated (``iterations`` = completed task runs).
        completed: False when the simulation was interrupted.
        elapsed: wall time of the simulation in seconds.
        means: series name -> array (iterations, A, K) or (iterations, A): means over runs.
        final: series name -> array (runs, A, K) or (runs, A): each run's final values.
        tasks: event names -> (iterations,) fraction of runs that derived exactly that task.
        success_rate: (iterations,) fraction of runs whose task met every specification.
        invalid: (events, K) count of executions with NaN outputs; executions: (events, K).
        spread: series name -> :class:`hgdl.runtime.spread.Spread` (std and quantiles over runs
            per iteration) for the headline series (``task_cost_function``,
            ``cumulative_success``, ``algorithm_probability``, ``production_probability``).
        samples: the same names -> (iterations, N, ...) the series of runs 0..N-1.
        fixed_task: the task whose entropy is reported (``events``, how it was ``chosen``;
            ``Machine.simulate`` sets it, :mod:`hgdl.analysis.entropy_report`).
    """

    program: Program
    runs: int
    iterations: int
    requested_iterations: int
    seed: int
    completed: bool
    elapsed: float
    means: dict[str, np.ndarray]
    final: dict[str, np.ndarray]
    tasks: dict[tuple[str, ...], np.ndarray]
    success_rate: np.ndarray
    invalid: np.ndarray
    executions: np.ndarray
    extra: dict[str, Any] = field(default_factory=dict)
    spread: dict[str, spr.Spread] = field(default_factory=dict)
    samples: dict[str, np.ndarray] = field(default_factory=dict)
    fixed_task: dict[str, Any] | None = None

    @classmethod
    def from_partial(
        cls,
        program: Program,
        partial: Partial,
        requested: int,
        completed: bool,
        elapsed: float,
        samples: int = 0,
    ) -> Results:
        runs = partial.runs
        means: dict[str, Any] = {k: mean_of_sums(v, k, runs) for k, v in partial.sums.items()}
        if partial.subset is not None:  # the sparse layout: made for the automata read
            means = _in_order(means, subset_means(program, partial.subset, runs))
        means.update(entropy_series(program, means))
        means = recorded(means)  # an unrecorded series read: a clear error (runtime.recorded)
        names = [e.name for e in program.machine.events]
        tasks = {
            tuple(names[i] for i in key): counts / runs for key, counts in partial.tasks.items()
        }
        tasks = dict(sorted(tasks.items(), key=lambda kv: (-kv[1][-1] if len(kv[1]) else 0, kv[0])))
        spreads, kept = (partial.reduced if partial.reduced is not None
                         else spr.reduce(partial.per_run, min(samples, runs)))
        return cls(
            program,
            runs,
            partial.iterations,
            requested,
            program.seed,
            completed,
            elapsed,
            means,
            recorded(_final_values(program, partial.final)),
            tasks,
            partial.success / runs,
            partial.invalid,
            partial.executions,
            spread=spreads,
            samples=kept,
        )

    # ------------------------------------------------------------------ views
    @property
    def machine(self):  # type: ignore[no-untyped-def]
        return self.program.machine

    def visited(self, stage: str) -> np.ndarray:
        """(A,) whether each automaton of ``stage`` ("top"/"bottom") was updated in some run."""
        key = "subset_updates" if stage == "top" else "event_updates"
        return self.final[key].max(axis=0) > 0

    def production_entries(self, only: np.ndarray | None = None) -> list[dict[str, Any]]:
        """One entry per (production, macro-state automaton), in id order; ``only``: (A_top,)
        bool, the automata to list (default every one)."""
        prog, m = self.program, self.means
        if only is None:  # every automaton: each series made once (runtime.subset_means)
            m = {name: np.asarray(m[name]) for name in (
                "production_probability", "production_cost_function", "production_reliability",
                "production_cost")}
        out = []
        for pid, prod in enumerate(self.machine.productions):
            for a, k in prog.production_automata(pid):
                if only is not None and not only[a]:
                    continue
                out.append(
                    {
                        "id": pid,
                        "command": prod.command,
                        "premise": prod.premise,
                        "events": list(prod.events),
                        "next": prod.next,
                        "state": prog.top.state_labels[a],
                        "automaton": a,
                        "slot": int(k),
                        "probability": m["production_probability"][:, a, k],
                        "cost_function": m["production_cost_function"][:, a, k],
                        "reliability": m["production_reliability"][:, a, k],
                        "cost": m["production_cost"][:, a, k],
                    }
                )
        return out

    def algorithm_entries(self, only: np.ndarray | None = None) -> list[dict[str, Any]]:
        """One entry per (event automaton, algorithm); ``only``: (A_bottom,) bool, the automata
        to list (default every one)."""
        prog, m = self.program, self.means
        # each automaton's own executions summed over runs (counts: exact in any order)
        executions = self.final["algorithm_observations"].sum(axis=0)
        out = []
        for a, name in enumerate(prog.bottom.names):
            if only is not None and not only[a]:
                continue
            e_idx = self.machine.event_index[name]
            event = self.machine.events[e_idx]
            for j, alg in enumerate(event.algorithms):
                out.append(
                    {
                        "event": name,
                        "algorithm": alg.name,
                        "state": prog.bottom.state_labels[a],
                        "automaton": a,
                        "slot": j,
                        "cost": alg.cost,
                        "probability": m["algorithm_probability"][:, a, j],
                        "cost_function": m["algorithm_cost_function"][:, a, j],
                        "reliability": m["algorithm_reliability"][:, a, j],
                        "invalid_outputs": int(self.invalid[e_idx, j]),
                        "executions": int(executions[a, j]),
                    }
                )
        return out

    def event_entries(self) -> list[dict[str, Any]]:
        """One entry per event automaton."""
        prog, m = self.program, self.means
        return [
            {
                "event": name,
                "state": prog.bottom.state_labels[a],
                "automaton": a,
                "reliability": m["event_reliability"][:, a],
                "cost": m["event_cost"][:, a],
                "entropy": m["event_entropy"][:, a],
            }
            for a, name in enumerate(prog.bottom.names)
        ]

    # ------------------------------------------------------------------ outputs
    def to_dict(self) -> dict[str, Any]:
        """The ``hgdl.results/1`` layout (series as lists)."""
        return self._document(Distinct())

    def _document(self, distinct: Distinct | None) -> dict[str, Any]:
        """:meth:`to_dict`, the series of the entries (wide arrays sliced) made by
        ``distinct``; or with None (:meth:`to_json`), the entries as
        :mod:`hgdl.runtime.json_entries` writes them, one at a time, in text."""
        entries: tuple[Any, ...]
        if distinct is None:
            from hgdl.runtime import json_entries

            entries = (json_entries.production_entries(self),
                       json_entries.algorithm_entries(self), json_entries.event_entries(self))
        else:
            view = replace(self, means={
                k: (distinct.codes(v) if k in _ENTRY_SERIES else v)
                for k, v in self.means.items()})

            def listed(v: np.ndarray) -> list[Any]:
                return distinct.series(v) if v in distinct else _series(v)

            def clean(entries: list[dict[str, Any]]) -> list[dict[str, Any]]:
                out = []
                for e in entries:
                    out.append(
                        {
                            k: (listed(v) if isinstance(v, np.ndarray) else v)
                            for k, v in e.items()
                            if k not in ("automaton", "slot")
                        }
                    )
                return out

            entries = (clean(view.production_entries()), clean(view.algorithm_entries()),
                       clean(view.event_entries()))
        scen = self.program.scenario
        from hgdl.files import name_text
        doc: dict[str, Any] = {
            "schema": SCHEMA,
            "machine": self.machine.name,
            "file": name_text(self.machine.file),
            "runs": self.runs,
            "iterations": self.iterations,
            "requested_iterations": self.requested_iterations,
            "complete": self.completed,
            "seed": self.seed,
            "scenario": scen.name if scen is not None else None,
            "elapsed_seconds": round(self.elapsed, 3),
            "productions": entries[0],
            "algorithms": entries[1],
            "events": entries[2],
            "tasks": [{"events": list(k), "frequency": _series(v)} for k, v in self.tasks.items()],
            "success_rate": _series(self.success_rate),
            "task_cost": _series(self.means["task_cost"]),
            "task_cost_function": _series(self.means["task_cost_function"]),
            "task_entropy": _series(self.means["task_entropy"]),
            "invalid_outputs": [
                {
                    "event": ev.name,
                    "algorithm": alg.name,
                    "count": int(self.invalid[e, j]),
                    "executions": int(self.executions[e, j]),
                }
                for e, ev in enumerate(self.machine.events)
                for j, alg in enumerate(ev.algorithms)
            ],
        }
        if "event_entropy_believed" in self.means:
            doc["entropy"] = entropy_json(self.program, self.means, self.fixed_task)
        from hgdl.runtime.results_io import add_fields

        add_fields(self, doc, distinct)  # (the entries' fields only with distinct)
        if self.believes():
            from hgdl.runtime.estimation_report import state_fields

            state_fields(self, doc)
        doc.update(self.extra)
        return doc

    def believes(self) -> bool:
        """Whether the runs recorded an estimated state or change detection (the series and
        counts :mod:`hgdl.runtime.estimation_report` reports, imported only then)."""
        return "event_state_correct" in self.means or any(
            k in self.final for k in ("detection_false_alarms", "subset_detection_false_alarms"))

    @classmethod
    def load(cls, path: str | Path, machine: Any) -> Results:
        """Read results written by :meth:`to_json` for the compiled ``machine`` (see
        ``results_io.load_results``; :func:`hgdl.load_results` also finds the machine)."""
        from hgdl.runtime.results_io import load_results

        return load_results(path, machine, cls)

    def __repr__(self) -> str:
        scen = self.program.scenario
        state = "" if self.completed else f" of {self.requested_iterations}, incomplete"
        return (
            f"<hgdl.Results {self.machine.name!r}"
            + (f" scenario={scen.name!r}" if scen is not None else "")
            + f": {self.runs} run{'s' if self.runs != 1 else ''} x {self.iterations}"
            f" task runs{state}, seed {self.seed}, final success rate "
            f"{_last(self.success_rate):.3f}>"
        )

    def to_json(self, path: str | Path) -> None:
        """Write :meth:`to_dict` as JSON (``json.dumps(..., indent=1)``'s text), atomically."""
        from hgdl.runtime.json_text import dump

        document = self._document(None)
        with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as f:
            dump(document, f.write, indent=1)
            f.write("\n")

    def to_csv(self, folder: str | Path) -> list[Path]:
        """Write the series as CSV files (one per kind: productions, algorithms, events, tasks).

        Each file has a column ``iteration`` (1-based task run) and one column per series (means
        over runs).  The spread over runs follows its mean: ``<column>.std`` and
        ``<column>.q05`` ... ``<column>.q95`` (the quantiles of :data:`spread.QUANTILES`): for
        every ``.probability`` column and, in ``tasks.csv``, for ``task_cost_function`` and
        ``cumulative_success`` (each run's successes in task runs 1..n over n).
        """
        from pathlib import Path

        folder = Path(folder)
        tables: dict[str, dict[str, np.ndarray]] = {
            "productions": {},
            "algorithms": {},
            "events": {},
            "tasks": {},
        }
        spread_columns = self._spread_columns
        for e in self.production_entries():
            tag = f"p{e['id']}" + (f"[{e['state']}]" if e["state"] else "")
            for k in ("probability", "cost_function", "reliability", "cost"):
                tables["productions"][f"{tag}.{k}"] = e[k]
                if k == "probability":
                    spread_columns(tables["productions"], f"{tag}.{k}", "production_probability",
                                   (e["automaton"], e["slot"]))
        for e in self.algorithm_entries():
            tag = f"{e['event']}.{e['algorithm']}" + (f"[{e['state']}]" if e["state"] else "")
            for k in ("probability", "cost_function", "reliability"):
                tables["algorithms"][f"{tag}.{k}"] = e[k]
                if k == "probability":
                    spread_columns(tables["algorithms"], f"{tag}.{k}", "algorithm_probability",
                                   (e["automaton"], e["slot"]))
        for e in self.event_entries():
            tag = e["event"] + (f"[{e['state']}]" if e["state"] else "")
            for k in ("reliability", "cost", "entropy"):
                tables["events"][f"{tag}.{k}"] = e[k]
        for key, v in self.tasks.items():
            tables["tasks"][" ".join(key) or "(empty)"] = v
        tables["tasks"]["success_rate"] = self.success_rate
        tables["tasks"]["task_cost_function"] = self.means["task_cost_function"]
        spread_columns(tables["tasks"], "task_cost_function", "task_cost_function", ())
        counts = np.arange(1, self.iterations + 1)
        tables["tasks"][spr.CUMULATIVE_SUCCESS] = np.cumsum(self.success_rate) / counts
        spread_columns(tables["tasks"], spr.CUMULATIVE_SUCCESS, spr.CUMULATIVE_SUCCESS, ())
        regret = self.extra.get("regret") or {}
        if regret.get("available"):  # attached by Machine.simulate (hgdl.analysis.regret_report)
            for k in ("task_true_cost_function", "optimal_cost_function", "cumulative_regret"):
                tables["tasks"][k] = np.asarray(regret[k])
        import csv  # (here: only --csv writes it)

        texts = {}
        for name, cols in tables.items():
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            w.writerow(["iteration", *cols])
            for n in range(self.iterations):
                w.writerow([n + 1, *(f"{c[n]:.10g}" for c in cols.values())])
            texts[f"{name}.csv"] = buf.getvalue()
        return write_set_atomic(folder, texts)  # all four or none

    def _spread_columns(self, table: dict[str, np.ndarray], column: str, name: str,
                        index: tuple[int, ...]) -> None:
        """Add ``column``'s spread over runs (``.std``, ``.q05`` ...) when it was gathered."""
        sp = self.spread.get(name)
        if sp is None:
            return
        from hgdl.runtime.results_io import quantile_key

        sel: tuple[Any, ...] = (slice(None), *index)
        table[f"{column}.std"] = sp.std[sel]
        for q in spr.QUANTILES:
            table[f"{column}.{quantile_key(q)}"] = sp.quantile(q)[sel]

    def to_pandas(self) -> Any:
        """One tidy DataFrame (iteration, automaton, state, action, series, value); needs the
        ``pandas`` extra.  See :mod:`hgdl.runtime.tidy`."""
        from hgdl.runtime.tidy import to_pandas

        return to_pandas(self)

    def summary(self) -> str:
        """A short table: per subset and per event, final mean probabilities and J; top tasks."""
        lines = []
        runs = f"{self.runs} run{'s' if self.runs != 1 else ''}"
        head = f"{self.machine.name}: {runs} x {self.iterations} task runs"
        if self.program.scenario is not None:
            head += f", scenario {self.program.scenario.name}"
        head += f", seed {self.seed} ({self.elapsed:.2f} s)"
        if not self.completed:
            head += f"  [INCOMPLETE: {self.iterations} of {self.requested_iterations}]"
        lines.append(head)
        lines.append("")
        top, bottom = self.visited("top"), self.visited("bottom")
        w, ws = _widths(self)
        lines.append(f"{'production':<{w}} {'state':<{ws}} {'p':>7} {'J':>7} {'R':>7} {'C':>7}")
        hidden = int((~top).sum() + (~bottom).sum())
        for e in self.production_entries(top):
            lines.append(
                f"{_production_label(e):<{w}} {e['state'] or '-':<{ws}} "
                f"{_last(e['probability']):>7.3f} "
                f"{_last(e['cost_function']):>7.3f} {_last(e['reliability']):>7.3f} "
                f"{_last(e['cost']):>7.3f}"
            )
        lines.append("")
        lines.append(f"{'algorithm':<{w}} {'state':<{ws}} {'p':>7} {'J':>7} {'R':>7} {'C':>7}")
        for e in self.algorithm_entries(bottom):
            label = f"{e['event']}.{e['algorithm']}"
            extra = f"  ({e['invalid_outputs']} invalid outputs)" if e["invalid_outputs"] else ""
            lines.append(
                f"{label:<{w}} {e['state'] or '-':<{ws}} {_last(e['probability']):>7.3f} "
                f"{_last(e['cost_function']):>7.3f} {_last(e['reliability']):>7.3f} "
                f"{e['cost']:>7.3f}{extra}"
            )
        if hidden:
            lines.append(f"({hidden} automata of states the machine never believed in not shown)")
        lines.append("")
        lines.append("most frequent tasks at the end (fraction of runs):")
        for key, v in list(self.tasks.items())[:5]:
            lines.append(f"  {_last(v):6.3f}  {' '.join(key) or '(empty)'}")
        lines.append(
            f"success rate at the end: {_last(self.success_rate):.3f}  "
            f"(mean over all task runs {float(np.mean(self.success_rate)):.3f})"
        )
        if "optimality" in self.extra:  # attached by Machine.simulate (hgdl.analysis.optimality)
            lines.extend(optimality_lines(self.extra["optimality"]))
        regret = self.extra.get("regret") or {}
        if regret.get("available") and regret["cumulative_regret"]:
            lines.append(
                f"cumulative regret against the optimum: {regret['final_cumulative_regret']:.3f}"
                f" (true J of the last task run {regret['task_true_cost_function'][-1]:.3f},"
                f" optimum {regret['optimal_cost_function'][-1]:.3f})"
            )
        if self.believes():
            from hgdl.runtime.estimation_report import summary_lines

            lines.extend(summary_lines(self))
        return "\n".join(lines)

    def plot(self, path: str | Path, only: str | set[str] | None = None) -> None:
        """Figures in the style of the thesis; see :mod:`hgdl.runtime.figures`.

        ``only``: the automata to draw, by event or nonterminal name, and ``tasks`` (a set or a
        comma-separated string such as ``"e2,S"``); by default all that learned.
        """
        from hgdl.runtime.figures import parse_only, plot_results

        chosen = parse_only(self, only) if isinstance(only, str) else only
        with atomic_path(path) as tmp:
            plot_results(self, tmp, chosen)


def _final_values(program: Program, final: dict[str, np.ndarray]) -> dict[str, Any]:
    """The runs' final values; in the sparse layout (no productions' R, C, J among them) with
    those made when read from the final event estimates (:func:`subset_means.final_estimates`)."""
    if DERIVED[0] in final or "event_reliability" not in final:
        return final
    return _in_order(final, final_estimates(program, final))


def _in_order(means: dict[str, Any], subset: dict[str, Any]) -> dict[str, Any]:
    """``means`` with the subset automata's series where the dense layout has them (among the
    learning arrays' series, :data:`hgdl.runtime.subset_series.LEARNING`)."""
    every = {**means, **subset}
    out = {name: every[name] for name in LEARNING if name in every}
    out.update((k, v) for k, v in every.items() if k not in out)
    return out


def _production_label(e: dict[str, Any]) -> str:
    rhs = " ".join(e["events"] + ([e["next"]] if e["next"] else [])) or "(empty)"
    return f"{e['id']}: {e['premise']} -> {rhs}"


def _widths(results: Results) -> tuple[int, int]:
    """Widths of the label and state columns of the summary: at least 34 and 18, wider for long
    productions, algorithm names or state labels."""
    # every automaton's entry of a production (an algorithm) has the same label
    labels = [_production_label({"id": pid, "premise": p.premise, "events": list(p.events),
                                 "next": p.next})
              for pid, p in enumerate(results.machine.productions)]
    labels += [f"{e.name}.{a.name}" for e in results.machine.events for a in e.algorithms]
    states = [s or "-" for s in (*results.program.top.state_labels,
                                 *results.program.bottom.state_labels)]
    return max(34, *map(len, labels)), max(18, *map(len, states))


def optimality_lines(report: dict[str, Any]) -> list[str]:
    """The optimality report as lines for the simulate summary."""
    if not report.get("available"):
        return [
            "",
            f"optimality: not available ({report.get('reason', '')});",
            "  `hgdl analyze FILE --samples N` estimates the reliabilities and the optimum",
        ]
    lines = [
        "",
        f"{'optimality':<22} {'state (judged in)':<34} {'optimal':<10} "
        f"{'runs at optimum':>15} {'p >= 0.95 at':>13}",
    ]
    for e in report["automata"]:
        first = e["first_iteration_at_threshold"]
        state = e["state"] or "-"
        if e["analysis_state"] != e["state"]:
            state += f" ({e['analysis_state']})"
        lines.append(
            f"{e['automaton']:<22} {state:<34} {','.join(map(str, e['optimal'])):<10} "
            f"{e['fraction_optimal_at_end']:>15.2f} {first if first else 'not reached':>13}"
        )
    return lines


def _last(series: np.ndarray) -> float:
    return float(series[-1]) if len(series) else math.nan
