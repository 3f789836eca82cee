"""The recorded series computed in C (hgdl.runtime.kernel.statistics) against numpy's definition.

Every series of ``Series.statistics`` of a block of task runs, value by value and bit for bit
(signed zeros included), and its exact sums over runs as ``quantize_sum`` gives them: on every
table-driven example and scenario and on the machine of every learning setting of
tests/runtime/test_kernel.py; and the C's limits (a grammar it leaves to numpy).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.runtime import kernel
from hgdl.runtime.accumulation import quantize_sum
from hgdl.runtime.kernel import statistics
from hgdl.runtime.lockstep import Lockstep
from hgdl.runtime.program import compile_machine
from hgdl.runtime.series import Series
from tests.runtime.test_kernel import CASES, EXAMPLES, FEATURES, _renew

pytestmark = pytest.mark.xdist_group("kernel")

#: the machine of every learning setting without its directly reinforced subset (so that the
#: sparse layout applies to it: empty productions, productions of ten events, recursion)
INDIRECT = FEATURES.replace("    learning A { reinforcement direct }\n", "")
assert INDIRECT != FEATURES


def _blocks(program: object, runs: int, iterations: int, monkeypatch: pytest.MonkeyPatch,
            command: int | None = 0) -> tuple[Lockstep, dict[str, np.ndarray]]:
    """A kernel lockstep group and the raw arrays of ``iterations`` task runs, stacked."""
    lock = Lockstep(program, np.arange(runs), command)  # type: ignore[arg-type]
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    lock.kernel = kernel.attach(lock, 1)
    assert lock.kernel is not None
    snapshots = []
    for it in range(iterations):
        lock.step(it)
        snapshots.append(lock.snapshot())
    return lock, {k: np.stack([s[k] for s in snapshots]) for k in snapshots[0]}


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def _layouts(series: Series) -> tuple[bool, ...]:
    """The layouts of the subset automata to test: the sparse one wherever it applies (no
    production is direct, whatever the runs: the C leaves the productions' R, C, J out) and the
    dense one (every series)."""
    return (True, False) if not series.program.direct.any() else (False,)


def _block_series(series: Series, sparse: bool, make: Callable[[], statistics.BlockSeries]
                  ) -> statistics.BlockSeries:
    """The C series ``make`` gives for ``series`` in the layout ``sparse``."""
    own = series.sparse
    series.sparse = sparse
    try:
        return make()
    finally:
        series.sparse = own


def _compare(lock: Lockstep, raw: dict[str, np.ndarray], library: kernel.Library) -> int:
    """Assert C == numpy for every series of ``raw``, in each layout; the number of series
    compared in the dense one."""
    assert statistics.unsupported(lock.series) is None
    for sparse in _layouts(lock.series):
        block = _block_series(lock.series, sparse,
                              lambda: statistics.BlockSeries(library, lock.series, lock.n))
        expected = lock.series.statistics(raw, derived=not sparse)
        sums, values = block(raw, tuple(expected))
        assert list(sums) == list(expected)  # every series, in the same order
        for name, series in expected.items():
            assert values[name].shape == series.shape, name
            np.testing.assert_array_equal(_bits(values[name]), _bits(series), err_msg=name)
            np.testing.assert_array_equal(sums[name], quantize_sum(series, name, axis=1),
                                          err_msg=name)
    return len(expected)


@pytest.mark.parametrize(("name", "scenario"), CASES)
def test_every_series_of_every_table_driven_example(
    name: str, scenario: str | None, library: kernel.Library, monkeypatch: pytest.MonkeyPatch
) -> None:
    program = compile_machine(hgdl.load(EXAMPLES / name).model, scenario)
    lock, raw = _blocks(program, 9, 70, monkeypatch)
    assert _compare(lock, raw, library) >= 20


@pytest.mark.parametrize("text", [FEATURES, INDIRECT], ids=["direct", "indirect"])
def test_every_learning_setting(text: str, library: kernel.Library,
                                monkeypatch: pytest.MonkeyPatch) -> None:
    """The machine of every setting (ten-algorithm and ten-event sums, empty productions,
    recursion, direct reinforcement, two commands issued by Pr{c|x}, regret); without its
    direct subset, in the sparse layout too."""
    program = compile_machine(hgdl.loads(text).model, None)
    lock, raw = _blocks(program, 13, 45, monkeypatch, command=None)
    assert lock.series.regret_table is not None
    assert len(set(raw["command"].ravel().tolist())) == 2
    names = _compare(lock, raw, library)
    assert names >= 24  # with both occupancies and the true J
    # a block of one task run, and a single run
    _compare(lock, {k: v[:1] for k, v in raw.items()}, library)
    single = Lockstep(program, np.arange(1), None)
    _compare(single, {k: v[:, :1] for k, v in raw.items()}, library)


def test_consecutive_blocks(library: kernel.Library, monkeypatch: pytest.MonkeyPatch) -> None:
    """One BlockSeries over consecutive blocks (what changed is found against the previous
    block's last task run) gives numpy's series for each."""
    program = compile_machine(hgdl.loads(FEATURES).model, None)
    lock, raw = _blocks(program, 11, 50, monkeypatch, command=None)
    assert not lock.series.sparse  # direct reinforcement: every series in C
    block = statistics.BlockSeries(library, lock.series, lock.n)
    for start, stop in ((0, 17), (17, 18), (18, 19), (19, 50)):
        part = {k: v[start:stop] for k, v in raw.items()}
        expected = lock.series.statistics(part)
        sums, values = block(part, tuple(expected))
        for name, series in expected.items():
            np.testing.assert_array_equal(_bits(values[name]), _bits(series), err_msg=name)
            np.testing.assert_array_equal(sums[name], quantize_sum(series, name, axis=1),
                                          err_msg=name)


def _assert_own_totals(block: statistics.BlockSeries, snapshot: dict[str, np.ndarray]) -> None:
    """The sparse layout's totals over the runs of the subset automata's p and updates, as
    read from the C's K_TOTALS (``BlockSeries._totals_of``: its offsets), are the quantized
    sums of the task run's values (p at ``tp``, the updates at ``tu``)."""
    totals = block._totals_of
    assert set(totals) == {"production_probability", "subset_updates"}
    for name, key in (("production_probability", "tp"), ("subset_updates", "tu")):
        np.testing.assert_array_equal(totals[name], quantize_sum(snapshot[key], name, axis=0),
                                      err_msg=name)


def _row_by_row(lock: Lockstep, iterations: int, rows: int,
                renew: tuple[int, ...] = ()) -> int:
    """Simulate ``iterations`` task runs feeding the C series one task run at a time from the
    live arrays (only what the table kernel says it updated is recomputed), in blocks of
    ``rows``, and assert every block's sums and values are numpy's of its snapshots; the
    number of task runs the table kernel ran.  Before the task runs in ``renew`` the stages
    get new learning arrays (the series address them afresh)."""
    blocks = {}  # one C series per layout, fed the same live arrays
    for sparse in _layouts(lock.series):
        block = _block_series(lock.series, sparse, lambda: statistics.block_series(
            lock.kernel, lock.series, lock.n))  # type: ignore[arg-type, return-value]
        assert block is not None and block.kernel is lock.kernel
        blocks[sparse] = block
    ran = 0
    for first in range(0, iterations, rows):
        count = min(rows, iterations - first)
        for block in blocks.values():
            block.begin(rows, tuple(block.shapes))
        snapshots = []
        for row, it in enumerate(range(first, first + count)):
            if it in renew:
                _renew(lock)
            lock.step(it)
            ran += lock.kernel.touched is not None
            for block in blocks.values():
                block.row(row, lock.snapshot(copy=False))
            snapshots.append(lock.snapshot())
            if True in blocks:  # the subset automata's own totals, read where the C keeps them
                _assert_own_totals(blocks[True], snapshots[-1])
        raw = {k: np.stack([s[k] for s in snapshots]) for k in snapshots[0]}
        for sparse, block in blocks.items():
            sums, values = block.end(count)
            expected = lock.series.statistics(raw, derived=not sparse)
            assert list(sums) == list(expected)
            for name, series in expected.items():
                np.testing.assert_array_equal(_bits(values[name]), _bits(series),
                                              err_msg=name)
                np.testing.assert_array_equal(sums[name], quantize_sum(series, name, axis=1),
                                              err_msg=name)
    return ran


@pytest.mark.parametrize(("name", "scenario"), CASES)
def test_row_by_row_from_what_the_kernel_updated(
    name: str, scenario: str | None, library: kernel.Library, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The series of a simulation, task run by task run on the live arrays, recomputing only
    the automata the table kernel updated: numpy's bits, block after block."""
    program = compile_machine(hgdl.load(EXAMPLES / name).model, scenario)
    lock = Lockstep(program, np.arange(7))
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    lock.kernel = kernel.attach(lock, 1)
    assert lock.kernel is not None
    assert _row_by_row(lock, 60, 17) == 60


@pytest.mark.parametrize("text", [FEATURES, INDIRECT], ids=["direct", "indirect"])
def test_row_by_row_every_setting_and_task_runs_left_to_numpy(
        text: str, library: kernel.Library, monkeypatch: pytest.MonkeyPatch) -> None:
    """The machine of every learning setting; and a recursive grammar whose derivations often go
    past the uniforms' head (the numpy path runs those task runs: every automaton is recomputed
    after them)."""
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    program = compile_machine(hgdl.loads(text).model, None)
    lock = Lockstep(program, np.arange(9), None)
    lock.kernel = kernel.attach(lock, 1)
    assert lock.kernel is not None
    assert _row_by_row(lock, 50, 13) == 50
    # new learning arrays within a block and at a block's first task run
    lock = Lockstep(program, np.arange(9), None)
    lock.kernel = kernel.attach(lock, 1)
    assert lock.kernel is not None
    assert _row_by_row(lock, 30, 13, renew=(5, 6, 13, 20)) == 30
    program = compile_machine(hgdl.loads(_recursive(10000, 0.97)).model, None)
    lock = Lockstep(program, np.arange(9))
    lock.kernel = kernel.attach(lock, 1)
    assert lock.kernel is not None
    ran = _row_by_row(lock, 40, 13)
    assert 0 < ran < 40


def _recursive(bound: int, stay: float) -> str:
    """``S -> e0 S [stay] | e0`` with ``bound``."""
    return "\n".join((
        "machine recursive", "event e0 {", "    algorithm a0 { cost 0.1  reliability 0.55 }",
        "    algorithm a1 { cost 0.15  reliability 0.95 }", "}", "command c {",
        f"    S -> e0 S  [{stay}]", f"    S -> e0    [{round(1 - stay, 10)}]", f"    bound {bound}",
        "}", ""))


#: ``S -> c`` executes c but leaves B's subset automaton, whose productions read c, alone
_READ_NOT_UPDATED = "\n".join((
    "machine reads", "event a {", "    algorithm a0 { cost 0.1  reliability 0.6 }",
    "    algorithm a1 { cost 0.2  reliability 0.9 }", "}", "event c {",
    "    algorithm c0 { cost 0.05  reliability 0.7 }",
    "    algorithm c1 { cost 0.1  reliability 0.8 }", "}", "event d {",
    "    algorithm d0 { cost 0.3  reliability 0.5 }", "}", "command main {", "    S -> a B",
    "    S -> c", "    B -> c", "    B -> d", "}", ""))


def test_a_subset_automaton_left_alone_whose_events_changed(
        library: kernel.Library, monkeypatch: pytest.MonkeyPatch) -> None:
    """A task run that updates an event automaton a production of B reads (``S -> c``) but not
    B's subset automaton: the C moves that production's R, C and J and leaves B's p and updates
    as they were; numpy's bits, task run by task run."""
    program = compile_machine(hgdl.loads(_READ_NOT_UPDATED).model, None)
    _, raw = _blocks(program, 7, 40, monkeypatch)
    c = program.machine.events.index(next(e for e in program.machine.events if e.name == "c"))
    alone = (raw["tasks"][..., 0] == c) & (raw["tasks"][..., 1:] < 0).all(axis=-1)
    assert alone[1:].any()  # after the first task run, which recomputes every automaton
    lock = Lockstep(program, np.arange(7))
    lock.kernel = kernel.attach(lock, 1)
    assert lock.kernel is not None
    assert _row_by_row(lock, 40, 11) == 40


def test_values_whose_logarithm_is_not_read(
        library: kernel.Library, monkeypatch: pytest.MonkeyPatch) -> None:
    """An algorithm that always succeeds (R = 1, so 1 - R = 0) and an event with fewer
    algorithms than the widest (p = 0 at the padding): the C passes 1 for numpy's logarithm of
    a value that is not > 0 (plogp is 0 there); numpy's bits, and no floating-point warning."""
    text = _READ_NOT_UPDATED.replace("reliability 0.8", "reliability 1")
    program = compile_machine(hgdl.loads(text).model, None)
    _, raw = _blocks(program, 7, 40, monkeypatch)
    assert (raw["br"] == 1.0).any() and (raw["bp"] == 0.0).any()
    lock = Lockstep(program, np.arange(7))
    lock.kernel = kernel.attach(lock, 1)
    assert lock.kernel is not None
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        assert _row_by_row(lock, 40, 11) == 40


@pytest.mark.parametrize(("bound", "stay"), [(10000, 0.5), (300, 0.9), (9, 0.99), (16, 0.7)])
def test_a_recursive_grammar_stopped_where_it_settles(
        library: kernel.Library, monkeypatch: pytest.MonkeyPatch, bound: int, stay: float) -> None:
    """``S -> e0 S | e0`` with a long bound: the C stops each run's derivation terms where the
    rest can no longer change a bit (entropy._Settled's bound, checked every 8 steps), numpy
    where every run has; the series are the same bits (short bounds: the loop runs out)."""
    program = compile_machine(hgdl.loads(_recursive(bound, stay)).model, None)
    lock, raw = _blocks(program, 5, 12, monkeypatch)
    assert _compare(lock, raw, library) >= 20


def test_every_direct_subset(library: kernel.Library, monkeypatch: pytest.MonkeyPatch) -> None:
    direct = "".join(f"    learning {s} {{ reinforcement direct }}\n" for s in "SAR")
    text = FEATURES.replace("    learning A { reinforcement direct }\n", direct).replace(
        "    T2 -> gate wide\n", "    T2 -> gate wide\n    learning T { reinforcement direct }\n"
        "    learning T2 { reinforcement direct }\n")
    program = compile_machine(hgdl.loads(text).model, None)
    assert program.direct.all()
    lock, raw = _blocks(program, 6, 30, monkeypatch)
    _compare(lock, raw, library)


def test_a_grammar_whose_sums_are_left_to_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """Three productions leading to one nonterminal: the order of flow @ moves is the
    linear-algebra library's, so numpy's series run (and a simulation still uses the kernel)."""
    text = FEATURES.replace("    A -> one\n", "    A -> one\n    A -> one R\n    A -> tail R\n")
    program = compile_machine(hgdl.loads(text).model, None)
    assert kernel.unsupported(program) is None
    lock = Lockstep(program, np.arange(3))
    assert "productions lead to one nonterminal" in str(statistics.unsupported(lock.series))
    monkeypatch.setenv(kernel.ENVIRONMENT, "1")
    assert statistics.block_series(kernel.attach(lock, 1), lock.series, 3) is None


def counted_rows(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """From now on, how many task runs the C series are fed (``BlockSeries.row`` calls), as
    the one item of the list returned."""
    calls = [0]
    row = statistics.BlockSeries.row

    def counted(self: statistics.BlockSeries, *args: object) -> None:
        calls[0] += 1
        row(self, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(statistics.BlockSeries, "row", counted)
    return calls


def test_simulations_use_the_c_series(monkeypatch: pytest.MonkeyPatch,
                                      tmp_path: Path) -> None:
    """A kernel simulation computes its series in C task run by task run, and the numpy path
    does not."""
    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(kernel, "_LOADED", {})
    calls = counted_rows(monkeypatch)
    machine = hgdl.load(EXAMPLES / "inspection.hgd")
    for use, expected in (("1", True), ("0", False)):
        calls[0] = 0
        monkeypatch.setenv(kernel.ENVIRONMENT, use)
        machine.simulate(runs=4, iterations=150)
        assert (calls[0] > 0) is expected, use


@pytest.mark.parametrize("use", ["1", "0"])
def test_the_spread_reduced_block_by_block(use: str, monkeypatch: pytest.MonkeyPatch,
                                           tmp_path: Path) -> None:
    """One group holding every run reduces the gathered series as they come (Partial.reduced):
    the same spread and sample functions as reducing every run's values at the end, also for a
    simulation stopped between blocks."""
    from hgdl.runtime import spread

    monkeypatch.setenv("HGDL_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(kernel, "_LOADED", {})
    monkeypatch.setenv(kernel.ENVIRONMENT, use)
    program = compile_machine(hgdl.loads(FEATURES).model, None)
    done = [0]

    def stop() -> bool:
        done[0] += 1
        return done[0] > 100  # 100 of 150 task runs: within the second block

    ids = np.arange(7)
    whole = Lockstep(program, ids, None, gather=spread.SPREAD_SERIES, whole=3).run(150, stop=stop)
    done[0] = 0
    every = Lockstep(program, ids, None, gather=spread.SPREAD_SERIES).run(150, stop=stop)
    assert whole.iterations == every.iterations == 100 and whole.reduced is not None
    spreads, kept = whole.reduced
    expected_spreads, expected_kept = spread.reduce(every.per_run, 3)
    assert list(spreads) == list(expected_spreads) and list(kept) == list(expected_kept)
    for name, figure in expected_spreads.items():
        np.testing.assert_array_equal(_bits(spreads[name].std), _bits(figure.std), name)
        np.testing.assert_array_equal(_bits(spreads[name].quantiles), _bits(figure.quantiles),
                                      name)
        np.testing.assert_array_equal(_bits(kept[name]), _bits(expected_kept[name]), name)
    assert not whole.per_run  # no run's values kept beyond the samples



@pytest.mark.parametrize("name", ["production_reliability", "production_cost",
                                  "production_cost_function"])
@pytest.mark.parametrize("asked", [0, 1])  # the sums, the per-run values
def test_the_sparse_series_refuses_r_c_j(name: str, asked: int, library: kernel.Library,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the productions' R, C, J (the sparse layout: one value per run is kept of them)
    the C returns NOT_DERIVED when their sums or values are asked for, rather than read past
    its buffers; the series raise."""
    program = compile_machine(hgdl.loads(INDIRECT).model, None)
    lock, raw = _blocks(program, 5, 6, monkeypatch, command=None)
    block = _block_series(lock.series, True,
                          lambda: statistics.BlockSeries(library, lock.series, lock.n))
    assert name not in block.shapes  # not asked for by the layout itself
    at, kt = program.top.mask.shape
    room = np.zeros((len(raw["bp"]), lock.n, at, kt))  # where they would be written
    addresses = block._addresses

    def asking(arrays: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
        found = addresses(arrays)
        found[asked][statistics.STATISTICS[name.upper()]] = room.ctypes.data
        return found

    monkeypatch.setattr(block, "_addresses", asking)
    with pytest.raises(RuntimeError, match="R, C and J were asked"):
        block(raw, ())
    monkeypatch.setattr(block, "_addresses", addresses)
    block(raw, ())  # asked for nothing it does not compute: the series
