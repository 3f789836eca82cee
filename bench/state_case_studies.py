"""The estimated-state case studies of docs/state.md: table and figures.

Run: ``.venv/bin/python bench/state_case_studies.py [--robot-runs N]`` (nice it on a shared
machine).  Furnace (Table 7.1 outcomes, 50 runs x 500 task runs, fuel switch at 200): forgetting
alone (``thesis``), the gas analyser through the HMM filter (``thesis_tracked``; acting by its
belief, ``thesis_belief``), read as it is (``thesis_analyser``), and Page-Hinkley change
detection (``thesis_detected``).  Robot (plant models, lights off at 150): forgetting alone
(``lights_off``) against the spot-noise monitor (``lights_off_monitored``), a few runs of 400
task runs (the plant simulation is slow).

Measures, per run, then the mean with a 95 % interval over runs (1.96 standard errors):

* adaptation delay: task runs after the switch until the run's chosen task is optimal in the true
  state for 20 consecutive task runs (furnace; runs that never get there are counted apart);
* regret to 500 tasks: the sum over task runs of (true J of the chosen task - the optimum J in
  the true state) (furnace, where the reliabilities are known);
* false alarms per 1000 tasks before the switch (change detection), wrong beliefs per 1000 tasks;
* robot: success rate over the task runs after the switch.

Writes docs/figures/state_furnace.png and docs/figures/state_robot.png and prints the markdown
table of docs/state.md.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

import hgdl
from hgdl.runtime.results import Results
from hgdl.runtime.simulate import run_simulation

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
HOLD = 20  # consecutive optimal task runs that count as adapted


def interval(values: np.ndarray) -> str:
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return "-"
    mean = float(values.mean())
    if len(values) < 2:
        return f"{mean:.1f}"
    half = 1.96 * float(values.std(ddof=1)) / math.sqrt(len(values))
    return f"{mean:.1f} [{mean - half:.1f}, {mean + half:.1f}]"


def simulate(machine: hgdl.Machine, scenario: str | None, runs: int, iterations: int,
             gather: tuple[str, ...]) -> tuple[Results, dict[str, np.ndarray]]:
    """The results and the gathered per-run series, (iterations, runs)."""
    prog = machine.with_scenario(scenario).program
    outcome = run_simulation(prog, runs, iterations, gather=gather, jobs=1)
    res = Results.from_partial(prog, outcome.partial, iterations, outcome.completed,
                               outcome.elapsed)
    return res, outcome.partial.per_run


def adaptation(machine: hgdl.Machine, scenario: str | None, runs: int, iterations: int, switch: int,
               optimum: np.ndarray) -> tuple[dict[str, object], Results]:
    """Adaptation delay, regret, false alarms and wrong beliefs of one scenario (see above).

    ``optimum``: the optimum J at each task run (iterations,), or J*(x) per full state
    (n_states,), then weighed by the runs' true-state occupancy."""
    res, per_run = simulate(machine, scenario, runs, iterations,
                            ("task_true_cost_function", "task_cost_function"))
    if optimum.shape[0] != iterations:
        optimum = res.means["true_state_occupancy"] @ optimum
    true_j = per_run["task_true_cost_function"]  # (iterations, runs)
    gap = true_j - optimum[:, None]
    optimal = np.abs(gap) < 1e-9
    delays, never = [], 0
    for r in range(runs):
        after = optimal[switch:, r]
        run = np.convolve(after.astype(int), np.ones(HOLD, dtype=int), "valid") == HOLD
        hit = np.flatnonzero(run)
        if len(hit):
            delays.append(int(hit[0]))
        else:
            never += 1
    e3 = [e.name for e in machine.model.events].index("e3")
    wrong = "-"
    if "event_state_correct" in res.means:
        wrong = f"{1000 * float(1 - res.means['event_state_correct'][:, e3].mean()):.0f}"
    doc = res.to_dict()
    false = "-"
    if "change_detection" in doc:
        false = f"{doc['change_detection']['false_alarms_per_1000_tasks']:.1f}"
    return {
        "delay": interval(np.array(delays)) + (f" ({never} runs never)" if never else ""),
        "regret": interval(gap.sum(axis=0)),
        "false": false,
        "wrong": wrong,
        "success": interval(100 * per_run["task_success"][switch:].mean(axis=0)),
    }, res


def optimum_series(machine: hgdl.Machine, scenario: str, iterations: int) -> np.ndarray:
    """The optimum J in the true state at each task run (the schedule's states)."""
    return np.asarray(machine.simulate(scenario=scenario, runs=1, iterations=iterations)
                      .extra["regret"]["optimal_cost_function"])


def furnace(runs: int = 50, iterations: int = 500) -> tuple[list[str], dict[str, Results]]:
    machine = hgdl.load(ROOT / "examples" / "furnace.hgd")
    switch = 200
    optimum = optimum_series(machine, "thesis", iterations)
    rows, kept = [], {}
    for scen, label in (("thesis", "forgetting alone"), ("thesis_tracked", "analyser + HMM filter"),
                        ("thesis_belief", "analyser + HMM filter, acting by its belief"),
                        ("thesis_analyser", "analyser read as it is"),
                        ("thesis_detected", "Page-Hinkley detection")):
        m, kept[scen] = adaptation(machine, scen, runs, iterations, switch, optimum)
        rows.append(f"| furnace | {label} (`{scen}`) | {m['delay']} | {m['regret']} | "
                    f"{m['false']} | {m['wrong']} |")
    return rows, kept


def furnace_models(runs: int, iterations: int = 500,
                   samples: int = 200) -> tuple[list[str], dict[str, Results]]:
    """The furnace models: regret against the models' own R(a|x) (Monte Carlo estimates)."""
    base = hgdl.load(ROOT / "examples" / "furnace.hgd")
    switch = 200
    machine, reliabilities = with_estimated_reliabilities(base, samples, None)
    optimum = optimum_by_state(machine, None, reliabilities)
    print(f"furnace models J*(x) under the estimates: {optimum}", flush=True)
    rows, kept = [], {}
    for scen, label in ((None, "forgetting alone, furnace models"),
                        ("fuel_monitored", "residual monitor, furnace models")):
        m, kept[scen or "models"] = adaptation(machine, scen, runs, iterations, switch, optimum)
        rows.append(f"| furnace | {label} (`{scen or 'no scenario'}`, {runs} runs) | "
                    f"{m['delay']} | {m['regret']} | {m['false']} | {m['wrong']} |")
        print(rows[-1], flush=True)
    return rows, kept


def with_estimated_reliabilities(machine: hgdl.Machine, samples: int,
                                 scenario: str | None) -> tuple[hgdl.Machine, dict]:
    """The machine with every implemented algorithm's R(a|x) set to its Monte Carlo estimate
    (``hgdl analyze --samples``), so the runtime records regret against those estimates."""
    from dataclasses import replace

    from hgdl.analysis.estimation import estimate_reliabilities

    est = estimate_reliabilities(machine.model, samples, scenario=scenario,
                                 seed=machine.model.simulation.seed)
    events = []
    for ev in machine.model.events:
        algs = []
        for alg in ev.algorithms:
            own = {k[2]: e.reliability for k, e in est.items() if k[:2] == (ev.name, alg.name)}
            algs.append(replace(alg, reliability=own) if own else alg)
        events.append(replace(ev, algorithms=tuple(algs)))
    model = replace(machine.model, events=tuple(events))
    return hgdl.Machine(model, None), {k: e.reliability for k, e in est.items()}


def optimum_by_state(machine: hgdl.Machine, scenario: str | None,
                     reliabilities: dict[tuple[str, str, tuple[str, ...]], float]) -> np.ndarray:
    """J*(x) in every full state x under the estimated reliabilities (hgdl analyze's optimum)."""
    from hgdl.analysis.optimum import optimum

    prog = machine.with_scenario(scenario).program
    opt = optimum(machine.model, scenario=scenario, reliabilities=reliabilities)
    by_key = {c.key: c.least_cost_task.cost_function for c in opt.commands
              if c.least_cost_task is not None}
    out = np.full(prog.n_states, np.nan)
    for s, combo in enumerate(prog.full_states):
        full = tuple(prog.values[i][c] for i, c in enumerate(combo))
        seen = [k for k in by_key if all(x in full for x in k)]
        out[s] = by_key[max(seen, key=len)]
    return out


def robot(runs: int, iterations: int = 400,
          samples: int = 400) -> tuple[list[str], dict[str, Results]]:
    base = hgdl.load(ROOT / "examples" / "robot.hgd")
    switch = 150
    t0 = time.perf_counter()
    machine, reliabilities = with_estimated_reliabilities(base, samples, "lights_off")
    print(f"robot reliabilities from {samples} samples: {time.perf_counter() - t0:.0f} s",
          flush=True)
    optimum = optimum_by_state(machine, "lights_off", reliabilities)
    print(f"robot J*(x) under the estimates: {optimum}", flush=True)
    rows, kept = [], {}
    for scen, label in (("lights_off", "forgetting alone"),
                        ("lights_off_monitored", "spot-noise monitor")):
        m, kept[scen] = adaptation(machine, scen, runs, iterations, switch, optimum)
        rows.append(f"| robot | {label} (`{scen}`, {runs} runs) | {m['delay']} | {m['regret']} "
                    f"| - | {m['wrong']} |")
        print(rows[-1], f"success after the switch {m['success']} %", flush=True)
    return rows, kept


def figure(path: Path, results: dict[str, Results], event: int, switch: int, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for scen, res in results.items():
        n = np.arange(1, res.iterations + 1)
        window = 10
        smooth = np.convolve(res.success_rate, np.ones(window) / window, "valid")
        axes[0].plot(n[window - 1:], smooth, label=scen)
        if "event_state_correct" in res.means:
            axes[1].plot(n, res.means["event_state_correct"][:, event], label=scen)
    for ax in axes:
        ax.axvline(switch, color="grey", lw=0.8, ls="--")
        ax.set_xlabel("task run")
        ax.legend(fontsize=7)
    axes[0].set_ylabel(f"success rate (mean of {window})")
    axes[1].set_ylabel("believed state = true state")
    axes[1].set_ylim(-0.02, 1.02)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robot-runs", type=int, default=20)
    ap.add_argument("--robot-iterations", type=int, default=500)
    ap.add_argument("--robot-samples", type=int, default=400)
    ap.add_argument("--furnace-model-runs", type=int, default=20)
    ap.add_argument("--only", choices=("thesis", "models", "robot"), action="append")
    args = ap.parse_args()
    only = set(args.only or ("thesis", "models", "robot"))
    t0 = time.perf_counter()
    rows: list[str] = []
    if "thesis" in only:
        more, fres = furnace()
        rows += more
        figure(FIGURES / "state_furnace.png", fres, 2, 200,
               "Furnace, fuel switch at 200 (Table 7.1 outcomes, 50 runs)")
    if "models" in only:
        more, mres = furnace_models(args.furnace_model_runs, samples=args.robot_samples)
        rows += more
        figure(FIGURES / "state_furnace_models.png", mres, 2, 200,
               f"Furnace models, fuel switch at 200 ({args.furnace_model_runs} runs)")
    if "robot" in only:
        more, rres = robot(args.robot_runs, args.robot_iterations, args.robot_samples)
        rows += more
        figure(FIGURES / "state_robot.png", rres, 0, 150,
               f"Robot, lights off at 150 ({args.robot_runs} runs)")
    print("| case | machine | adaptation delay after the switch [task runs] | regret to 500 "
          "tasks | false alarms per 1000 tasks | wrong beliefs per 1000 tasks (e3) |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
