"""The public API end to end: load / loads with implementations, simulate, the example script."""

import runpy
from pathlib import Path

import numpy as np
import pytest

import hgdl

ROOT = Path(__file__).resolve().parents[2]

TEXT = """
machine tiny "two algorithms, one implemented in the embedding code"
event e1 act {
    outputs { error [m] }
    spec abs(error) < 1 mm
    algorithm a1 { cost 0.1 }
    algorithm a2 { cost 0.2 }
}
command go { S -> e1 }
simulation { runs 4 iterations 30 seed 3 }
"""


def precise(run, **parameters):
    return {"error": float(run.rng.normal(0.0, 0.5e-3))}  # meets 1 mm about 95 % of the time


@hgdl.batched
def sloppy(batch, **parameters):
    return {"error": np.array([rng.normal(0.0, 2e-3) for rng in batch.rngs])}


def test_loads_with_implementations_and_simulate():
    machine = hgdl.loads(TEXT, implementations={"e1.a1": precise, "e1.a2": sloppy})
    res = machine.simulate()
    assert (res.runs, res.iterations) == (4, 30)
    assert res.executions.sum() == 4 * 30
    again = machine.simulate()
    assert np.array_equal(res.means["algorithm_probability"], again.means["algorithm_probability"])
    other = machine.simulate(seed=4)
    assert not np.array_equal(res.means["algorithm_reliability"],
                              other.means["algorithm_reliability"])


def test_report_outputs_are_judged_by_the_specification():
    machine = hgdl.loads(TEXT, implementations={"e1.a1": precise, "e1.a2": sloppy})
    learner = machine.learner()
    ep = learner.start()
    step = ep.next_step()
    assert step.report(outputs={"error": 0.0005}) is True
    ep.finish()
    ep = learner.start()
    assert ep.next_step().report(outputs={"error": float("nan")}) is False
    ep.finish()


@pytest.mark.parametrize("jobs", [1, 2])
def test_failing_implementation_is_a_clear_error(jobs):
    def broken(run, **parameters):
        if run.iteration == 3:
            raise ValueError("sensor offline")
        return {"error": 0.0}

    machine = hgdl.loads(TEXT, implementations={"e1.a1": broken, "e1.a2": broken})
    with pytest.raises(hgdl.HgdlError, match=r"<string>:\d+:\d+: implementation of e1\.a\d .*"
                       r"raised ValueError: sensor offline"):
        machine.simulate(jobs=jobs)


def test_missing_output_is_a_clear_error():
    machine = hgdl.loads(TEXT, implementations={"e1.a1": lambda run: {"err": 0.0},
                                                "e1.a2": lambda run: {"err": 0.0}})
    with pytest.raises(hgdl.HgdlError, match="did not return output 'error'"):
        machine.simulate()


def test_embedding_example_runs(capsys):
    runpy.run_path(str(ROOT / "examples" / "embed_furnace.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "after 250 tasks" in out and "after 500 tasks" in out


ABORT = """
machine abort_demo "a failing first event aborts the task"
environment {
    door in {open, shut} = open
    chain door { open: [0.7, 0.3], shut: [0.4, 0.6] }
    observed yes
}
event e1 unlock {
    on failure abort
    sees door
    algorithm a1 { cost 0  reliability { open: 1.0, shut: 0.0 } }
}
event e2 enter {
    algorithm a2 { cost 0  reliability 1.0 }
}
command go { S -> e1 e2 }
simulation { runs 20 iterations 200 seed 5 }
"""


def test_abort_on_failure_and_markov_state():
    """e1 fails exactly when the door is shut; then e2 must not run (on failure abort)."""
    res = hgdl.loads(ABORT).simulate()
    e1, e2 = res.executions[0, 0], res.executions[1, 0]
    assert e1 == 20 * 200
    shut = e1 - e2  # every failure of e1 skipped one e2
    # stationary Pr{shut} = 0.3 / (0.3 + 0.4) = 3/7.  The occupation fraction of a two-state
    # chain with second eigenvalue lam = 1 - 0.3 - 0.4 has variance (1 + lam) / (1 - lam) times
    # the binomial one; allow 4 of those standard errors (the start in 'open' biases the
    # fraction by about (3/7) / (1 - lam) / 200 = 0.003, a third of one standard error)
    lam = 1 - 0.3 - 0.4
    se = np.sqrt(3 / 7 * 4 / 7 / e1 * (1 + lam) / (1 - lam))
    assert abs(shut / e1 - 3 / 7) < 4 * se
    assert np.all(res.success_rate <= 1.0)
    assert float(res.success_rate.mean()) == pytest.approx(1 - shut / e1, abs=1e-12)
