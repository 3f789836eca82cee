"""bench/bench_schemes.py runs the schemes side by side, a chunk of task runs of each in turn,
so that a changing load falls on every scheme alike: the interleaving must not change what
each scheme's simulation does (its regret is that of a run on its own)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

import hgdl
from hgdl.analysis.regret_report import optimal_cost_function
from hgdl.runtime.override import scheme_choice, with_scheme
from hgdl.schemes import registry

ROOT = Path(__file__).resolve().parents[2]


def bench_module():  # type: ignore[no-untyped-def]
    path = ROOT / "bench" / "bench_schemes.py"
    spec = importlib.util.spec_from_file_location("bench_schemes", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_side_by_side_runs_are_the_runs_of_each_scheme_alone() -> None:
    bench = bench_module()
    machine = hgdl.load(ROOT / "examples" / "inspection.hgd")
    jstar = optimal_cost_function(machine.program)
    programs = {name: with_scheme(machine.program, scheme_choice(name),
                                  drop_probability_forgetting=True)
                for name in registry.names()}
    together = bench.run_side_by_side(programs, jstar, 3, 23, chunk=4)
    assert set(together) == set(registry.names())
    regrets = []
    for name, program in programs.items():
        alone = bench.Runner(program, jstar, 3, 23)
        alone.chunk(23)
        assert together[name].done == 23 and together[name].cpu > 0
        assert np.array_equal(together[name].regret, alone.regret), name
        regrets.append(alone.regret)
    assert len({r.tobytes() for r in regrets}) > 1  # the schemes do differ


def test_the_robot_table_comes_from_the_priors_file_in_the_repository() -> None:
    """The robot's table-driven machine is built from bench/robot_lights_off_priors.json alone
    (no file outside the repository): every algorithm of every event gets its estimate, e3 one
    per lights state, and the machine runs on tables."""
    bench = bench_module()
    assert bench.ROBOT_PRIORS.is_file()
    text = bench.robot_table_text(str(bench.ROBOT_PRIORS))
    machine = hgdl.loads(text, scenario="lights_off")
    assert "outcomes table" in text
    algorithms = sum(len(e.algorithms) for e in machine.model.events)
    assert text.count("        reliability ") == algorithms
    assert "reliability { off: " in text  # e3 sees the lights
    assert np.isfinite(optimal_cost_function(machine.program)).all()
