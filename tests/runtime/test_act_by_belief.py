"""Acting by the filter's belief (``act by belief``): the state each automaton is chosen in is
drawn from the HMM belief b_n, with one more uniform of the sensor stream (docs/state.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import hgdl

TEXT = """machine m "acts by its belief"
environment {{
    fuel in {{methane, n2}} = methane
    {chain}
    sensor vague of fuel {{ methane: [{r}, {q}], n2: [{q}, {r}] }}
        filter {{ methane: [0.9, 0.1], n2: [0.1, 0.9] }} {act}
    estimate fuel by vague
    observed no
}}
simulation {{ runs 400 iterations 30 seed 3 }}
event e3 {{ sees fuel
    algorithm a31 {{ cost 0.1 reliability {{ methane: 0.60, n2: 0.80 }} }}
    algorithm a32 {{ cost 0.2 reliability {{ methane: 0.70, n2: 0.50 }} }} }}
command run {{ S -> e3 }}
"""


def machine(act: str = "act by belief", r: float = 0.5, chain: str = "") -> hgdl.Machine:
    return hgdl.loads(TEXT.format(act=act, r=r, q=round(1 - r, 12), chain=chain))


def test_believed_state_is_drawn_from_the_belief() -> None:
    """An uninformative sensor (both rows [0.5, 0.5]) leaves the belief at the prediction of
    the machine's model from the initial value: b_n(methane) = 1/2 + 1/2 (0.8)^n.  The fuel
    stays methane, so Pr{believed = true} at task run n is b_n(methane) when the machine acts
    by its belief, and 1 when it acts on the most probable value (b_n(methane) >= 1/2, ties to
    the first value).  400 runs x 30 task runs of independent draws: the mean's standard error
    is sqrt(400 sum_n p_n (1 - p_n)) / (400 x 30); 4 of them."""
    p = 0.5 + 0.5 * 0.8 ** np.arange(30)
    correct = machine().simulate().means["event_state_correct"][:, 0]
    se = math.sqrt(400 * float(np.sum(p * (1 - p)))) / (400 * 30)
    assert abs(correct.mean() - p.mean()) < 4 * se
    assert correct[0] == 1.0  # b_0: the point mass on the initial value, updated by a reading
    # per task run: within 4 binomial standard errors of b_n (the late ones, p near 1/2)
    assert np.all(np.abs(correct[10:] - p[10:]) < 4 * np.sqrt(p[10:] * (1 - p[10:]) / 400))
    argmax = machine(act="").simulate().means["event_state_correct"][:, 0]
    assert np.all(argmax == 1.0)
    assert np.array_equal(argmax, machine(act="act by most_probable").simulate()
                          .means["event_state_correct"][:, 0])


def test_same_results_whatever_jobs() -> None:
    m = machine(r=0.8, chain="chain fuel { methane: [0.95, 0.05], n2: [0.1, 0.9] }")
    a, b = m.simulate(runs=12, jobs=1), m.simulate(runs=12, jobs=3)
    assert set(a.means) == set(b.means) and a.means
    assert all(np.array_equal(a.means[k], b.means[k]) for k in a.means)


def drive(learner: hgdl.Learner, episodes: range) -> list[tuple[str, ...]]:
    out = []
    for n in episodes:
        readings = {"vague": "n2" if n % 3 else "methane"} if n % 2 == 0 else None
        ep = learner.start(state={"fuel": "n2" if n >= 8 else "methane"}, readings=readings)
        for step in ep:
            step.execute()
        ep.finish()
        out.append(tuple(s.algorithm for s in ep.steps))
    return out


def test_learner_acts_by_belief_and_save_restore_continues(tmp_path: Path) -> None:
    m = machine(r=0.8, chain="chain fuel { methane: [0.95, 0.05], n2: [0.1, 0.9] }")
    whole = m.learner(seed=5)
    applied = drive(whole, range(20))
    first = m.learner(seed=5)
    drive(first, range(9))
    path = tmp_path / "state.json"
    first.save(path)
    resumed = m.restore(path)
    assert drive(resumed, range(9, 20)) == applied[9:]
    assert resumed.snapshot() == whole.snapshot()
    a, b = whole._estimation.state_arrays(), resumed._estimation.state_arrays()
    assert a.keys() == b.keys() and a
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_learner_estimate_is_a_draw_from_the_belief() -> None:
    """On-line, the estimate after each episode's readings is the value the sensor stream's
    extra uniform draws from the belief (the inverse CDF of b_n)."""
    learner = machine(r=0.8).learner(seed=2)
    est = learner._estimation
    (k,) = est.sampled
    drawn = set()
    for _ in range(40):
        rng_state = est.rngs[0].bit_generator.state
        ep = learner.start(readings={"vague": "n2"})
        g = np.random.Generator(np.random.PCG64())
        g.bit_generator.state = rng_state
        u = g.random((1, 2))[0, 1]  # the reading was given: the draw uses the second uniform
        expected = int(u >= est.belief[k][0, 0])
        assert est.estimate[k, 0] == expected
        drawn.add(expected)
        for step in ep:
            step.report(success=True)
        ep.finish()
    assert drawn == {0, 1}
