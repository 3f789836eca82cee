"""Design sweeps: one machine simulated over a grid of settings and seeds (``hgdl sweep``).

A *design point* is a scenario of the file and a value for each swept setting
(:mod:`hgdl.sweep.keys`); a *unit* is one design point simulated with one seed (a whole
simulation of ``runs`` sample functions).  :func:`plan` checks everything before any work (every
design point's machine is built once); :func:`run` executes the units on an executor
(:mod:`hgdl.sweep.executors`), writes each finished unit as a part (:mod:`hgdl.sweep.store`),
and assembles the tidy table (:mod:`hgdl.sweep.table`) in (point, seed) order, so the table is
the same, byte for byte, whatever the executor, the number of workers, the order in which units
finished, and whether the sweep was interrupted and resumed.

Python use::

    from hgdl.sweep import plan, run, read_table
    p = plan("examples/furnace.hgd", sets=["learning.forgetting.reliability=0.9:1:0.05"],
             scenarios="thesis", seeds="0:10", runs=20)
    outcome = run(p, "study.parquet")
    df = read_table("study.parquet")     # pandas
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hgdl.errors import HgdlError, HgdlUsageError
from hgdl.files import name_text
from hgdl.sweep.executors import DaskExecutor, Executor, LocalExecutor
from hgdl.sweep.grid import (
    MAX_UNITS,
    DesignPoint,
    design_points,
    parse_scenarios,
    parse_seeds,
    parse_set,
)
from hgdl.sweep.keys import DesignSource, SettingKey, design_source, machine_keys
from hgdl.sweep.store import PartStore, parts_folder
from hgdl.sweep.summary import PointSummary, summarize_points
from hgdl.sweep.table import assemble, read_table, table_format, unit_columns, write_part
from hgdl.sweep.unit import UnitResult, UnitSpec

__all__ = ["SweepPlan", "SweepOutcome", "plan", "run", "read_table", "LocalExecutor",
           "DaskExecutor", "parts_folder"]


@dataclass(frozen=True)
class SweepPlan:
    """A checked sweep: the design points with their descriptions, the seeds, the settings."""

    file: str
    text: str
    axes: tuple[SettingKey, ...]
    points: tuple[DesignPoint, ...]
    sources: tuple[DesignSource, ...]
    seeds: tuple[int, ...]
    runs: int | None
    iterations: int | None
    command: str | None
    swept_scenario: bool

    def units(self) -> list[UnitSpec]:
        """Every (design point, seed), point-major."""
        return [
            UnitSpec(p.index, s, src.text, self.file, src.scenario, self.runs, self.iterations,
                     self.command)
            for p, src in zip(self.points, self.sources, strict=True)
            for s in self.seeds
        ]

    def manifest(self, fmt: str) -> dict[str, Any]:
        return {
            "file": name_text(self.file),
            "sha256": hashlib.sha256(self.text.encode()).hexdigest(),
            "command": self.command,
            "runs": self.runs,
            "iterations": self.iterations,
            "format": fmt,
            "seeds": list(self.seeds),
            "points": [
                {"scenario": p.scenario, **{k: v for k, v in p.values().items()}}
                for p in self.points
            ],
        }


@dataclass
class SweepOutcome:
    """What :func:`run` did: units done (including resumed ones), failures, the summary."""

    total: int
    done: int
    resumed: int
    failures: dict[str, str] = field(default_factory=dict)
    interrupted: bool = False
    rows: int = 0
    summaries: list[PointSummary] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.done == self.total


def _located(err: HgdlError, src: DesignSource, point: DesignPoint, file: str) -> HgdlUsageError:
    """A problem of a design point's description as one line naming the argument at fault."""
    for d in err.diagnostics:
        if d.severity != "error":
            continue
        line = d.span.line if d.span is not None else 0
        if line in src.origins:
            arg = src.origins[line]
            where = arg if arg else f"design point {point.label()}"
            return HgdlUsageError(f"{where}: {d.message}")
        if d.span is not None:
            return HgdlUsageError(f"design point {point.label()}: {d.span}: {d.message}")
        return HgdlUsageError(f"design point {point.label()}: {d.message}")
    return HgdlUsageError(f"design point {point.label()}: {err}")


def plan(
    file: str,
    sets: Sequence[str] = (),
    scenarios: str | None = None,
    seeds: str = "0",
    runs: int | None = None,
    iterations: int | None = None,
    command: str | None = None,
) -> SweepPlan:
    """Check a sweep and build every design point's machine once.

    Raises :class:`HgdlUsageError` (exit 2) for a bad key or value, an empty grid, or a design
    point whose description does not check; :class:`HgdlError` (exit 1) if the file itself is
    invalid.
    """
    import hgdl
    from hgdl.model.bind import read_source

    text = read_source(file)
    base = hgdl.loads(text, file)
    model = base.model
    keys = machine_keys(model)
    axes = [parse_set(s, keys) for s in sets]
    scen = parse_scenarios(scenarios, [s.name for s in model.scenarios])
    seed_list = parse_seeds(seeds)
    names = [c.name for c in model.commands]
    if command is not None and command not in names:
        raise HgdlUsageError(f"--command {command}: unknown command (known: {', '.join(names)})")
    for a in axes:
        clash = {"simulation.runs": runs, "simulation.iterations": iterations}.get(a.key.name)
        if clash is not None:
            opt = "--runs" if a.key.name == "simulation.runs" else "--iterations"
            raise HgdlUsageError(f"{a.argument}: conflicts with {opt}")
    points = design_points(scen, axes)
    if len(points) * len(seed_list) > MAX_UNITS:
        raise HgdlUsageError(f"{len(points) * len(seed_list)} units: more than {MAX_UNITS}")
    sources = []
    for p in points:
        src = design_source(text, file, model, p.scenario, p.settings)
        try:
            hgdl.loads(src.text, file, scenario=src.scenario)
        except HgdlError as err:
            raise _located(err, src, p, file) from None
        sources.append(src)
    return SweepPlan(file, text, tuple(a.key for a in axes), tuple(points), tuple(sources),
                     seed_list, runs, iterations, command, scenarios is not None)


Progress = Callable[[int, int, int], None]  # done, failed, total


def run(
    sweep: SweepPlan,
    out: str | Path,
    executor: Executor | None = None,
    resume: bool = False,
    progress: Progress | None = None,
) -> SweepOutcome:
    """Run the units not yet done, then (if every unit is done) assemble ``out``.

    A KeyboardInterrupt stops the sweep; the finished units stay in the parts folder
    (``outcome.interrupted``), and ``resume=True`` continues from them.
    """
    fmt = table_format(out)
    if fmt == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise HgdlUsageError(
                f"--out {out}: Parquet needs pyarrow (pip install 'hgdl[sweep]'), or write .csv"
            ) from None
    store = PartStore(out, sweep.manifest(fmt), fmt)
    already = store.open(resume)
    units = sweep.units()
    todo = [u for u in units if u.key not in already]
    outcome = SweepOutcome(len(units), len(units) - len(todo), len(units) - len(todo))
    points = {p.index: p for p in sweep.points}

    def done(result: UnitResult) -> None:
        p = points[result.point]
        key = UnitSpec(result.point, result.seed, "", "", None, None, None, None).key
        cols = unit_columns(result, p.scenario, sweep.axes, p.values())
        store.write_metrics(key, result.metrics)
        write_part(store.part(key), cols, sweep.axes, fmt)
        outcome.done += 1
        if progress:
            progress(outcome.done, len(outcome.failures), outcome.total)

    def failed(spec: UnitSpec, message: str) -> None:
        outcome.failures[spec.key] = message
        if progress:
            progress(outcome.done, len(outcome.failures), outcome.total)

    if progress:
        progress(outcome.done, 0, outcome.total)
    try:
        (executor or LocalExecutor()).run(todo, done, failed)
    except KeyboardInterrupt:
        outcome.interrupted = True
        return outcome
    per_unit = {(u.point, u.seed): store.metrics(u.key) for u in units
                if u.key not in outcome.failures and store.metrics_path(u.key).exists()}
    outcome.summaries = summarize_points(sweep.points, per_unit, sweep.seeds)
    if outcome.complete:
        outcome.rows = assemble(out, store.parts(u.key for u in units), sweep.axes, fmt)
        store.remove()
    return outcome
