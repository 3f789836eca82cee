"""The sparse layout of the subset automata (hgdl.runtime.subset_series, subset_means) against
the dense layout, bit for bit.

The reference is the same simulation with the dense layout forced (``series.sparse`` False:
every subset automaton's p, R, C, J and updates summed at every task run, as before the sparse
layout): every mean series, final value, the summary, the JSON and the CSV must be the same
bytes, on both kernel paths, in one group and in two, in blocks of one task run and of many.
The machine's variables change by Markov chains and are observed, so that some subset automata
are visited, at different task runs in different runs, and most are not.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import hgdl
from hgdl.model import cost
from hgdl.runtime import accumulation, kernel
from hgdl.runtime import series as series_module
from hgdl.runtime.results import Results
from hgdl.runtime.subset_means import CompressedFinal, FinalEstimates, SubsetMeans
from hgdl.runtime.subset_series import (
    DERIVED,
    OWN,
    Compressed,
    Compressor,
    SubsetSums,
    merge,
    sparse,
)
from tests.runtime.test_kernel import EXAMPLES
from tests.runtime.test_kernel_series import INDIRECT, counted_rows

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

import generated  # noqa: E402

CHAINS = """machine chains
environment {
    v0 in {x, y} = x
    v1 in {x, y} = x
    v2 in {x, y} = x
    v3 in {x, y} = x
    v4 in {x, y} = x
    v5 in {x, y} = x
    chain v0 { x: [0.7, 0.3], y: [0.4, 0.6] }
    chain v1 { x: [0.9, 0.1], y: [0.2, 0.8] }
    chain v2 { x: [0.8, 0.2], y: [0.5, 0.5] }
    observed yes
}
simulation { runs 7  iterations 30  seed 3 }
event e0 {
    sees v0
    algorithm a0 { cost 0.1  reliability { x: 0.55, y: 0.75 } }
    algorithm a1 { cost 0.15  reliability { x: 0.95, y: 0.35 } }
}
event e1 {
    sees v1, v3
    algorithm a0 { cost 0.1  reliability 0.6 }
    algorithm a1 { cost 0.15  reliability 0.8 }
    algorithm a2 { cost 0.2  reliability 0.9 }
}
event e2 {
    sees v2, v4
    algorithm a0 { cost 0.1  reliability 0.7 }
    algorithm a1 { cost 0.15  reliability 0.9 }
}
event e3 {
    sees v5
    algorithm a0 { cost 0.1  reliability 0.5 }
    algorithm a1 { cost 0.12  reliability 0.85 }
}
command c {
    S -> e0 A  [0.5]
    S -> e1 A  [0.5]
    A -> e2 e3
    A -> e3
    A -> e1 e2 e0
}
"""


def _simulate(monkeypatch: pytest.MonkeyPatch, use: str, sparse: bool, jobs: int,
              block_bytes: int | None) -> Results:
    with monkeypatch.context() as m:
        m.setenv(kernel.ENVIRONMENT, use)
        if sparse:  # the sparse layout though the machine is small (model.cost.sparse_pays)
            m.setattr(cost, "sparse_pays", lambda *counts: True)
        else:
            m.setattr(series_module, "sparse", lambda *counts: False)
        if block_bytes is not None:  # blocks of one task run
            m.setattr(accumulation, "BLOCK_BYTES", block_bytes)
        return hgdl.loads(CHAINS).simulate(jobs=jobs, samples=2)


def _bits(a: object) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64)).view(np.int64)


def _texts(results: Results, folder: Path) -> list[str]:
    """The summary, the JSON (but its elapsed time), ``to_dict`` and the CSV files' text."""
    folder.mkdir()
    document = results.to_dict()
    document.pop("elapsed_seconds")
    results.to_json(folder / "r.json")
    json = [line for line in (folder / "r.json").read_text().splitlines()
            if "elapsed_seconds" not in line]
    csv = [p.read_text() for p in sorted(results.to_csv(folder / "csv"))]
    return [results.summary().split("\n", 1)[1], "\n".join(json), repr(document), *csv]


@pytest.mark.parametrize("block_bytes", [None, 1])
@pytest.mark.parametrize("jobs", [1, 2])
@pytest.mark.parametrize("use", ["1", "0"])
def test_the_sparse_layout_gives_the_dense_layouts_bits(
        use: str, jobs: int, block_bytes: int | None, monkeypatch: pytest.MonkeyPatch,
        tmp_path: Path) -> None:
    program = hgdl.loads(CHAINS).program
    assert kernel.unsupported(program) is None and not program.direct.any()
    rows = counted_rows(monkeypatch)
    listed: list[bool] = []  # each task run given to a compressor: its automata listed?
    given = Compressor.given

    def spy(self: Compressor, totals: np.ndarray, automata: np.ndarray | None) -> None:
        listed.append(automata is not None)
        given(self, totals, automata)

    monkeypatch.setattr(Compressor, "given", spy)
    dense = _simulate(monkeypatch, use, False, jobs, block_bytes)
    sparse = _simulate(monkeypatch, use, True, jobs, block_bytes)
    assert (rows[0] > 0) is (use == "1")  # the C series ran on the kernel path
    if use == "1" and jobs == 1:  # (a worker's compressors are not spied on)
        # the kernel's task runs give the automata it updated, not every automaton
        assert sum(listed) > len(listed) // 2, (sum(listed), len(listed))
    visited = dense.visited("top")
    assert 5 <= visited.sum() <= len(visited) - 40  # many automata visited, many not
    for name in ("production_probability", "production_reliability", "production_cost",
                 "production_cost_function", "subset_updates"):
        assert isinstance(sparse.means[name], SubsetMeans), name
        assert isinstance(dense.means[name], np.ndarray), name
    assert list(sparse.means) == list(dense.means)
    for name, values in dense.means.items():
        np.testing.assert_array_equal(_bits(sparse.means[name]), _bits(values), err_msg=name)
    # the final values: the subset automata's own ones held for the visited automata, their
    # R, C, J made when read (each automaton alone, then all), in the dense layout's order
    assert list(sparse.final) == list(dense.final)
    for name in OWN:
        assert isinstance(sparse.final[name], CompressedFinal), name
        assert set(sparse.final[name].automata) <= set(np.flatnonzero(visited)), name
    for name in DERIVED:
        assert isinstance(sparse.final[name], FinalEstimates), name
        for a in (0, int(np.flatnonzero(visited)[-1]), len(visited) - 1):
            np.testing.assert_array_equal(_bits(sparse.final[name][:, a]),
                                          _bits(dense.final[name][:, a]), err_msg=name)
    np.testing.assert_array_equal(sparse.final["subset_updates"].max(axis=0),
                                  dense.final["subset_updates"].max(axis=0))
    for name, values in dense.final.items():
        np.testing.assert_array_equal(_bits(sparse.final[name]), _bits(values), err_msg=name)
    assert _texts(sparse, tmp_path / "sparse") == _texts(dense, tmp_path / "dense")


def test_compressed_final_keeps_every_bit_of_every_run() -> None:
    """The final own values held as one row per automaton and the rows of the automata some
    run differs in: a -0.0 against 0.0 or a NaN differs (bits, not values, compared); read
    whole, by automata, as the maximum over runs, and groups joined (their baselines differing
    in some automata) as the arrays concatenated."""
    rng = np.random.default_rng(5)
    whole = np.repeat(rng.random((1, 40, 3)), 4, axis=0)
    whole[2, 7, 1] = 0.25
    whole[:, 11, 0] = 0.0
    whole[3, 11, 0] = -0.0
    whole[1, 30, 2] = np.nan
    held = CompressedFinal.of(whole)
    assert held.automata.tolist() == [7, 11, 30] and held.shape == whole.shape
    np.testing.assert_array_equal(_bits(held), _bits(whole))
    whole[0, 0, 0] = 9.0  # a copy: the live arrays change after
    assert held[0, 0, 0] != 9.0
    whole[0, 0, 0] = held[0, 0, 0]
    for key in ((slice(None), 11), (slice(None), np.array([30, 2, 7])), (2, slice(5, 12), 1)):
        np.testing.assert_array_equal(_bits(CompressedFinal.of(whole)[key]), _bits(whole[key]))
    np.testing.assert_array_equal(_bits(CompressedFinal.of(whole).max(axis=0)),
                                  _bits(whole.max(axis=0)))
    other = np.repeat(rng.random((1, 40, 3)), 3, axis=0)
    other[:, :20] = whole[:1, :20]  # the same baseline in the first half
    other[1, 3, 2] = 0.5
    joined = CompressedFinal.joined([CompressedFinal.of(whole), CompressedFinal.of(other)])
    assert set(joined.automata.tolist()) == {3, 7, 11, 30} | set(range(20, 40))
    np.testing.assert_array_equal(_bits(joined), _bits(np.concatenate([whole, other])))
    updates = np.zeros((3, 9))
    updates[1, 4] = 2.0
    np.testing.assert_array_equal(CompressedFinal.of(updates).max(axis=0), updates.max(axis=0))


@pytest.mark.parametrize("use", ["1", "0"])
def test_every_learning_setting_in_the_sparse_layout(
        use: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The machine of every learning setting but direct reinforcement (empty productions, whose
    R is the empty reliability; a production of ten events, whose R and C the derivation sums
    pairwise; recursion; two commands; forgetting; regret): the sparse layout's bits are the
    dense layout's, in one group and in two."""
    machine = hgdl.loads(INDIRECT)
    program = machine.program
    assert not program.direct.any() and kernel.unsupported(program) is None
    assert (program.production_events >= 0).sum(axis=1).max() >= 10
    assert any(not p.events for p in machine.model.productions)
    for jobs in (1, 2):
        with monkeypatch.context() as m:
            m.setenv(kernel.ENVIRONMENT, use)
            m.setattr(series_module, "sparse", lambda *counts: False)
            dense = machine.simulate(jobs=jobs, iterations=25, samples=2)
        with monkeypatch.context() as m:
            m.setenv(kernel.ENVIRONMENT, use)
            m.setattr(cost, "sparse_pays", lambda *counts: True)
            sparse = machine.simulate(jobs=jobs, iterations=25, samples=2)
        assert isinstance(sparse.means["production_cost"], SubsetMeans)
        assert list(sparse.means) == list(dense.means)
        for name, values in dense.means.items():
            np.testing.assert_array_equal(_bits(sparse.means[name]), _bits(values),
                                          err_msg=name)
        assert _texts(sparse, tmp_path / f"s{jobs}") == _texts(dense, tmp_path / f"d{jobs}")


def test_the_means_made_for_the_automata_read(monkeypatch: pytest.MonkeyPatch) -> None:
    """Indexed with the automata second (an automaton, a slice, arrays of automata and slots,
    in any order and repeated), a mean series makes only those, with the bits of the whole."""
    monkeypatch.setenv(kernel.ENVIRONMENT, "0")
    monkeypatch.setattr(cost, "sparse_pays", lambda *counts: True)
    results = hgdl.loads(CHAINS).simulate()
    automata = np.array([40, 3, 3, 71, 0])
    slots = np.array([1, 0, 2, 1, 0])
    for name in ("production_reliability", "production_cost_function", "production_probability",
                 "subset_updates"):
        lazy = SubsetMeans(results.program, results.means[name].sums, name, results.runs)
        whole = np.asarray(results.means[name])
        keys: list[tuple[object, ...]] = [(slice(None), 5), (slice(None), slice(10, 20)),
                                          (-1,), (slice(2, 9), automata)]
        if whole.ndim == 3:
            keys += [(slice(None), 7, 2), (slice(None), automata, slots),
                     (slice(None), np.int64(9), slice(None))]
        for key in keys:
            fresh = SubsetMeans(results.program, lazy.sums, name, results.runs)
            np.testing.assert_array_equal(_bits(fresh[key]), _bits(whole[key]),
                                          err_msg=f"{name} {key}")
        assert lazy.shape == whole.shape and len(lazy) == len(whole)


def test_the_means_behave_as_the_dense_layouts_arrays(monkeypatch: pytest.MonkeyPatch) -> None:
    """The ndarray attributes and methods a user calls on ``results.means`` give, in the sparse
    layout, the dense layout's values bit for bit."""
    dense = _simulate(monkeypatch, "0", False, 1, None)
    sparse = _simulate(monkeypatch, "0", True, 1, None)
    calls = {
        "max": lambda a: a.max(), "sum": lambda a: a.sum(axis=0), "copy": lambda a: a.copy(),
        "astype": lambda a: a.astype(np.float32), "T": lambda a: a.T,
        "mean": lambda a: a.mean(axis=(0, 1)), "index": lambda a: a[3, 5:9],
        "tolist": lambda a: np.array(a.tolist()), "iter": lambda a: np.array(list(a)),
        "ufunc": lambda a: np.maximum(a, 0.5) + a, "compare": lambda a: a > 0.5,
    }
    for name in ("production_probability", "production_cost_function", "subset_updates"):
        lazy, array = sparse.means[name], dense.means[name]
        assert isinstance(lazy, SubsetMeans)
        assert (lazy.size, lazy.shape, lazy.dtype, lazy.ndim, len(lazy)) == (
            array.size, array.shape, array.dtype, array.ndim, len(array))
        for call, f in calls.items():
            got, want = np.asarray(f(lazy)), np.asarray(f(array))
            assert got.dtype == want.dtype and got.shape == want.shape, (name, call)
            assert got.tobytes() == want.tobytes(), (name, call)
    with pytest.raises(AttributeError, match="no attribute 'frobnicate'"):
        sparse.means["production_probability"].frobnicate  # noqa: B018


def test_np_array_of_the_means_is_a_copy(monkeypatch: pytest.MonkeyPatch) -> None:
    """numpy's copy protocol: ``np.array`` (copy True) and ``.copy()`` are new arrays, changing
    them leaves the results alone; ``np.asarray`` is the means themselves, as for an ndarray;
    ``copy=False`` with a conversion is numpy's error."""
    results = _simulate(monkeypatch, "0", True, 1, None)
    means = results.means["production_reliability"]
    before = np.array(means)
    for copied in (np.array(means), np.array(means, dtype=np.float64), means.copy()):
        copied[:] = -1
        np.testing.assert_array_equal(np.asarray(means), before)
    assert np.asarray(means) is np.asarray(means)
    assert np.array(means, copy=False) is np.asarray(means)
    assert np.asarray(means, dtype=np.float32).dtype == np.float32
    with pytest.raises(ValueError, match="without a copy"):
        np.array(means, dtype=np.float32, copy=False)


def test_the_layout_follows_the_machines_width() -> None:
    """The sparse layout where the subset automata's dense series and per-run values would
    outweigh the runs' event estimates (many macro-states for few event automata: 12 binary
    variables, 4096 subset automata for 24 event automata, 1000 x 50; up to 214 task runs of
    many runs), the dense one for a small machine of many runs and task runs and where a subset
    is directly reinforced."""
    wide = hgdl.loads(generated.state_variables(12)).program
    assert sparse(wide, 1000, 50) and sparse(wide, 10**5, 214) and not sparse(wide, 10**5, 215)
    assert not sparse(hgdl.loads(generated.state_variables(8)).program, 1000, 50)
    assert not sparse(hgdl.loads(generated.markov_machine(1000, 600)).program, 1000, 600)
    assert not sparse(hgdl.loads(CHAINS).program, 1000, 30)
    direct = generated.state_variables(12).replace(
        "    S -> ", "    learning S { reinforcement direct }\n    S -> ", 1)
    assert not sparse(hgdl.loads(direct).program, 1, 1)


@pytest.mark.parametrize(("runs", "iterations"), [(1, 50), (10, 50), (1000, 50), (1000, 1000)])
def test_the_models_and_the_programs_layout_agree(runs: int, iterations: int) -> None:
    """``hgdl check``'s layout (:func:`hgdl.model.cost.sparse_layout`, counted on the model) is
    the simulation's (:func:`hgdl.runtime.subset_series.sparse`, on the program), on the
    examples and 8 to 12 binary variables (directly reinforced or not), for few and many runs."""
    texts = [p.read_text() for p in sorted(EXAMPLES.glob("*.hgd"))]
    texts += [generated.state_variables(n) for n in range(8, 13)]
    texts += [generated.state_variables(n).replace(
        "    S -> ", "    learning S { reinforcement direct }\n    S -> ", 1) for n in (8, 12)]
    chosen = set()
    for text in texts:
        machine = hgdl.loads(text)
        chosen.add(layout := sparse(machine.program, runs, iterations))
        assert cost.sparse_layout(machine.model, runs, iterations) is layout, machine.model.name
    assert chosen == ({True, False} if iterations < 1000 else {False})


@pytest.mark.parametrize(("runs", "chosen"), [(10, True), (1000, False)])
def test_the_layout_is_chosen_for_the_simulations_runs(
        runs: int, chosen: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """6 binary variables, 10 task runs: in the sparse layout for 10 runs, the dense one for
    1000, whichever holds the smaller series (:func:`hgdl.model.cost.series_bytes`), in every
    group of runs, as ``hgdl check`` estimates it; the other layout forced gives the same
    bits."""
    text = generated.state_variables(6, runs=runs, iterations=10)
    machine = hgdl.loads(text)
    program = machine.program
    ab, kb = program.bottom.mask.shape
    at, kt = program.top.mask.shape
    layouts = {layout: cost.series_bytes(ab, kb, at, kt, runs, 10, steps)
               for layout, steps in ((False, None), (True, machine.model.max_derivation_steps))}
    assert sparse(program, runs, 10) is chosen is (layouts[True] < layouts[False])
    assert cost.sparse_layout(machine.model) is chosen
    assert dict(cost.estimate(machine.model).parts)["the recorded series"] == layouts[chosen]
    monkeypatch.setenv(kernel.ENVIRONMENT, "0")
    results = machine.simulate(jobs=2)
    assert isinstance(results.means["production_probability"], SubsetMeans) is chosen
    with monkeypatch.context() as m:
        if chosen:
            m.setattr(series_module, "sparse", lambda *counts: False)
        else:
            m.setattr(cost, "sparse_pays", lambda *counts: True)
        other = machine.simulate(jobs=2)
    assert isinstance(other.means["production_probability"], SubsetMeans) is not chosen
    for name, values in other.means.items():
        np.testing.assert_array_equal(_bits(results.means[name]), _bits(values), err_msg=name)


def _sums(rng: np.random.Generator, iterations: int, automata: int) -> np.ndarray:
    """Sums whose rows differ from the first only at a few automata, from random task runs."""
    base = rng.integers(0, 100, size=(automata, 2))
    sums = np.broadcast_to(base, (iterations, automata, 2)).copy()
    for a in rng.choice(automata, size=6, replace=False):
        first = rng.integers(0, iterations)
        sums[first:, a] += rng.integers(1, 5, size=(iterations - first, 2))
    return sums


@pytest.mark.parametrize("block", [1, 3, 50])
def test_compressed_sums_are_the_sums(block: int) -> None:
    """Compressed block by block (an automaton first differing in a later block included), the
    sums read back are the sums; two groups merge to the sum of theirs."""
    rng = np.random.default_rng(5)
    parts = []
    for _ in range(2):
        sums = _sums(rng, 20, 30)
        compressor = Compressor()
        for first in range(0, 20, block):
            compressor.add(first, sums[first:first + block])
        held = compressor.compressed(20)
        assert held is not None and len(held.automata) <= 6
        everyone = np.arange(30)
        np.testing.assert_array_equal(held.at(everyone), sums)
        np.testing.assert_array_equal(held.at(everyone[::-3]), sums[:, ::-3])
        parts.append((sums, held))
    events = {"event_reliability": np.ones((20, 2, 4)), "event_cost": np.zeros((20, 2, 4))}
    merged = merge([SubsetSums({"production_probability": held}, events, 2)
                    for _, held in parts])
    np.testing.assert_array_equal(merged.own["production_probability"].at(np.arange(30)),
                                  parts[0][0] + parts[1][0])
    assert merged.events["event_reliability"].shape == (20, 4, 4) and merged.runs == 4
    # a group of 3 runs stopped before its first block (none recorded: every group truncated to
    # 0 task runs) keeps its runs on the event estimates' runs axis
    stopped = [SubsetSums({}, {k: v[:0] for k, v in events.items()}, 2), SubsetSums({}, {}, 3)]
    assert merge(stopped).events["event_cost"].shape == (0, 5, 4)
    assert Compressor().compressed(20) is None
    empty = Compressed(np.zeros((3, 2), dtype=np.int64), np.zeros(0, dtype=np.intp),
                       np.zeros((4, 0, 2), dtype=np.int64))
    np.testing.assert_array_equal(empty.at(np.array([2, 0])), np.zeros((4, 2, 2)))


@pytest.mark.parametrize("shape", [(), (3,)])
def test_sums_given_task_run_by_task_run_are_compressed_as_blocks(shape: tuple[int, ...]
                                                                  ) -> None:
    """The C's totals given one task run at a time with the automata that task run recomputed
    (some of them unchanged, one changed back to its first value, a task run of every
    automaton between): the same compression as the whole sums given as blocks; fewer task
    runs given than asked keep the baseline after the last."""
    rng = np.random.default_rng(11)
    automata, iterations, given = 25, 12, 10
    sums = np.repeat(rng.integers(0, 50, (1, automata, *shape)), iterations, axis=0)
    listed: list[np.ndarray | None] = [None]
    for row in range(1, given):
        recomputed = np.unique(rng.integers(0, automata, 3))
        listed.append(None if row == 5 else recomputed)
        sums[row:, recomputed[:2]] = rng.integers(0, 50, (len(recomputed[:2]), *shape))
    sums[7:, 4] = sums[0, 4]  # back to the baseline (a changed automaton stays held)
    listed[7] = np.union1d(listed[7], [4])
    sums[given:] = sums[0]  # (not given: the baseline, as a block compressor leaves them)
    rows, blocks = Compressor(), Compressor()
    totals = np.empty_like(sums[0])
    for row in range(given):
        totals[...] = sums[row]  # the live totals, changed in place
        rows.given(totals, listed[row])
    blocks.add(0, sums[:given])
    by_rows, by_blocks = rows.compressed(iterations), blocks.compressed(iterations)
    assert by_rows is not None and by_blocks is not None
    np.testing.assert_array_equal(by_rows.baseline, by_blocks.baseline)
    np.testing.assert_array_equal(by_rows.automata, by_blocks.automata)
    np.testing.assert_array_equal(by_rows.rows, by_blocks.rows)
    np.testing.assert_array_equal(by_rows.at(np.arange(automata)), sums)


def test_a_long_run_given_task_run_by_task_run_is_compressed_as_blocks() -> None:
    """A few thousand task runs given one by one, a start state's automata changing in every
    task run and others now and then (some changed back): the same compression as the whole
    sums given as one block, every automaton's sums read back exactly."""
    rng = np.random.default_rng(23)
    automata, given = 40, 3000
    sums = np.repeat(rng.integers(0, 9, (1, automata, 2)), given, axis=0)
    listed: list[np.ndarray | None] = [None]
    for row in range(1, given):
        recomputed = np.union1d(np.arange(5), rng.integers(5, automata, 2))
        listed.append(recomputed)
        sums[row:, :5] += rng.integers(1, 3, (5, 2))  # the start state's: every task run
        sometimes = recomputed[5:][rng.random(len(recomputed) - 5) < 0.3]
        sums[row:, sometimes] = rng.integers(0, 9, (len(sometimes), 2))
    rows, blocks = Compressor(), Compressor()
    totals = np.empty_like(sums[0])
    for row in range(given):
        totals[...] = sums[row]
        rows.given(totals, listed[row])
    blocks.add(0, sums)
    by_rows, by_blocks = rows.compressed(given), blocks.compressed(given)
    assert by_rows is not None and by_blocks is not None
    np.testing.assert_array_equal(by_rows.automata, by_blocks.automata)
    np.testing.assert_array_equal(by_rows.rows, by_blocks.rows)
    np.testing.assert_array_equal(by_rows.at(np.arange(automata)), sums)
