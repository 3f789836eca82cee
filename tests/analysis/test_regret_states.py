"""J*(x) of the regret report is the optimum of the command in x's own state, also when
variables share value names (``x``/``y`` for every variable)."""

import sys
from pathlib import Path

import numpy as np

from hgdl.analysis.optimum import optimum
from hgdl.analysis.regret_report import optimal_cost_function
from hgdl.model.bind import bind_text
from hgdl.runtime.program import compile_machine

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

import generated  # noqa: E402


def test_optimal_cost_function_reads_each_full_states_own_optimum():
    machine = bind_text(generated.state_variables(3))
    program = compile_machine(machine)
    jstar = optimal_cost_function(program)
    whole = optimum(machine)
    by_key = {c.key: c.least_cost_task.cost_function for c in whole.commands}
    for s in range(program.n_states):
        digits = [(s // 2 ** (2 - v)) % 2 for v in range(3)]
        key = tuple(program.values[v][d] for v, d in enumerate(digits))
        assert jstar[s] == by_key[key]
    assert len(set(jstar.tolist())) > 1  # the states differ, so a wrong lookup would show
    assert np.all(np.isfinite(jstar))
