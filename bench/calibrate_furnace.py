"""Monte Carlo calibration of the furnace case's reliabilities against Table 7.1.

Runs the machine of ``examples/furnace.hgd`` (its world model, implementations, parameters and
specifications) over many sample functions x task runs, the fuel switching from methane to
methane + N2 at task run 200, every task run choosing e3 or e4 with probability 1/2 after e1 and
e2, so each algorithm is scored with the estimators' state as it is in a run.  Prints, per
algorithm and state, the measured reliability, the sample size and a 95 % Wilson interval, next
to Table 7.1, as a Markdown table (the one in docs/furnace.md).  Trials of one sample function
are correlated, so a second interval treats the sample functions as clusters.

Run:  .venv/bin/python bench/calibrate_furnace.py [--runs 50] [--tasks 500] [--seed 1]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import hgdl
from hgdl.plants.furnace.montecarlo import STATES, run_tasks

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
    args = parser.parse_args()
    machine = hgdl.load(args.file).model
    start = time.perf_counter()
    tally = run_tasks(machine, args.runs, args.tasks, args.switch, args.seed)
    elapsed = time.perf_counter() - start
    print(f"{args.runs} runs x {args.tasks} task runs, switch at {args.switch}, seed {args.seed}: "
          f"{elapsed:.1f} s\n")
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
