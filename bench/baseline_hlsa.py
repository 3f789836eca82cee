"""A straightforward pure-Python implementation of the same scheme, one run and one step at a time.

It is the baseline the vectorized runtime is measured against (``bench/bench_simulate.py``): the
same equations - (6.10)/(7.2) reliability estimates, Fu's acceleration, (5.20)/(5.24) probability
updates with ties split, propagation (5.1)-(5.5) - written as plain loops over floats, for
table-driven machines.  Its random numbers come from Python's ``random``; it is not meant to match
the runtime draw for draw, only in what it computes per step.  What does not change during a
simulation (the events by name, what each production subset sees) is looked up once, as any
straightforward implementation would.

It issues the machine's first command at every task run and has no world model: for a
table-driven scenario that is the same job whenever the world cannot change the outcomes or the
commands (the furnace's ``thesis``: the outcomes come from Table 7.1, and the trigger of its
second command reads features of a plant that is not run, so it never holds).
"""

from __future__ import annotations

import random

from hgdl.model.machine import MachineModel
from hgdl.model.states import subset_sees


def simulate_baseline(
    machine: MachineModel, runs: int, iterations: int, seed: int = 0
) -> list[float]:
    """Simulate ``runs`` x ``iterations`` task runs; returns the mean series of p(production 0)."""
    env = machine.environment
    learning = machine.learning
    lam_r, lam_a, lam_p = (learning.forgetting_reliability, learning.forgetting_algorithm,
                           learning.forgetting_production)
    subsets = machine.subsets()
    events = {e.name: e for e in machine.events}
    sees = {nt: subset_sees(machine, *nt) for nt in subsets}
    series = [0.0] * iterations
    for run in range(runs):
        rnd = random.Random(seed * 100003 + run)
        true = dict(env.initial)
        believed = dict(env.initial)
        # bottom automata: (event, state key) -> dict of lists
        bottom: dict = {}
        top: dict = {}

        def event_automaton(ev, state, bottom=bottom):
            key = (ev.name, tuple(state[v] for v in ev.sees))
            if key not in bottom:
                k = len(ev.algorithms)
                bottom[key] = {"p": [a.probability for a in ev.algorithms], "r": [1.0] * k,
                               "n": [0] * k, "m": [0.0] * k, "u": 0}
            return bottom[key]

        def subset_automaton(nt, state, top=top):
            key = (nt, tuple(state[v] for v in sees[nt]))
            if key not in top:
                ids = subsets[nt]
                top[key] = {"p": [machine.productions[i].probability for i in ids],
                            "p0": [machine.productions[i].probability for i in ids], "u": 0}
            return top[key]

        for it in range(iterations):
            for sw in env.schedule:
                if sw.iteration == it:
                    true[sw.variable] = sw.value
            state = true if env.observed else believed
            command = machine.commands[0]
            nt = (command.name, command.start)
            derivation = []
            task = []
            while nt is not None:
                auto = subset_automaton(nt, state)
                ids = subsets[nt]
                u, acc, k = rnd.random(), 0.0, len(ids) - 1
                for j, pj in enumerate(auto["p"]):
                    acc += pj
                    if u < acc:
                        k = j
                        break
                prod = machine.productions[ids[k]]
                derivation.append((nt, auto, k))
                task.extend(prod.events)
                nt = (command.name, prod.next) if prod.next else None
            for name in task:
                ev = events[name]
                auto = event_automaton(ev, state)
                u, acc, j = rnd.random(), 0.0, len(ev.algorithms) - 1
                for i, pi in enumerate(auto["p"]):
                    acc += pi
                    if u < acc:
                        j = i
                        break
                alg = ev.algorithms[j]
                rel = alg.reliability[tuple(true[v] for v in ev.sees)]
                y = 1.0 if rnd.random() < rel else 0.0
                n = auto["n"][j]
                auto["m"][j] += (y - auto["m"][j]) / (n + 1)
                obs = auto["m"][j] if learning.acceleration else y
                auto["r"][j] = (lam_r * n * auto["r"][j] + (n * (1 - lam_r) + 1) * obs) / (n + 1)
                auto["n"][j] = n + 1
                jv = [1 - auto["r"][i] + ev.algorithms[i].cost for i in range(len(ev.algorithms))]
                best = min(jv)
                win = [i for i, v in enumerate(jv) if v <= best + 1e-12]
                kk = auto["u"]
                for i in range(len(jv)):
                    d = 1.0 / len(win) if i in win else 0.0
                    p0 = ev.algorithms[i].probability
                    auto["p"][i] = (lam_a * (kk + 1) * auto["p"][i] + (kk * (1 - lam_a) + 1) * d
                                    + (1 - lam_a) * p0) / (kk + 2)
                auto["u"] = kk + 1
            for nt_, auto, _k in derivation:
                ids = subsets[nt_]
                jv = []
                for pid in ids:
                    prod = machine.productions[pid]
                    if not prod.events:
                        jv.append(1 - learning.empty_reliability)
                        continue
                    r_prod, c_prod = 1.0, 0.0
                    for name in prod.events:
                        ev = events[name]
                        ea = event_automaton(ev, state)
                        r_prod *= sum(p * r for p, r in zip(ea["p"], ea["r"], strict=True))
                        c_prod += sum(p * a.cost for p, a in zip(ea["p"], ev.algorithms,
                                                                 strict=True))
                    jv.append(1 - r_prod + c_prod)
                best = min(jv)
                win = [i for i, v in enumerate(jv) if v <= best + 1e-12]
                kk = auto["u"]
                for i in range(len(jv)):
                    d = 1.0 / len(win) if i in win else 0.0
                    auto["p"][i] = (lam_p * (kk + 1) * auto["p"][i] + (kk * (1 - lam_p) + 1) * d
                                    + (1 - lam_p) * auto["p0"][i]) / (kk + 2)
                auto["u"] = kk + 1
            first = next(iter(subsets))
            series[it] += subset_automaton(first, state)["p"][0] / runs
    return series
