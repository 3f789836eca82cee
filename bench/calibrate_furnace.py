"""Monte Carlo calibration of the furnace case's reliabilities against Table 7.1.

Runs the machine of ``examples/furnace.hgd`` (its world model, implementations, parameters and
specifications) over many sample functions x task runs, the fuel switching from methane to
methane + N2 at task run 200, every task run doing e1, e2 and then e3 or e4, so each algorithm is
scored with the estimators' state as it is in a run.  Two contexts:

* ``learning``: a task run does e3 with the probability the learning machine gives production 0
  at that task run - the mean over 50 runs of the file's table-driven scenario ``thesis``
  (Fig. 7.1: about 0.2 before the switch, rising to 0.7 after it).  This is the context the
  algorithms meet in ``hgdl simulate``; the tolerances are calibrated in it.
* ``uniform``: e3 or e4 with probability 1/2 in every task run.

The estimators learn where the plant has been run, so the optimizers' reliabilities depend on
how often each one runs (the events are not independent).  Prints, per context, algorithm and
state, the measured reliability, the sample size and 95 % intervals, next to Table 7.1, as
Markdown tables (those in docs/furnace.md).  Trials of one sample function are correlated, so
the second interval treats the sample functions as clusters.

Run:  .venv/bin/python bench/calibrate_furnace.py [--runs 50] [--tasks 500] [--seed 1]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import hgdl
from hgdl.plants.furnace.montecarlo import STATES, Tally, learning_schedule, run_tasks

ROOT = Path(__file__).resolve().parents[1]
TABLE_7_1 = {
    ("a11", "methane"): 1.00, ("a11", "methane_n2"): 1.00,
    ("a21", "methane"): 1.00, ("a21", "methane_n2"): 1.00,
    ("a31", "methane"): 0.60, ("a31", "methane_n2"): 0.80,
    ("a41", "methane"): 0.70, ("a41", "methane_n2"): 0.55,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", default=str(ROOT / "examples" / "furnace.hgd"))
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--tasks", type=int, default=500)
    parser.add_argument("--switch", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--context", choices=("learning", "uniform", "both"), default="both")
    args = parser.parse_args()
    compiled = hgdl.load(args.file)
    machine = compiled.model
    contexts = ("learning", "uniform") if args.context == "both" else (args.context,)
    for context in contexts:
        p_e3: float | np.ndarray = 0.5
        if context == "learning":
            p_e3 = learning_schedule(compiled, args.tasks)
        start = time.perf_counter()
        tally = run_tasks(machine, args.runs, args.tasks, args.switch, args.seed,
                          e3_probability=p_e3)
        elapsed = time.perf_counter() - start
        print(f"context {context}: {args.runs} runs x {args.tasks} task runs, switch at "
              f"{args.switch}, seed {args.seed}: {elapsed:.1f} s\n")
        table(tally)
        print()


def table(tally: Tally) -> None:
    """Print one context's results as a Markdown table."""
    print("| algorithm | state | Table 7.1 | measured | n | 95 % interval (Wilson) "
          "| 95 % interval (runs as clusters) | invalid outputs |")
    print("|---|---|---|---|---|---|---|---|")
    for alg in ("a11", "a21", "a31", "a41"):
        for state in STATES:
            lo, hi = tally.interval(alg, state)
            clo, chi = tally.run_interval(alg, state)
            print(f"| {alg} | {state} | {TABLE_7_1[alg, state]:.2f} | "
                  f"{tally.reliability(alg, state):.3f} | {tally.trials(alg, state)} | "
                  f"[{lo:.3f}, {hi:.3f}] | [{clo:.3f}, {chi:.3f}] | "
                  f"{tally.invalid(alg, state)} |")


if __name__ == "__main__":
    main()
