"""A steady-state model of the combustion space of a regenerative glass-melting furnace.

Case Study 1 of the thesis (section 7.1) had no validated furnace model; hgdl uses this one so that
the reliabilities of Table 7.1 can *emerge* from physics and noise.  It is a zero-dimensional,
well-stirred (Hottel) furnace with an adiabatic-flame-temperature energy balance, radiative heat
transfer to the glass, and thermal (Zeldovich) nitric oxide formed in a flame zone.  Every equation
(F1)-(F12) and constant is documented, with its source, in ``docs/furnace.md``.

Inputs (numpy arrays broadcast together, typically shape ``(b,)`` or ``(b, n)``):

* ``fuel_flow`` V_f: fuel volume flow at normal conditions (0 degC, 1 atm), m^3/s;
* ``excess_air`` lambda: air supplied over the stoichiometric air of the *actual* fuel (an O2-trim
  loop keeps it), dimensionless, valid in ``[design.excess_air_min, design.excess_air_max]``;
* ``preheat`` T_a: combustion-air temperature after the regenerator, K;
* ``nitrogen`` z: mole fraction of N2 in the fuel (0 for pure methane);
* ``exchange`` kappa: multiplier of the gas-to-glass exchange area (batch-blanket coverage; process
  noise, 1 nominal);
* ``flame_offset``: flame-zone temperature offset (burner turbulence; process noise), K.

Nothing here draws random numbers: the noise realisations are arguments, so callers control the
generators (one per run).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from hgdl.records import frozen

if TYPE_CHECKING:  # (numpy.typing is a module of its own to import)
    from numpy.typing import ArrayLike

#: Stefan-Boltzmann constant, W/(m^2 K^4).
STEFAN_BOLTZMANN = 5.670374419e-8
#: Universal gas constant, J/(mol K).
GAS_CONSTANT = 8.314462618
#: Molar volume of an ideal gas at normal conditions (273.15 K, 101325 Pa), m^3/mol.
MOLAR_VOLUME = 0.022414
#: Lower heating value of methane, J/mol (802.3 kJ/mol; 50.0 MJ/kg).
METHANE_LHV = 802.3e3
#: Moles of air per mole of O2 (79/21 N2 per O2, plus the O2).
AIR_PER_O2 = 4.76
#: Mol O2 to burn 1 mol CH4 (CH4 + 2 O2 -> CO2 + 2 H2O).
O2_PER_METHANE = 2.0
#: Reference temperature of the enthalpy balance, K.
REFERENCE_TEMPERATURE = 298.15
#: Furnace pressure, Pa.
PRESSURE = 101325.0


@frozen
class FurnaceDesign:
    """Constants of the furnace (SI units); see ``docs/furnace.md`` for each value's source.

    The nominal point is an end-fired regenerative container-glass furnace of about 8 MW firing
    natural-gas-like methane: V_f = 0.2235 m^3/s, lambda = 1.05, T_a = 1350 K.
    """

    cp_air: float = 32.0  #: mean molar heat capacity of air 298-1500 K, J/(mol K)
    cp_products: float = 38.0  #: effective molar heat capacity of combustion products, J/(mol K)
    cp_flue: float = 34.0  #: mean molar heat capacity of flue gas in the regenerator, J/(mol K)
    unburnt_fraction: float = 0.10  #: u0 of (F2): fuel left unburnt at lambda = 1
    unburnt_scale: float = 0.05  #: delta_u of (F2): excess air over which unburnt fuel decays
    glass_temperature: float = 1600.0  #: glass (batch and melt) surface temperature, K
    exchange_area: float = 14.3  #: S_g: gas-to-glass radiative exchange area, m^2
    wall_conductance: float = 355.0  #: U A_w: crown and wall losses, W/K
    crown_weight: float = 0.7  #: a of (F7): crown radiative coupling to the gas
    flame_fraction: float = 0.6  #: phi of (F9): share of the adiabatic rise kept in the flame zone
    flame_residence: float = 5.5e-3  #: tau_0 of (F11): flame-zone residence time at L_0, s
    flame_length_ref: float = 6.0  #: L_0 of (F10): flame length at the nominal point, m
    fuel_flow_ref: float = 0.2235  #: nominal fuel flow (8 MW of methane), m^3/s
    excess_air_ref: float = 1.1  #: excess air at which L_0 holds
    fuel_flow_min: float = 0.16  #: lowest fuel flow the glass tolerates, m^3/s
    fuel_flow_max: float = 0.28  #: burner and gas-train capacity, m^3/s
    excess_air_min: float = 1.02  #: lowest excess air (CO / unburnt limit)
    excess_air_max: float = 1.075  #: highest excess air of the valid range (NO and Qg monotone)


DESIGN = FurnaceDesign()


@frozen
class FurnaceState:
    """The furnace's steady state for given inputs; every field has the inputs' broadcast shape.

    Attributes:
        heat_to_glass: Qg, heat flux to the glass, W (F6).
        nitric_oxide: [NO], mole fraction in the flue gas (F12).
        gas_temperature: T_e, well-stirred gas (exit-port) temperature, K (F5).
        crown_temperature: inner crown surface temperature, K (F7).
        stack_temperature: flue gas leaving the regenerator, K (F8).
        flame_temperature: flame-zone temperature, K (F9).
        adiabatic_temperature: adiabatic flame temperature, K (F3).
        flame_length: visible flame length, m (F10).
        oxygen: dry O2 mole fraction at the exit port (F4).
        energy_input: fuel energy actually released plus air sensible heat, W.
    """

    heat_to_glass: np.ndarray
    nitric_oxide: np.ndarray
    gas_temperature: np.ndarray
    crown_temperature: np.ndarray
    stack_temperature: np.ndarray
    flame_temperature: np.ndarray
    adiabatic_temperature: np.ndarray
    flame_length: np.ndarray
    oxygen: np.ndarray
    energy_input: np.ndarray

    @property
    def thermal_efficiency(self) -> np.ndarray:
        """Fraction of the total energy input (fuel + air) transmitted to the glass."""
        return self.heat_to_glass / self.energy_input


def combustion_completeness(excess_air: ArrayLike, design: FurnaceDesign = DESIGN) -> np.ndarray:
    """eta_c of (F2): fraction of the fuel burnt in the combustion space (mixing-limited)."""
    lam = np.asarray(excess_air, dtype=float)
    return 1.0 - design.unburnt_fraction * np.exp(-(lam - 1.0) / design.unburnt_scale)


def thermal_no_rate(
    temperature: np.ndarray, oxygen: np.ndarray, nitrogen: np.ndarray
) -> np.ndarray:
    """Thermal-NO formation rate with equilibrium O atoms (F11), 1/s (mole fraction per second).

    d[NO]/dt = 6e16 T^-1/2 exp(-69090/T) [O2]^1/2 [N2] in mol/(cm^3 s) (Zeldovich mechanism with
    O in equilibrium with O2; Turns, *An Introduction to Combustion*, ch. 5), divided by the total
    concentration so the result is in mole fraction per second.

    Args:
        temperature: K.  oxygen, nitrogen: wet mole fractions in the flame zone.
    """
    total = PRESSURE / (GAS_CONSTANT * temperature) * 1e-6  # mol/cm^3
    rate = 6e16 / np.sqrt(temperature) * np.exp(-69090.0 / temperature)
    return rate * np.sqrt(np.maximum(oxygen, 0.0) * total) * nitrogen


def steady_state(
    fuel_flow: ArrayLike,
    excess_air: ArrayLike,
    preheat: ArrayLike,
    nitrogen: ArrayLike = 0.0,
    exchange: ArrayLike = 1.0,
    flame_offset: ArrayLike = 0.0,
    design: FurnaceDesign = DESIGN,
) -> FurnaceState:
    """Solve the furnace's steady state (F1)-(F12); vectorized over any broadcast shape.

    The well-stirred energy balance (F5) is quartic in T_e; it is solved by Newton's method from
    the adiabatic temperature downwards (monotone convergence: the residual is concave in T_e).

    Args:
        fuel_flow: V_f, m^3/s (normal).  excess_air: lambda.  preheat: T_a, K.
        nitrogen: z, N2 mole fraction of the fuel.  exchange: kappa.  flame_offset: K.
        design: the furnace constants.

    Returns:
        The :class:`FurnaceState`, fields shaped like the broadcast inputs.
    """
    v, lam, ta, z, kappa, dtf = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in
          (fuel_flow, excess_air, preheat, nitrogen, exchange, flame_offset))
    )
    t0 = REFERENCE_TEMPERATURE
    fuel = v / MOLAR_VOLUME  # mol/s of fuel gas (F1)
    methane = (1.0 - z) * fuel
    air = O2_PER_METHANE * AIR_PER_O2 * lam * methane
    products = methane * (1.0 + O2_PER_METHANE * AIR_PER_O2 * lam) + z * fuel
    released = combustion_completeness(lam, design) * methane * METHANE_LHV  # (F2)
    air_heat = air * design.cp_air * (ta - t0)
    capacity = products * design.cp_products  # W/K
    t_ad = t0 + (released + air_heat) / capacity  # (F3)
    radiative = kappa * STEFAN_BOLTZMANN * design.exchange_area
    ts4 = design.glass_temperature**4
    te = t_ad.copy()
    for _ in range(40):  # Newton on (F5): capacity (T_ad - T_e) = Qg(T_e) + U (T_e - T0)
        residual = capacity * (t_ad - te) - radiative * (te**4 - ts4) - design.wall_conductance * (
            te - t0
        )
        slope = -capacity - 4.0 * radiative * te**3 - design.wall_conductance
        step = residual / slope
        te = te - step
        if np.all(np.abs(step) < 1e-9):
            break
    qg = radiative * (te**4 - ts4)  # (F6)
    a = design.crown_weight
    crown = (a * te**4 + (1.0 - a) * ts4) ** 0.25  # (F7)
    stack = te - air_heat / (products * design.cp_flue)  # (F8)
    t_flame = te + design.flame_fraction * (t_ad - te) + dtf  # (F9)
    excess_o2 = O2_PER_METHANE * (lam - 1.0) * methane
    o2_wet = excess_o2 / products
    n2_wet = (O2_PER_METHANE * (AIR_PER_O2 - 1.0) * lam * methane + z * fuel) / products
    o2_dry = excess_o2 / (products - O2_PER_METHANE * methane)  # (F4)
    length = flame_length(v, lam, z, design)
    residence = design.flame_residence * length / design.flame_length_ref
    no = thermal_no_rate(t_flame, o2_wet, n2_wet) * residence  # (F11)-(F12)
    return FurnaceState(
        heat_to_glass=qg,
        nitric_oxide=no,
        gas_temperature=te,
        crown_temperature=crown,
        stack_temperature=stack,
        flame_temperature=t_flame,
        adiabatic_temperature=t_ad,
        flame_length=length,
        oxygen=o2_dry,
        energy_input=released + air_heat,
    )


def flame_length(
    fuel_flow: ArrayLike, excess_air: ArrayLike, nitrogen: ArrayLike = 0.0,
    design: FurnaceDesign = DESIGN,
) -> np.ndarray:
    """Visible flame length (F10), m: L_0 ((1 - z) V_f / V_0)^0.4 (lambda / lambda_0)^-1.5.

    Longer with more combustible gas to mix, shorter with more (faster-mixing) air.
    """
    v = np.asarray(fuel_flow, dtype=float)
    burnable = (1.0 - np.asarray(nitrogen, dtype=float)) * v / design.fuel_flow_ref
    return design.flame_length_ref * burnable**0.4 * (
        np.asarray(excess_air, dtype=float) / design.excess_air_ref
    ) ** -1.5


def believed_oxygen(excess_air: Any) -> Any:
    """Dry exit O2 the machine expects for excess air lambda when burning pure methane (F4, z=0).

    Works on numpy arrays and on CasADi symbols.
    """
    excess = O2_PER_METHANE * (excess_air - 1.0)
    return excess / (O2_PER_METHANE * AIR_PER_O2 * excess_air - 1.0)


def believed_fuel_power(fuel_flow: Any) -> Any:
    """Fuel power the machine computes from the fuel flow, believing pure methane, W.

    Works on numpy arrays and on CasADi symbols.
    """
    return fuel_flow / MOLAR_VOLUME * METHANE_LHV


def believed_air_heat(
    fuel_flow: Any, excess_air: Any, preheat: Any, design: FurnaceDesign = DESIGN,
) -> Any:
    """Air sensible heat the machine computes (methane stoichiometry), W (numpy or CasADi)."""
    air = O2_PER_METHANE * AIR_PER_O2 * excess_air * fuel_flow / MOLAR_VOLUME
    return air * design.cp_air * (preheat - REFERENCE_TEMPERATURE)
