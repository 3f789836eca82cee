"""The spread across runs (std, quantiles, sample functions): exact whatever ``jobs``, and equal
to what the runs' own values give."""

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import hgdl
from hgdl.runtime import spread as spr

ROOT = Path(__file__).resolve().parents[2]
INSPECTION = ROOT / "examples" / "inspection.hgd"
SCHEMA = json.loads((ROOT / "tests" / "schemas" / "results.schema.json").read_text())


@pytest.fixture(scope="module")
def machine():
    return hgdl.load(INSPECTION)


@pytest.fixture(scope="module")
def results(machine):
    return machine.simulate(runs=7, iterations=40, samples=3, jobs=1)


def test_spread_is_bit_identical_whatever_jobs(machine, results):
    other = machine.simulate(runs=7, iterations=40, samples=3, jobs=3)
    assert sorted(results.spread) == sorted(other.spread) == sorted(
        [*spr.SPREAD_SERIES, spr.CUMULATIVE_SUCCESS]
    )
    for name, sp in results.spread.items():
        assert np.array_equal(sp.std, other.spread[name].std)
        assert np.array_equal(sp.quantiles, other.spread[name].quantiles)
    for name, values in results.samples.items():
        assert np.array_equal(values, other.samples[name])


def test_last_iteration_spread_is_that_of_the_runs_final_values(results):
    for name in ("algorithm_probability", "production_probability", "task_cost_function"):
        final = results.final[name]  # (runs, ...) each run's values after the last task run
        sp = results.spread[name]
        assert np.array_equal(sp.std[-1], final.std(axis=0))
        assert np.array_equal(sp.quantiles[:, -1], np.quantile(final, spr.QUANTILES, axis=0))
        assert np.all(sp.quantile(0.05) <= sp.quantile(0.5))
        assert np.all(sp.quantile(0.5) <= sp.quantile(0.95))


def test_sample_function_is_the_run_simulated_alone(machine, results):
    alone = machine.simulate(runs=1, iterations=40)
    # run 0's trajectory does not depend on the other runs; a one-run mean is that run quantized
    q = 2.0**-40
    np.testing.assert_allclose(
        results.samples["algorithm_probability"][:, 0], alone.means["algorithm_probability"], atol=q
    )
    np.testing.assert_allclose(
        results.samples["task_cost_function"][:, 0], alone.means["task_cost_function"], atol=q
    )
    n = np.arange(1, 41)
    np.testing.assert_array_equal(
        results.samples[spr.CUMULATIVE_SUCCESS][:, 0], np.cumsum(alone.success_rate) / n
    )
    assert results.samples["production_probability"].shape[1] == 3


def test_one_run_has_zero_spread(machine):
    one = machine.simulate(runs=1, iterations=10)
    assert np.all(one.spread["task_cost_function"].std == 0)
    assert np.array_equal(one.spread["cumulative_success"].quantile(0.05),
                          one.spread["cumulative_success"].quantile(0.95))


def test_json_fields_validate_and_round_trip(results, tmp_path):
    path = tmp_path / "r.json"
    results.to_json(path)
    doc = json.loads(path.read_text())
    jsonschema.validate(doc, SCHEMA)
    assert doc["spread"]["quantiles"] == [0.05, 0.25, 0.5, 0.75, 0.95]
    assert doc["spread"]["sample_runs"] == [0, 1, 2]
    entry = doc["algorithms"][0]
    assert set(entry["probability_spread"]) == {"std", "q05", "q25", "q50", "q75", "q95"}
    assert len(entry["probability_samples"]) == 3
    assert len(doc["cumulative_success_samples"][0]) == 40
    e = results.algorithm_entries()[0]
    sp = results.spread["algorithm_probability"]
    assert entry["probability_spread"]["q95"][-1] == round(
        float(sp.quantile(0.95)[-1, e["automaton"], e["slot"]]), 12
    )
    back = hgdl.load_results(path)
    masks = {"algorithm": results.program.bottom.mask, "production": results.program.top.mask}
    for name, values in results.means.items():
        if name in back.means:
            real = masks.get(name.split("_")[0], Ellipsis)  # padded action slots are not saved
            np.testing.assert_allclose(
                back.means[name][:, real], values[:, real], rtol=1e-11, atol=1e-12
            )
    for name, sp in results.spread.items():
        real = masks.get(name.split("_")[0], Ellipsis)
        np.testing.assert_allclose(back.spread[name].quantiles[:, :, real],
                                   sp.quantiles[:, :, real], atol=1e-12)
        np.testing.assert_allclose(back.spread[name].std[:, real], sp.std[:, real], atol=1e-12)
    np.testing.assert_allclose(back.samples["task_cost_function"],
                               results.samples["task_cost_function"], atol=1e-12)
    assert back.summary().splitlines()[2:] == results.summary().splitlines()[2:]


def test_memory_budget_keeps_the_task_series_only(machine, monkeypatch):
    prog = machine.program
    full = spr.gather_bytes(prog, 10, 10, spr.SPREAD_SERIES)
    # inspection: W = 1 + 4x2 + 2x2 = 13 floats, plus one byte of success, per run and iteration
    assert full == 10 * 10 * (8 * 13 + 1)
    monkeypatch.setattr(spr, "BUDGET", full - 1)
    res = machine.simulate(runs=10, iterations=10)
    assert sorted(res.spread) == ["cumulative_success", "task_cost_function"]


def test_repr_is_short(results, machine):
    text = repr(results)
    assert len(text) < 200
    assert "inspection" in text and "7 runs x 40 task runs" in text
    assert repr(machine.simulate(runs=1, iterations=2)).count("1 run x 2") == 1


def test_no_spread_when_even_the_task_series_exceed_the_budget(machine, monkeypatch):
    monkeypatch.setattr(spr, "BUDGET", spr.gather_bytes(machine.program, 10, 10, ()) - 1)
    res = machine.simulate(runs=10, iterations=10)
    assert res.spread == {} and "spread" not in res.to_dict()


def test_csv_has_the_spread_next_to_the_means(results, tmp_path):
    import csv

    results.to_csv(tmp_path)

    def table(name):
        with open(tmp_path / name, newline="") as f:
            rows = list(csv.reader(f))
        return rows[0], np.array(rows[1:], dtype=float)

    head, rows = table("algorithms.csv")
    e = next(x for x in results.algorithm_entries() if x["algorithm"] == "edges")
    tag = f"find.edges[{e['state']}].probability"
    at = head.index(tag)
    assert head[at:at + 7] == [tag, f"{tag}.std", f"{tag}.q05", f"{tag}.q25", f"{tag}.q50",
                               f"{tag}.q75", f"{tag}.q95"]
    sp = results.spread["algorithm_probability"]
    a, k = e["automaton"], e["slot"]
    np.testing.assert_allclose(rows[:, at + 1], sp.std[:, a, k], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(rows[:, at + 4], sp.quantile(0.5)[:, a, k], rtol=1e-9, atol=1e-12)
    head, rows = table("productions.csv")
    assert any(h.endswith("].probability.q95") for h in head)
    head, rows = table("tasks.csv")
    for name in ("task_cost_function", "cumulative_success"):
        col = rows[:, head.index(f"{name}.q25")]
        np.testing.assert_allclose(col, results.spread[name].quantile(0.25), rtol=1e-9,
                                   atol=1e-12)
    n = np.arange(1, results.iterations + 1)
    np.testing.assert_allclose(rows[:, head.index("cumulative_success")],
                               np.cumsum(results.success_rate) / n, rtol=1e-9)


def test_csv_without_spread_has_the_means_only(machine, tmp_path):
    machine.simulate(runs=3, iterations=5, spread=False).to_csv(tmp_path)
    head = (tmp_path / "tasks.csv").read_text().splitlines()[0].split(",")
    assert "task_cost_function" in head and not any(".std" in h or ".q" in h for h in head)


def test_memory_estimate_counts_the_spread(machine):
    from hgdl.runtime import memory

    prog = machine.program
    # inspection: W = 13 gathered floats; in process one byte of success per run and
    # iteration, and for one block (here the 20 task runs) the values, their copy for the
    # quantiles and the cumulative success (16 B per run); std and five quantiles kept
    assert memory.spread_bytes(prog, 10, 20, spr.SPREAD_SERIES) == (
        10 * 20 + 10 * 20 * (2 * 8 * 13 + 16) + 8 * 20 * 13 * 6)
    # over worker processes: every run's values, twice, and every run's cumulative success
    assert memory.spread_bytes(prog, 10, 20, spr.SPREAD_SERIES, processes=True) == (
        2 * 10 * 20 * (8 * 13 + 1) + 16 * 10 * 20 + 8 * 20 * 13 * 6)
    assert memory.spread_bytes(prog, 10, 20, spr.SPREAD_SERIES, samples=3, processes=True) == (
        2 * 10 * 20 * (8 * 13 + 1) + 16 * 10 * 20 + 8 * 20 * 13 * (6 + 3))
    assert memory.spread_bytes(prog, 10, 20, ()) == 0


def test_a_spread_that_does_not_fit_is_refused_before_simulating(machine, monkeypatch):
    from hgdl.errors import HgdlUsageError
    from hgdl.runtime import memory

    runs, its = 40, 300
    series = memory.simulation_bytes(machine.program, runs, its)
    spread = memory.spread_bytes(machine.program, runs, its, spr.SPREAD_SERIES)
    assert spread > series  # so a machine between the two tells them apart
    monkeypatch.setattr(memory, "physical_bytes", lambda: int((series + spread / 2) / memory.SHARE))
    with pytest.raises(HgdlUsageError, match="40 runs x 300 iterations needs about .* of memory"):
        machine.simulate(runs=runs, iterations=its)
    assert machine.simulate(runs=runs, iterations=its, spread=False).iterations == its


def test_memory_estimate_bounds_what_the_spread_allocates(machine):
    """tracemalloc (numpy reports its buffers to it) sees the extra peak of keeping the spread;
    the estimate must cover it without overstating it more than half again, give or take the one
    block of values the simulation reduces at a time (whether the block's series exist anyway,
    numpy's, or only for the spread, the compiled kernel's)."""
    import tracemalloc

    from hgdl.runtime import memory

    runs, its = 150, 300

    def peak(**options):
        tracemalloc.start()
        try:
            machine.simulate(runs=runs, iterations=its, **options)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    machine.simulate(runs=2, iterations=2)  # imports and caches outside the measurement
    extra = peak() - peak(spread=False)
    estimate = memory.spread_bytes(machine.program, runs, its, spr.SPREAD_SERIES)
    width = sum(spr.width(machine.program, name) for name in spr.SPREAD_SERIES)
    block = min(its, memory.BLOCK) * runs * (2 * 8 * width + 16)
    assert extra <= estimate <= 1.5 * extra + block, (extra, estimate)
    # and it does not grow with the iterations: ten times as many cost the kept series only
    longer = memory.spread_bytes(machine.program, runs, 10 * its, spr.SPREAD_SERIES)
    assert longer - estimate == 9 * (runs * its + 8 * its * width * 6)


def test_quantiles_are_numpys_bit_for_bit():
    """spread.quantiles_of (one sort) against np.quantile (partition): ties, NaN, infinities,
    slices of equal values, one run, task series (iterations, runs) and probability series
    (iterations, runs, A, K)."""
    rng = np.random.default_rng(5)
    for trial in range(200):
        shape = [int(rng.integers(1, 5)), int(rng.integers(1, 40))]
        shape += [int(rng.integers(1, 4)) for _ in range(int(rng.integers(0, 3)))]
        values = rng.random(shape)
        if trial % 3 == 0:
            values = np.round(values, 1)
        if trial % 5 == 0:
            values[...] = values[:, :1]
        if trial % 7 == 0:
            values[tuple(int(rng.integers(0, s)) for s in shape)] = np.nan
        if trial % 11 == 0:  # slices of infinities (equal values, each quantile NaN)
            values[0] = np.inf
        if trial % 13 == 0:
            values[-1] = -np.inf
        if trial % 17 == 0:  # every run -0.0 (its quantiles below the median +0.0)
            values[0] = -0.0
        with np.errstate(invalid="ignore"):  # inf - inf
            expected = np.quantile(values, spr.QUANTILES, axis=1)
            got = spr.quantiles_of(values)
        assert got.shape == expected.shape
        assert np.array_equal(got.view(np.int64), expected.view(np.int64)), (trial, shape)
