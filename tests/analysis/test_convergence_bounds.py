"""Convergence bounds of chapter 6 against Tables 6.1-6.2, the section 6 curve values and (6.10)."""

from __future__ import annotations

import numpy as np
import pytest

from hgdl.analysis import bounds as B
from hgdl.errors import HgdlUsageError

TABLE_6_1 = {0.70: 897, 0.75: 848, 0.80: 780, 0.85: 692, 0.90: 585, 0.95: 458, 1.00: 312}
TABLE_6_2 = {
    0.05: 10838, 0.10: 2885, 0.15: 1343, 0.20: 780, 0.25: 508,
    0.30: 355, 0.35: 259, 0.40: 195, 0.45: 149, 0.50: 115,
}


def test_thesis_epsilon() -> None:
    assert B.epsilon(0.9, 2, thesis_rounding=True) == 0.0513
    assert B.epsilon(0.9, 2) == pytest.approx(1 - np.sqrt(0.9), abs=1e-15)


@pytest.mark.parametrize(("r2", "expected"), sorted(TABLE_6_1.items()))
def test_table_6_1_exactly(r2: float, expected: int) -> None:
    got = B.convergence_bounds([round(r2 - 0.2, 2), r2], 0.9, thesis_rounding=True)
    assert got.n_min == expected
    assert got.best == 1


@pytest.mark.parametrize(("delta", "expected"), sorted(TABLE_6_2.items()))
def test_table_6_2_exactly(delta: float, expected: int) -> None:
    got = B.convergence_bounds([round(0.8 - delta, 2), 0.8], 0.9, thesis_rounding=True)
    assert got.n_min == expected


def test_exact_epsilon_within_a_fraction_of_a_percent_of_the_tables() -> None:
    # Exact eps differs from 0.0513 by the factor 0.0513 / 0.0513167 (0.07 %); the tables then
    # round to integers (+-0.5), so the exact values lie within 0.07 % + 0.5 / n of them.
    ratio = 0.0513 / (1 - np.sqrt(0.9))
    cases = [([round(r - 0.2, 2), r], n) for r, n in TABLE_6_1.items()]
    cases += [([round(0.8 - d, 2), 0.8], n) for d, n in TABLE_6_2.items()]
    for values, printed in cases:
        exact = B.convergence_bounds(values, 0.9).n_min
        rounded_eps = B.convergence_bounds(values, 0.9, thesis_rounding=True)
        assert exact == pytest.approx(sum(rounded_eps.per_action) * ratio, rel=1e-12)
        assert abs(exact - printed) <= 0.5 + (1 - ratio) * printed + 1e-9


def test_per_action_equation_6_3_and_input_order() -> None:
    got = B.convergence_bounds([0.9, 0.7], 0.9)
    eps = 1 - np.sqrt(0.9)
    assert got.best == 0
    assert got.per_action[0] == pytest.approx(4 * 0.9 * 0.1 / (eps * 0.04))
    assert got.per_action[1] == pytest.approx(4 * 0.7 * 0.3 / (eps * 0.04))
    assert got.n_min == pytest.approx(sum(got.per_action))


def test_three_actions_use_m_in_epsilon() -> None:
    got = B.convergence_bounds([0.5, 0.9, 0.8], 0.9)
    assert got.epsilon == pytest.approx(1 - 0.9 ** (1 / 3))
    assert got.delta == pytest.approx(0.1)


def test_costs_rank_by_cost_function() -> None:
    # J = 1 - R + C: (0.3 + 0.3, 0.1 + 0.6) -> action 0 is best, gap 0.1
    got = B.convergence_bounds([0.7, 0.9], 0.9, costs=[0.3, 0.6])
    assert got.best == 0
    assert got.delta == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("values", "plb", "message"),
    [
        ([0.7, 0.9], 1.0, "P_LB must lie strictly between 0 and 1"),
        ([0.7, 0.9], 0.0, "P_LB must lie strictly between 0 and 1"),
        ([0.7], 0.9, "need at least 2 reliabilities"),
        ([0.8, 0.8], 0.9, "delta = 0"),
        ([0.8, 1.2], 0.9, "must lie in [0, 1]"),
    ],
)
def test_bad_input(values: list[float], plb: float, message: str) -> None:
    with pytest.raises(HgdlUsageError, match=message.replace("[", r"\[").replace("]", r"\]")):
        B.convergence_bounds(values, plb)


def test_curve_values_of_section_6() -> None:
    c = B.probability_lower_bound([0.7, 0.9], 1200)
    assert [round(float(c[n - 1]), 3) for n in (200, 600, 1200)] == [0.395, 0.692, 0.812]
    c1 = B.probability_lower_bound([0.8, 1.0], 1200)
    assert round(float(c1[-1]), 3) == 0.877


def test_curve_clamps_when_any_factor_is_negative() -> None:
    # R = (0.7, 0.9), delta = 0.2, m = 2: factor i is negative for j < 8 R_i (1 - R_i) / 0.04,
    # i.e. j < 42 for R = 0.7; before that E[delta] is bounded by 0, so E[p] = 0.5 / (n + 1).
    c = B.probability_lower_bound([0.7, 0.9], 60)
    n = np.arange(1, 42)
    np.testing.assert_allclose(c[:41], 0.5 / (n + 1))
    assert c[59] > 0.5 / 61
    # Clamping only a negative product would let two negative factors give a positive bound:
    lb = B.selection_lower_bound([0.5, 0.6], [[1.0, 1.0]])
    assert lb.tolist() == [0.0]


def test_curve_is_bounded_by_one_and_tends_upward() -> None:
    c = B.probability_lower_bound([0.8, 0.85, 0.9, 0.95], 20000)
    assert np.all((c >= 0) & (c <= 1))
    assert c[-1] > c[5000] > c[1000]


def test_selection_lower_bound_formula_6_1() -> None:
    got = B.selection_lower_bound([0.7, 0.9], [[500.0, 300.0]])
    expected = (1 - 4 * 0.21 / (500 * 0.04)) * (1 - 4 * 0.09 / (300 * 0.04))
    assert float(got[0]) == pytest.approx(expected)


def test_w2_inf_values_of_section_6_2_3() -> None:
    assert float(B.w2_inf(0.8, 0.9)) == pytest.approx(32.0, abs=1e-9)
    assert float(B.w2_inf(0.95, 0.9)) == pytest.approx(38.0, abs=1e-9)
    assert float(B.w2_inf(0.8, 0.8)) == np.inf


def test_w2_tends_to_w2_inf_and_separates_faster_from_slower() -> None:
    r, r0, n = 0.8, 0.9, 400.0
    root = float(B.w2(n, r, r0))
    assert root == pytest.approx(2 * n * 0.16 / (0.01 * n - 0.16))
    assert float(B.w2(1e9, r, r0)) == pytest.approx(32.0, rel=1e-6)
    sample_mean = r * (1 - r) / n
    assert B.estimator_variance(n, r, r0, 0.5 * root) < sample_mean
    assert B.estimator_variance(n, r, r0, 2.0 * root) > sample_mean
    assert B.estimator_variance(n, r, r0, root) == pytest.approx(sample_mean)
    # Few observations: the denominator is negative and any W > 0 helps.
    assert float(B.w2(10.0, r, r0)) == np.inf


def test_variances_replace_the_bernoulli_ones() -> None:
    got = B.convergence_bounds([0.5, 0.97], 0.9, variances=[0.0, 0.97 * 0.03])
    assert got.per_action[0] == 0.0
    assert got.per_action[1] == pytest.approx(4 * 0.97 * 0.03 / (got.epsilon * 0.47**2))
    with pytest.raises(HgdlUsageError, match="2 reliabilities but 1 variances"):
        B.convergence_bounds([0.5, 0.97], 0.9, variances=[0.0])


def _machine_rows():
    from .machines import robot

    return B.machine_bounds(robot(), 0.9, curve=50)


def test_machine_bounds_cover_events_and_subsets() -> None:
    rows = _machine_rows()
    e1 = next(r for r in rows if r.kind == "event" and r.name == "e1")
    direct = B.convergence_bounds([0.70, 0.95], 0.9, costs=[0.5556, 0.4444])
    assert e1.bounds == direct
    assert e1.curve is not None and len(e1.curve) == 50
    e4 = next(r for r in rows if r.name == "e4")
    assert e4.bounds is None and e4.note == "one algorithm: nothing to learn"
    s_on = next(r for r in rows if r.kind == "subset" and r.state == "lights=on")
    assert s_on.name == "grab_strut/S" and s_on.actions == ("0", "1")
    assert s_on.reliabilities == pytest.approx((0.97, 0.5))
    assert s_on.bounds is not None
    # production 1 has no events: its R is fixed (variance 0), so n_1,min = 0
    assert s_on.bounds.per_action[1] == 0.0
    assert s_on.bounds.per_action[0] == pytest.approx(
        4 * 0.97 * 0.03 / (s_on.bounds.epsilon * (0.5 - 0.38) ** 2)
    )
    json_row = s_on.to_json()
    assert json_row["subset"] == "grab_strut/S" and json_row["best"] == 0


def test_machine_bounds_use_priors_and_report_unknowns() -> None:
    import dataclasses

    from .machines import robot

    m = robot()
    e1 = m.events[0]
    a11 = dataclasses.replace(e1.algorithms[0], reliability=None, prior=0.77)
    a12 = dataclasses.replace(e1.algorithms[1], reliability=None)
    m = dataclasses.replace(
        m, events=(dataclasses.replace(e1, algorithms=(a11, a12)),) + m.events[1:]
    )
    rows = B.machine_bounds(m, 0.9)
    row = rows[0]
    assert row.sources == ("prior", None)
    assert row.bounds is None and row.note == "reliability unknown for a12"
    assert all(r.kind == "event" for r in rows)  # no subsets without every reliability


def test_prior_checks_reproduce_section_6_2_3() -> None:
    from hgdl.model.machine import Command, Environment, Machine, PrimitiveEvent, Production

    from .machines import algorithm

    algs = tuple(
        algorithm(f"a{i + 1}", 0.0, {(): r}, 0.25, prior=r0, confidence=w)
        for i, (r, r0, w) in enumerate(
            [(0.80, 0.90, 2), (0.85, 0.70, 0), (0.90, 0.75, 0), (0.95, 0.90, 20)]
        )
    )
    m = Machine(
        name="four", description="", file="four.hgd", environment=Environment(),
        events=(PrimitiveEvent("e1", algs),), commands=(Command("c", "S", (0,)),),
        productions=(Production(0, "c", "S", ("e1",), None, 1.0),),
    )
    checks = {c.algorithm: c for c in B.prior_checks(m)}
    assert checks["a1"].w2_inf == pytest.approx(32.0) and checks["a1"].verdict == "faster"
    assert checks["a4"].w2_inf == pytest.approx(38.0) and checks["a4"].verdict == "faster"
    assert checks["a2"].verdict == "W = 0: the prior is not used"
    slow = B.PriorCheck("e1", "a1", None, 0.9, 50.0, 0.8, 32.0)
    assert slow.verdict == "slower"
