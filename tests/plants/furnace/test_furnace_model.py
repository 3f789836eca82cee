"""The furnace model (hgdl.plants.furnace.model): the qualitative behaviour Carvalho et al.
report (thesis section 7.1.1) and the balances the equations (F1)-(F12) state."""

from __future__ import annotations

import numpy as np
import pytest

from hgdl.plants.furnace.model import (
    AIR_PER_O2,
    DESIGN,
    METHANE_LHV,
    O2_PER_METHANE,
    REFERENCE_TEMPERATURE,
    STEFAN_BOLTZMANN,
    believed_oxygen,
    steady_state,
    thermal_no_rate,
)

FLOWS = np.linspace(DESIGN.fuel_flow_min, DESIGN.fuel_flow_max, 5)
AIRS = np.linspace(DESIGN.excess_air_min, DESIGN.excess_air_max, 9)
PREHEATS = np.array([1250.0, 1350.0, 1450.0])
GRID = np.meshgrid(FLOWS, AIRS, PREHEATS, indexing="ij")


@pytest.mark.parametrize("nitrogen", [0.0, 0.2])
@pytest.mark.parametrize("axis", [1, 2], ids=["less excess air lowers", "preheating raises"])
def test_no_and_heat_grow_with_excess_air_and_preheat(nitrogen: float, axis: int) -> None:
    # Carvalho et al. (thesis 7.1.1): less excess air lowers [NO] and Qg; preheat raises both.
    v, lam, ta = GRID
    s = steady_state(v, lam, ta, nitrogen)
    assert np.all(np.diff(s.nitric_oxide, axis=axis) > 0)
    assert np.all(np.diff(s.heat_to_glass, axis=axis) > 0)


def test_methane_with_nitrogen_lowers_no_and_heat() -> None:
    v, lam, ta = GRID
    pure = steady_state(v, lam, ta, 0.0)
    mixed = steady_state(v, lam, ta, 0.2)
    assert np.all(mixed.nitric_oxide < pure.nitric_oxide)
    assert np.all(mixed.heat_to_glass < pure.heat_to_glass)


def test_more_fuel_raises_heat_and_no_but_lowers_efficiency() -> None:
    # Thesis 7.1.1: a31 raising the fuel flow raises Qg and [NO]; "thermal efficiency increases
    # when fuel flow decreases".
    v, lam, ta = GRID
    s = steady_state(v, lam, ta)
    assert np.all(np.diff(s.heat_to_glass, axis=0) > 0)
    assert np.all(np.diff(s.nitric_oxide, axis=0) > 0)
    assert np.all(np.diff(s.thermal_efficiency, axis=0) < 0)


def test_energy_balance_closes() -> None:
    v, lam, ta = GRID
    s = steady_state(v, lam, ta, 0.1, exchange=1.03)
    methane = 0.9 * v / 0.022414
    products = methane * (1 + O2_PER_METHANE * AIR_PER_O2 * lam) + 0.1 * v / 0.022414
    capacity = products * DESIGN.cp_products
    losses = DESIGN.wall_conductance * (s.gas_temperature - REFERENCE_TEMPERATURE)
    balance = capacity * (s.adiabatic_temperature - s.gas_temperature) - s.heat_to_glass - losses
    assert np.max(np.abs(balance) / s.heat_to_glass) < 1e-10
    radiative = 1.03 * STEFAN_BOLTZMANN * DESIGN.exchange_area * (
        s.gas_temperature**4 - DESIGN.glass_temperature**4)
    np.testing.assert_allclose(s.heat_to_glass, radiative, rtol=1e-12)


def test_adiabatic_flame_temperature_of_stoichiometric_cold_methane() -> None:
    # (F3) with complete combustion: T0 + LHV / ((1 + 9.52) cp); the unburnt term at lambda = 1
    # removes u0 of the fuel.
    s = steady_state(0.2, 1.0, REFERENCE_TEMPERATURE)
    expected = REFERENCE_TEMPERATURE + (1 - DESIGN.unburnt_fraction) * METHANE_LHV / (
        (1 + O2_PER_METHANE * AIR_PER_O2) * DESIGN.cp_products)
    assert s.adiabatic_temperature == pytest.approx(expected, rel=1e-12)


def test_thermal_no_rate_by_hand() -> None:
    t, x_o2, x_n2 = 2500.0, 0.02, 0.72
    total = 101325.0 / (8.314462618 * t) * 1e-6
    by_hand = 6e16 / np.sqrt(t) * np.exp(-69090.0 / t) * np.sqrt(x_o2 * total) * x_n2
    assert thermal_no_rate(np.array(t), np.array(x_o2), np.array(x_n2)) == pytest.approx(by_hand)


def test_believed_oxygen_is_the_methane_model_oxygen() -> None:
    s = steady_state(0.22, AIRS, 1350.0, 0.0)
    np.testing.assert_allclose(believed_oxygen(AIRS), s.oxygen, rtol=1e-12)


def test_vectorized_equals_elementwise() -> None:
    v, lam, ta = (a.ravel() for a in GRID)
    batch = steady_state(v, lam, ta, 0.2)
    for i in (0, 17, len(v) - 1):
        one = steady_state(v[i], lam[i], ta[i], 0.2)
        assert one.nitric_oxide == pytest.approx(batch.nitric_oxide[i], rel=1e-12)
        assert one.heat_to_glass == pytest.approx(batch.heat_to_glass[i], rel=1e-12)
