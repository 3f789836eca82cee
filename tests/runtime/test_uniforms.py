"""The layout of a task run's uniforms (hgdl.runtime.uniforms): a head of fixed positions, and the
overflow stream for derivations longer than the head.

Every example and scenario lies within the head (so its uniforms sit where they always did, and
tests/regression keeps their results bit for bit); a recursive grammar with a large bound keeps
rows of the head's width, and the derivations that do go past the head are reproducible: the same
whatever the batching, ``--jobs`` or the kernel, and a shorter simulation is a prefix of a
longer one.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.runtime import kernel
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.program import compile_machine
from hgdl.runtime.uniforms import HEAD, Layout, Overflow, task_width

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
EXAMPLES = sorted((ROOT / "examples").glob("*.hgd"))

#: tasks of about 1 / (1 - stay) events at first: with ``stay`` 0.985 many derivations pass the
#: head of 64 steps (P(steps > 64) = 0.985^64 = 0.38 per task run), all within the bound
LONG = """
machine long
simulation {{ runs 5  iterations 40  seed 3 }}
{learning}
event e0 {{
    algorithm a0 {{ cost 0.1  reliability 0.97 }}
    algorithm a1 {{ cost 0.2  reliability 0.99 }}
}}
event e1 {{
    on failure abort
    algorithm b0 {{ cost 0.1  reliability 0.9 }}
    algorithm b1 {{ cost 0.05  reliability 0.8 }}
}}
command c {{
    S -> e0 S  [{stay}]
    S -> e1 e0 S  [0.01]
    S -> e0    [{stop}]
    bound {bound}
}}
"""


def chain(links: int = HEAD + 6, learning: str = "") -> str:
    """Every derivation is ``links`` steps of a choice between e0 and e1: all past the head."""
    out = ["machine chain", "simulation { runs 4  iterations 24  seed 5 }", learning,
           "event e0 { algorithm a0 { cost 0.1  reliability 0.9 }",
           "           algorithm a1 { cost 0.2  reliability 0.95 } }",
           "event e1 { algorithm b0 { cost 0.1  reliability 0.8 } }", "command c {"]
    for i in range(links - 1):
        out += [f"    N{i} -> e0 N{i + 1}", f"    N{i} -> e1 N{i + 1}"]
    out += [f"    N{links - 1} -> e0", f"    N{links - 1} -> e1", "}"]
    return "\n".join(out) + "\n"


SCHEMES = {"thesis": "", "thompson": "learning { scheme thompson }",
           "ucb1": "learning { scheme ucb1 }"}


def _long(stay: float = 0.985, bound: int = 400, learning: str = "") -> hgdl.Machine:
    return hgdl.loads(LONG.format(stay=stay, stop=round(0.99 - stay, 6), bound=bound,
                                  learning=learning))


def _cases() -> list[tuple[Path, str | None]]:
    out: list[tuple[Path, str | None]] = []
    for path in EXAMPLES:
        model = hgdl.load(path).model
        out += [(path, None)] + [(path, s.name) for s in model.scenarios]
    return out


@pytest.mark.parametrize(("path", "scenario"), _cases(), ids=lambda c: getattr(c, "name", c))
def test_every_example_and_scenario_lies_within_the_head(path: Path, scenario: str | None) -> None:
    """No example reaches the head: its layout is the one of all its steps and positions."""
    m = hgdl.load(path, scenario=scenario).model
    assert m.max_derivation_steps <= HEAD and m.max_task_length <= HEAD
    production = compile_machine(m, scenario).production_events.shape[1]
    lay = Layout.of(m.max_derivation_steps, m.max_task_length, 1, production=production)
    assert not lay.overflows
    assert (lay.derivation, lay.positions) == (m.max_derivation_steps, m.max_task_length)


def test_a_layout_within_the_head_is_the_layout_of_every_step() -> None:
    # (steps, events, top, bottom, longest production): within 64 steps, every position too
    for steps, length, top, bottom, production in (
            (1, 1, 1, 1, 1), (3, 4, 2, 0, 2), (HEAD, HEAD, 1, 1, 1), (1, 1000, 1, 1, 1000),
            (HEAD, 3 * HEAD, 1, 1, 3)):
        whole = Layout(steps, length, 2, top, bottom, 1)
        head = Layout.of(steps, length, 2, top, bottom, 1, production)
        assert head == whole and not head.overflows
        assert head.size == steps * top + length * (bottom + 1) + 3
    big = Layout.of(10_000, 10_000, 1)
    assert (big.derivation, big.positions, big.steps, big.length) == (HEAD, HEAD, 10_000, 10_000)
    assert big.overflows and big.size == 3 * HEAD + 1
    # a recursion of two-event productions: the positions 64 steps can derive
    pairs = Layout.of(10_000, 20_000, 0, production=2)
    assert (pairs.derivation, pairs.positions) == (HEAD, 2 * HEAD) and pairs.overflows


def test_a_long_production_is_not_past_the_head() -> None:
    """100 events in one production (one step): all its positions are in the row."""
    import generated

    lock = Lockstep(hgdl.loads(generated.wide(100, 3)).program, np.arange(2))
    assert (lock.layout.derivation, lock.layout.positions) == (1, 100)
    assert not lock.layout.overflows and lock.width == 100


def test_a_large_bound_keeps_the_rows_of_the_head() -> None:
    machine = _long(stay=0.5, bound=10_000)
    lock = Lockstep(machine.program, np.arange(4))
    assert lock.layout.size == HEAD + 2 * (2 * HEAD)  # 64 steps of at most 2 events
    assert lock.uniforms(0).shape == (4, 5 * HEAD)
    for it in range(30):
        lock.step(it)
    # tasks of about 2 events never reach the head: no overflow stream was opened
    assert lock.overflow._generators == {}


def _lengths(lock: Lockstep, iterations: int) -> list[np.ndarray]:
    out = []
    for it in range(iterations):
        tasks, _ = lock.step(it)
        out.append((tasks >= 0).sum(axis=1))
    return out


def test_long_derivations_draw_past_the_head_whatever_the_batch() -> None:
    """A run's tasks and learning do not depend on the runs beside it, past the head too."""
    program = compile_machine(_long().model, None)
    together = Lockstep(program, np.arange(4))
    alone = Lockstep(program, np.array([2]))
    longest = 0
    for it in range(40):
        tasks, _ = together.step(it)
        own, _ = alone.step(it)
        np.testing.assert_array_equal(tasks[2], own[0])
        np.testing.assert_array_equal(together.last_algorithms[2], alone.last_algorithms[0])
        longest = max(longest, int((tasks >= 0).sum(axis=1).max()))
    assert longest > HEAD  # the overflow streams were used
    assert set(together.overflow._generators) <= {0, 1, 2, 3}
    for stage in ("bottom", "top"):
        for key, value in getattr(together.hlsa, stage).state.items():
            np.testing.assert_array_equal(value[2], getattr(alone.hlsa, stage).state[key][0])


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_past_the_head_jobs_and_prefix_give_the_same_bits(
    scheme: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Schemes drawing 1, several and no uniforms per choice (thesis, Thompson, UCB1)."""
    monkeypatch.setenv(kernel.ENVIRONMENT, "0")
    machine = hgdl.loads(chain(learning=SCHEMES[scheme]))
    assert machine.model.max_derivation_steps > HEAD and machine.model.max_task_length > HEAD
    drawn = [0]
    draw = Overflow.draw

    def counted(self: Overflow, rows: np.ndarray, count: int) -> np.ndarray:
        drawn[0] += len(rows) * count
        return draw(self, rows, count)

    monkeypatch.setattr(Overflow, "draw", counted)
    one = machine.simulate(runs=4, iterations=24)
    # every task run of every run: the steps and the positions past the head
    top = Lockstep(machine.program, np.arange(1)).layout.top
    assert drawn[0] >= 4 * 24 * (6 * top + 6 * 1)
    two = machine.simulate(runs=4, iterations=24, jobs=2)
    prefix = machine.simulate(runs=4, iterations=12)
    for key, series in one.means.items():
        np.testing.assert_array_equal(two.means[key], series, err_msg=key)
        np.testing.assert_array_equal(prefix.means[key], series[:12], err_msg=key)


def test_the_kernel_hands_task_runs_past_the_head_to_numpy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The kernel runs the task runs within the head and returns the others untouched."""
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(kernel, "_LOADED", {})
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    if kernel.load(build=True) is None:
        pytest.skip("no C compiler")
    program = compile_machine(_long().model, None)
    numpy_lock, kernel_lock = Lockstep(program, np.arange(3)), Lockstep(program, np.arange(3))
    kernel_lock.kernel = kernel.attach(kernel_lock, 1)
    assert kernel_lock.kernel is not None
    ran = {True: 0, False: 0}
    task_run = kernel_lock.kernel.task_run

    def counted(*args: np.ndarray) -> object:
        done = task_run(*args)
        ran[done is not None] += 1
        return done

    kernel_lock.kernel.task_run = counted  # type: ignore[method-assign]
    for it in range(40):
        a, met_a = numpy_lock.step(it)
        b, met_b = kernel_lock.step(it)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(met_a, met_b)
        np.testing.assert_array_equal(numpy_lock.last_algorithms, kernel_lock.last_algorithms)
    assert ran[True] > 0 and ran[False] > 0, ran
    for stage in ("bottom", "top"):
        for key, value in getattr(numpy_lock.hlsa, stage).state.items():
            np.testing.assert_array_equal(getattr(kernel_lock.hlsa, stage).state[key], value)
    np.testing.assert_array_equal(numpy_lock.executor.executions,
                                  kernel_lock.executor.executions)


def _same_partial(a: object, b: object) -> None:
    for name in ("sums", "final"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.keys() == y.keys(), name
        for key in x:
            np.testing.assert_array_equal(x[key], y[key], err_msg=f"{name} {key}")
    assert a.tasks.keys() == b.tasks.keys()  # type: ignore[attr-defined]
    for key, counts in a.tasks.items():  # type: ignore[attr-defined]
        np.testing.assert_array_equal(counts, b.tasks[key])  # type: ignore[attr-defined]
    np.testing.assert_array_equal(a.success, b.success)  # type: ignore[attr-defined]


def test_task_width_keeps_numpys_sums_of_the_whole_length() -> None:
    """A row zero past its first ``needed`` terms sums to the same bits over task_width."""
    rng = np.random.default_rng(1)
    for length in (7, 64, 100, 129, 200, 800, 10_000, 65_537):
        for needed in (1, 8, 64, 65, 100, 129, 513, 5000):
            if needed > length:
                continue
            width = task_width(length, needed)
            assert needed <= width <= length and task_width(length, width) == width
            x = np.zeros((3, 4, length))
            x[..., :needed] = rng.random((3, 4, needed)) * 10.0 ** rng.integers(-3, 4, (3, 4, 1))
            assert np.array_equal(np.sum(x[..., :width], axis=-1), np.sum(x, axis=-1))
            ones = np.where(x > 0, 1.0 - x * 1e-5, 1.0)  # factors of a reliability product
            assert np.array_equal(np.prod(ones[..., :width], axis=-1), np.prod(ones, axis=-1))


@pytest.mark.parametrize("use", ["0", "1"])
def test_task_arrays_follow_the_tasks_that_occur(
    use: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Task arrays as wide as the tasks so far give the statistics of the bound's width."""
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(kernel, "_LOADED", {})
    monkeypatch.setenv(kernel.ENVIRONMENT, use)
    if use == "1" and kernel.load(build=True) is None:
        pytest.skip("no C compiler")
    program = compile_machine(_long(bound=2000).model, None)
    length = program.machine.max_task_length  # 3999: 1999 steps of 2 events, then one
    following = Lockstep(program, np.arange(4))
    first = task_width(length, following.layout.positions)  # the 128 positions of 64 steps
    assert following.layout.positions == 2 * HEAD and following.width == first < length
    whole = Lockstep(program, np.arange(4))
    whole.width = length
    a, b = following.run(30), whole.run(30)
    assert first < following.width < length and whole.width == length
    _same_partial(a, b)
