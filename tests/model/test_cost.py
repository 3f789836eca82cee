"""The memory estimate of a simulation, made from the description (``hgdl.model.cost``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hgdl.model import cost
from hgdl.model.bind import bind_file, bind_text

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))

import generated  # noqa: E402


@pytest.mark.parametrize("path", sorted((ROOT / "examples").glob("*.hgd")),
                         ids=lambda p: p.name)
def test_counts_are_those_the_runtime_compiles(path: Path) -> None:
    """Full states and automata counted from the model equal the compiled program's."""
    from hgdl.runtime.memory import simulation_bytes
    from hgdl.runtime.program import compile_machine

    machine = bind_file(path)
    program = compile_machine(machine)
    estimate = cost.estimate(machine)
    assert estimate.full_states == program.n_states
    assert estimate.bottom_automata == program.bottom.size
    assert estimate.top_automata == program.top.size
    parts = dict(estimate.parts)
    assert parts["the recorded series"] == simulation_bytes(
        program, machine.simulation.runs, machine.simulation.iterations)
    assert not [w for w in machine.warnings if "of memory" in w.message]


def test_counts_of_generated_state_variables() -> None:
    """n binary variables, event e_i seeing v_i, one task of all: 2n event automata, and the
    task's subset sees every variable, so 2**n subset automata (thesis 5.5)."""
    estimate = cost.estimate(bind_text(generated.state_variables(10)))
    assert (estimate.full_states, estimate.bottom_automata, estimate.top_automata) == (
        1024, 20, 1024)


def _direct(text: str) -> str:
    """``text`` with its production subset directly reinforced (the dense layout)."""
    return text.replace("    S -> ", "    learning S { reinforcement direct }\n    S -> ", 1)


def _memory_warnings(text: str) -> list[str]:
    return [w.message for w in bind_text(text, "v.hgd").warnings if "of memory" in w.message]


def test_the_warning_follows_the_machine_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    text = generated.state_variables(20)  # 2**20 automata, one visited
    needs = cost.estimate(bind_text(text)).bytes
    # 10 runs' values of 2**20 automata alone are 0.4 GB; everything, less than 2 GB
    assert 10 * 8 * 2**20 * 5 < needs < 2e9
    # 16 times the automata (24 variables): about 16 times the memory (the fixed parts aside)
    assert 15 < cost.estimate(bind_text(generated.state_variables(24))).bytes / needs < 17
    total = int(needs / cost.SHARE * 0.95)  # just too little
    monkeypatch.setattr(cost, "physical_bytes", lambda: total)
    warnings = [w for w in bind_text(text, "v.hgd").warnings if "of memory" in w.message]
    assert len(warnings) == 1
    w = warnings[0]
    assert w.message.startswith("simulating 10 runs x 50 iterations needs about "
                                f"{cost.gigabytes(needs)} of memory")
    assert f"more than this machine's {cost.gigabytes(total)} allow" in w.message
    assert "1048576 full states" in w.message
    assert w.span is not None and w.span.line == 25  # the simulation block
    monkeypatch.setattr(cost, "physical_bytes", lambda: 8_000_000_000)
    assert not [w for w in bind_text(text).warnings if "of memory" in w.message]
    monkeypatch.setattr(cost, "physical_bytes", lambda: None)
    assert not [w for w in bind_text(text).warnings if "of memory" in w.message]


def test_the_sparse_layout_fits_where_the_dense_one_does_not(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """On a machine of 24 GB: 22 binary variables fit in the sparse layout of the subset
    automata (their series for the automata 10 x 50 task runs can visit, not for 2**22), and
    the same machine with its subset directly reinforced (the dense layout: every automaton's
    series, about 33 GB) does not; 24 variables do not fit in either."""
    monkeypatch.setattr(cost, "physical_bytes", lambda: 24_000_000_000)
    text = generated.state_variables(22)
    assert cost.sparse_layout(bind_text(text)) and not cost.sparse_layout(bind_text(_direct(text)))
    assert _memory_warnings(text) == []
    (dense,) = _memory_warnings(_direct(text))
    assert "most of it for the recorded series" in dense
    parts = dict(cost.estimate(bind_text(text)).parts)
    assert parts["the recorded series"] < 0.3e9
    (beyond,) = _memory_warnings(generated.state_variables(24))
    assert "more than this machine's 24.0 GB allow" in beyond


def test_check_warns_before_anyone_simulates(tmp_path: Path) -> None:
    """24 binary variables (about 23 GB): a warning, still a valid description (exit 0)."""
    path = tmp_path / "big.hgd"
    path.write_text(generated.state_variables(24))
    r = subprocess.run([sys.executable, "-m", "hgdl.cli.main", "check", str(path)],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert f"{path}:29:1: warning: simulating 10 runs x 50 iterations needs about " in r.stderr
    needs = cost.estimate(bind_text(generated.state_variables(24))).bytes
    assert 10 * 8 * 2**24 * 5 < needs < 32e9  # 10 runs' values of 2**24 automata and more
    assert f"needs about {cost.gigabytes(needs)} of memory" in r.stderr
    assert "16777216 full states" in r.stderr


def test_a_large_bound_is_estimated_by_the_head_of_its_uniforms() -> None:
    """``S -> e0 S | e0`` with bound 10000: the uniforms of 64 steps and positions (the rest are
    drawn when a derivation needs them), task arrays of the head's width (model.cost.task_width),
    the production reliabilities (5.3) of its one-event productions - as with bound 64."""
    large = dict(cost.estimate(bind_text(generated.recursive(10_000))).parts)
    head = dict(cost.estimate(bind_text(generated.recursive(cost.HEAD))).parts)
    runs = 10
    assert large["the uniforms of the longest task"] == 2.0 * cost.BLOCK * runs * 8 * (3 * 64)
    assert large["the task reliabilities of every production subset's automata"] == head[
        "the task reliabilities of every production subset's automata"]
    width = cost.task_width(10_000, cost.HEAD)
    assert width == 72
    buffered = large["the buffered learning arrays"] - head["the buffered learning arrays"]
    rows = cost.block_rows(int(runs * 8.0 * (3 * 2 * 2 + 2 + 2 * 1 * 2 + 1 + 2 * width + 6)))
    assert buffered == pytest.approx(3.0 * rows * runs * 8.0 * 2 * (width - cost.HEAD))


def test_the_task_reliabilities_are_counted_a_chunk_at_a_time() -> None:
    """The positions' estimates (5.3) of 2**16 subset automata are gathered in chunks of
    GATHER_BYTES (hgdl.runtime.hlsa), so they cost no more than those of 2**10."""
    name = "the task reliabilities of every production subset's automata"
    small = dict(cost.estimate(bind_text(generated.state_variables(4))).parts)[name]
    parts = [dict(cost.estimate(bind_text(generated.state_variables(n))).parts)[name]
             for n in (10, 16)]
    assert small < parts[0] == parts[1] == 1.5 * cost.GATHER_BYTES
