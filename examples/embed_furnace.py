"""Embedding a compiled machine in your own supervisor: the glass furnace, driven on-line.

The supervisor below runs its own controllers (here a stand-in: each strategy meets its target
with the probabilities of Table 7.1, and the fuel changes from pure methane to methane + nitrogen
after 200 tasks, which the machine is not told).  The machine chooses the strategy (production)
and learns from each success or failure; halfway through, the supervisor saves what the machine
learned, and a "restarted" supervisor resumes from the file.

One sample function is one possible history: in about 70 % of them the machine moves to the
efficiency strategy after the fuel change (the mean over 50 of them is the thesis's Fig. 7.1:
``hgdl simulate examples/furnace.hgd``); in the others the stale estimate of the efficiency
strategy keeps it from being tried again.

Run:  .venv/bin/python examples/embed_furnace.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

import hgdl

HERE = Path(__file__).resolve().parent

#: how often each of our controllers meets its specification, per fuel (Table 7.1)
OUR_PLANT = {
    "methane": {"a11": 1.00, "a21": 1.00, "a31": 0.60, "a41": 0.70},
    "methane_n2": {"a11": 1.00, "a21": 1.00, "a31": 0.80, "a41": 0.55},
}


def run_controller(algorithm: str, fuel: str, rng: np.random.Generator) -> bool:
    """Our own controller for one primitive event: did it meet the event's specification?"""
    return bool(rng.random() < OUR_PLANT[fuel][algorithm])


def supervise(learner, tasks: range, rng: np.random.Generator) -> None:
    for n in tasks:
        fuel = "methane" if n < 200 else "methane_n2"
        episode = learner.start("regular_operation")  # the machine does not observe the fuel
        for step in episode:  # one step per event of the chosen task, in order
            step.report(success=run_controller(step.algorithm, fuel, rng))
        episode.finish()


def strategy_probabilities(learner) -> str:
    snap = learner.snapshot()
    prod = snap["productions"]
    p0 = prod[0]["fuel=methane"]["probability"]
    p1 = prod[1]["fuel=methane"]["probability"]
    r31 = snap["algorithms"]["e3"]["a31"]["fuel=methane"]["reliability"]
    r41 = snap["algorithms"]["e4"]["a41"]["fuel=methane"]["reliability"]
    return (f"p(max thermal efficiency) = {p0:.3f}, p(min pollutants) = {p1:.3f}; "
            f"estimated R(a31) = {r31:.2f}, R(a41) = {r41:.2f}")


def main() -> None:
    machine = hgdl.load(HERE / "furnace.hgd")
    rng = np.random.default_rng(1)
    learner = machine.learner(seed=1)
    supervise(learner, range(0, 250), rng)
    print("after 250 tasks:  ", strategy_probabilities(learner))
    with tempfile.TemporaryDirectory() as folder:
        saved = Path(folder) / "furnace-learned.json"
        learner.save(saved)  # atomic: a crash mid-write keeps the previous file
        resumed = machine.restore(saved)  # e.g. after the supervisor restarts
    supervise(resumed, range(250, 500), rng)
    print("after 500 tasks:  ", strategy_probabilities(resumed))


if __name__ == "__main__":
    main()
