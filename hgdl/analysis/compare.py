"""Comparing differently designed machines (the thesis's "comparison between differently designed
HGDIMs"): the same command simulated with the same seeds, side by side.

For each design: the final mean J of the task each run chose (1 - prod R + sum C over the task's
events, from the learned estimates), the cumulative success rate, the cumulative cost actually
spent (sum of the costs of the algorithms executed, per task run), the final entropy of the chosen
task (sum of its events' entropies, (5.13)), and the iterations to converge: the first task run at
which every learning automaton's optimal action has mean probability 0.95 or more (per the exact
analysis), or ``None`` if that was not reached or the optimum is not known.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hgdl.files import name_text
from hgdl.runtime.results import Results


@dataclass(frozen=True)
class DesignSummary:
    """One design's figures of merit after a simulation."""

    name: str
    file: str
    scenario: str | None
    runs: int
    iterations: int
    final_task_cost_function: float
    cumulative_success_rate: float
    cumulative_cost: float
    final_task_entropy: float
    iterations_to_converge: int | None
    most_frequent_task: tuple[str, ...]
    most_frequent_task_share: float
    scheme: str = "thesis"
    seconds_per_task_run: float = 0.0
    cumulative_regret: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "machine": self.name,
            "file": name_text(self.file),
            "scenario": self.scenario,
            "runs": self.runs,
            "iterations": self.iterations,
            "final_task_cost_function": self.final_task_cost_function,
            "cumulative_success_rate": self.cumulative_success_rate,
            "cumulative_cost": self.cumulative_cost,
            "final_task_entropy": self.final_task_entropy,
            "iterations_to_converge": self.iterations_to_converge,
            "most_frequent_task": list(self.most_frequent_task),
            "most_frequent_task_share": self.most_frequent_task_share,
            "scheme": self.scheme,
            "seconds_per_task_run": self.seconds_per_task_run,
            "cumulative_regret": self.cumulative_regret,
        }


def summarize(results: Results) -> DesignSummary:
    """The figures of merit of one simulation (see the module docstring)."""
    report = results.extra.get("optimality") or {}
    converge: int | None = None
    if report.get("available") and report.get("automata"):
        firsts = [e["first_iteration_at_threshold"] for e in report["automata"]]
        converge = None if any(f is None for f in firsts) else max(firsts)
    task, share = next(iter(results.tasks.items()), ((), np.zeros(1)))
    scen = results.program.scenario
    return DesignSummary(
        name=results.machine.name,
        file=results.machine.file,
        scenario=scen.name if scen is not None else None,
        runs=results.runs,
        iterations=results.iterations,
        final_task_cost_function=float(results.means["task_cost_function"][-1]),
        cumulative_success_rate=float(np.mean(results.success_rate)),
        cumulative_cost=float(np.sum(results.means["task_cost"])),
        final_task_entropy=float(results.means["task_entropy"][-1]),
        iterations_to_converge=converge,
        most_frequent_task=task,
        most_frequent_task_share=float(share[-1]),
        scheme=_schemes_of(results.program),
        seconds_per_task_run=results.elapsed / max(1, results.iterations),
        cumulative_regret=_regret_of(results),
    )


def labels(designs: list[tuple[str, str, str | None]]) -> list[str]:
    """Column labels of (machine name, file, scenario) designs: the machine's name, or the file's
    name (its path if names repeat too) where two designs share a machine name."""
    def label(first: str, scenario: str | None) -> str:
        return first + (f" [{scenario}]" if scenario else "")

    heads = [label(n, sc) for n, _, sc in designs]
    if len(set(heads)) == len(heads):
        return heads
    from pathlib import Path

    names = [Path(f).name for _, f, _ in designs]
    firsts = names if len(set(names)) == len(names) else [f for _, f, _ in designs]
    return [label(f, sc) for f, (_, _, sc) in zip(firsts, designs, strict=True)]


def headings(designs: list[DesignSummary]) -> list[str]:
    """The designs' labels (:func:`labels`), each followed by its scheme where schemes differ."""
    heads = labels([(d.name, d.file, d.scenario) for d in designs])
    if len({x.scheme for x in designs}) > 1:
        heads = [f"{h} {d.scheme}" for h, d in zip(heads, designs, strict=True)]
    return heads


def _regret_of(results: Results) -> float | None:
    report = results.extra.get("regret") or {}
    return float(report["final_cumulative_regret"]) if report.get("available") else None


def _schemes_of(program: Any) -> str:
    """The schemes a program learns by: ``ucb1``, or ``thesis (bottom), ucb1 (top)``."""
    names = {s: "+".join(c.name for c in getattr(program, s).schemes) for s in ("bottom", "top")}
    if names["bottom"] == names["top"]:
        return names["bottom"]
    return f"{names['bottom']} (bottom), {names['top']} (top)"


def format_table(designs: list[DesignSummary]) -> str:
    """The designs side by side, one column each."""
    heads = headings(designs)
    width = max(16, *(len(h) + 2 for h in heads))
    rows = [
        ("final J of the chosen task", [f"{d.final_task_cost_function:.3f}" for d in designs]),
        ("cumulative success rate", [f"{d.cumulative_success_rate:.3f}" for d in designs]),
        ("cumulative cost", [f"{d.cumulative_cost:.1f}" for d in designs]),
        (
            "cumulative regret",
            ["unknown" if d.cumulative_regret is None else f"{d.cumulative_regret:.2f}"
             for d in designs],
        ),
        ("final task entropy [bit]", [f"{d.final_task_entropy:.3f}" for d in designs]),
        (
            "iterations to converge",
            [str(d.iterations_to_converge or "not reached") for d in designs],
        ),
        ("most frequent task", [" ".join(d.most_frequent_task) or "(empty)" for d in designs]),
        ("  its share at the end", [f"{d.most_frequent_task_share:.2f}" for d in designs]),
        ("learning scheme", [d.scheme for d in designs]),
        ("time per task run [ms]", [f"{1e3 * d.seconds_per_task_run:.3f}" for d in designs]),
    ]
    lines = [f"{'':<28}" + "".join(f"{h:>{width}}" for h in heads)]
    for label, cells in rows:
        lines.append(f"{label:<28}" + "".join(f"{c:>{width}}" for c in cells))
    runs = {(d.runs, d.iterations) for d in designs}
    lines.append("")
    lines.append(
        "same seeds for every design; "
        + ", ".join(f"{r} run{'s' if r != 1 else ''} x {i} task runs" for r, i in sorted(runs))
    )
    return "\n".join(lines)


def plot_comparison(results: list[Results], path: str) -> None:
    """Draw :func:`comparison_figure` to ``path``."""
    from hgdl.runtime.figures import pyplot

    fig = comparison_figure(results)
    fig.savefig(path, dpi=110)
    pyplot().close(fig)


def comparison_figure(results: list[Results]) -> Any:
    """Cumulative success rate, task J, cumulative cost and task entropy against the iteration;
    the 25-75 % band of the runs around the first two where the spread was kept."""
    from hgdl.runtime.figures import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    styles = ["-", "--", "-.", ":"]
    scenarios = [r.program.scenario.name if r.program.scenario else None for r in results]
    heads = labels(
        [(r.machine.name, r.machine.file, s) for r, s in zip(results, scenarios, strict=True)]
    )
    for k, (res, label) in enumerate(zip(results, heads, strict=True)):
        n = np.arange(1, res.iterations + 1)
        colour = f"C{k % 10}"
        style = dict(linestyle=styles[k % 4], linewidth=1.2, label=label, color=colour)
        axes[0][0].plot(n, np.cumsum(res.success_rate) / n, **style)
        axes[0][1].plot(n, res.means["task_cost_function"], **style)
        for ax, name in ((axes[0][0], "cumulative_success"), (axes[0][1], "task_cost_function")):
            if name in res.spread:
                sp = res.spread[name]
                ax.fill_between(n, sp.quantile(0.25), sp.quantile(0.75), color=colour,
                                alpha=0.2, linewidth=0)
        axes[1][0].plot(n, np.cumsum(res.means["task_cost"]), **style)
        axes[1][1].plot(n, res.means["task_entropy"], **style)
    titles = [
        "cumulative success rate",
        "J of the chosen task",
        "cumulative cost",
        "entropy of the chosen task [bit]",
    ]
    for ax, title in zip(axes.flat, titles, strict=True):
        ax.set_title(title, fontsize=9)
        ax.grid(True, linewidth=0.3, alpha=0.5)
        ax.tick_params(labelsize=8)
    for ax in axes[1]:
        ax.set_xlabel("iteration", fontsize=8)
    axes[0][0].legend(fontsize=8, frameon=False, title="bands: 25-75 % of runs",
                      title_fontsize=7)
    fig.tight_layout()
    return fig
