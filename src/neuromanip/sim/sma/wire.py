"""Shape-memory-alloy actuator wire: Joule heating, convection, latent heat and hysteretic
phase kinetics (seed 002, section 2 and 5; Liang and Rogers 1990).

Model (one lumped node per wire; the step is a scalar kernel, ``wire_step``, compiled by numba
and looped over every wire of a bank or a hand)
    Heat balance, with ξ the martensite fraction (1 = cold, stretched; 0 = hot, contracted):

        m c_p dT/dt = D V² / R(ξ) − h A_s (T − T_amb) + m Δh dξ/dt

    * Joule heating from the PWM duty D (0–1) at supply voltage V: the PWM period is far
      shorter than the thermal time constant (~1 s), so the mean power D V²/R is used.
      R(ξ) mixes the austenite and martensite resistivities (Dynalloy: 100 and 80 µΩ cm).
    * Convective cooling h A_s (T − T_amb) to an ambient that may change at every step.
    * Latent heat: the martensite → austenite change (ξ falls, on heating) absorbs Δh per
      kg, the reverse releases it.

    Phase kinetics: the Liang–Rogers cosine law with stress-shifted transformation
    temperatures, T_eff = T − (σ − σ_ref)/C (C_A on heating, C_M on cooling), where σ_ref is
    the stress at which the datasheet temperatures were measured (Dynalloy: 172 MPa):

        heating  ξ = ξ_M / 2 · [1 + cos(π (T_eff − A_s)/(A_f − A_s))],   A_s ≤ T_eff ≤ A_f
        cooling  ξ = (1 − ξ_A)/2 · cos(π (T_eff − M_f)/(M_s − M_f)) + (1 + ξ_A)/2

    Hysteresis on reversal (minor loops): each branch is scaled to pass through the point
    where the opposite transformation last moved ξ (its anchor), so ξ is continuous when the
    temperature turns back inside a transformation band, a temperature excursion that
    transforms nothing leaves the anchors alone (return-point memory, no ratcheting), and
    ξ only falls on the heating branch and only rises on the cooling branch. Starting from
    full martensite below A_s (or full austenite above M_s) the branches are exactly
    Liang–Rogers' with ξ_M (ξ_A) the fraction at the start of heating (cooling).

    Strain recovery: the wire recovers ε_L (1 − ξ) of its length (ε_L ≈ 4 % usable,
    Dynalloy); the stiffness mixes the two moduli linearly in ξ (Brinson 1993). The wire
    model takes the stress as an input: whatever the wire pulls on (``sma_hand``) computes it.

Integration (explicit heat flows, implicit latent heat, exact energy), ``dt_s`` = 1 ms
    1. Q = D V²/R(ξ) − h A_s (T − T_amb) from the current state.
    2. Predictor with the apparent heat capacity of the branch being followed,
       C_eff = m c_p + m Δh |dξ/dT|: T* = T + Q dt / C_eff (the latent heat is ~29 K of
       sensible heat packed into a 10 K band, so an explicit latent term would oscillate).
    3. ξ* from the hysteresis rule at T*.
    4. One Newton step on the implicit balance m c_p (T' − T) − m Δh (ξ(T') − ξ) = Q dt along
       the branch that moved, and ξ_new on that branch's tangent.
    5. Corrector: T_new = T + (Q dt + m Δh (ξ_new − ξ)) / (m c_p): the energy balance holds
       exactly for the ξ reached (tests/test_sma_wire.py checks it to 1e-9).
    ξ then lies within ~5e-6 of the Liang–Rogers curve at T_new at 1 ms steps (4e-5 at
    10 ms). The thermal time constant m c_p/(h A_s) is 1.74 s for the default wire, so
    1 ms is far inside the explicit stability limit (dt < 2 τ).

Defaults: Dynalloy Flexinol 0.006 in (0.15 mm) "HT" (90 °C) wire, 0.2 m long. Each constant's
source is given beside it in ``WireConfig`` and in ``FLEXINOL_SIZES`` / ``FLEXINOL_ALLOYS``;
``flexinol()`` builds the configuration of another size or alloy from those tables.

Validation against the datasheet (``contraction_time_s``, ``relaxation_time_s``; 20 °C still
air, 172 MPa, "done" = the last 0.5 % of the 4 % stroke left, as Dynalloy counts): at the
rated current the five sizes contract in 0.74–1.46 s (datasheet "about 1 s"); the HT
relaxation times match the datasheet by calibration of h; the LT ones, predicted with the
same h, come out 33–45 % slower than the datasheet's. 0.006 in HT: contraction 1.20 s,
relaxation 1.70 s (datasheet 1.7 s); LT: 0.88 s and 2.77 s (datasheet 2.0 s).

Simplifications: one temperature per wire (no axial gradient), no thermal expansion
(6.6–11e-6/°C, far below the 4 % stroke), no stress-induced martensite on loading, and the
cold wire counts as fully detwinned by its bias load (the natural martensite length).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal, NamedTuple, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.config import check_choice, check_range, knob, with_overrides
from neuromanip.errors import UserError
from neuromanip.sim.jit import njit

FloatArray = NDArray[np.float64]

_TINY = 1e-300  # guards the branch scaling against an anchor on a flat end of a branch
_EVENT = 1e-12  # smallest change of ξ that counts as a transformation (re-anchors a branch)


class FlexinolSize(NamedTuple):
    """One row of Dynalloy's Flexinol wire table (F1140 Rev I.2, "Technical
    Characteristics of Flexinol Actuator Wires", sizes table).

    ``heat_transfer_w_m2k`` is not a datasheet value: it is the still-air convection
    coefficient calibrated here so that the simulated relaxation time of the HT wire
    matches the datasheet's HT cooling time (see tests/test_sma_wire.py). The datasheet's
    cooling times grow faster than linearly with diameter, so h falls with diameter, as for
    natural convection from thin cylinders (here h ∝ d^-0.75 between 0.004 and 0.010 in).
    """

    diameter_m: float  # nominal diameter (0.001 in = 25.4 µm)
    resistance_ohm_per_m: float  # datasheet resistance (austenite, 100 µΩ cm)
    pull_force_n: float  # datasheet "maximum pull force" at 172 MPa (grams × 9.80665e-3)
    rated_current_a: float  # datasheet "approximate current for 1 second contraction"
    cooling_time_lt_s: float  # datasheet relaxation time in still air, 70 °C "LT" wire
    cooling_time_ht_s: float  # datasheet relaxation time in still air, 90 °C "HT" wire
    heat_transfer_w_m2k: float  # calibrated (see above), not from the datasheet


# Dynalloy F1140 Rev I.2, wire table: diameter (in), Ω/m, pull force (g), current (mA),
# cooling time LT / HT (s). Resistances agree with ρ ≈ 100 µΩ cm and the pull forces with
# 172 MPa times the cross-section to within 7 % and 3 %: how these rows were checked.
FLEXINOL_SIZES: dict[str, FlexinolSize] = {
    "0.004in": FlexinolSize(0.004 * 0.0254, 126.0, 143 * 9.80665e-3, 0.200, 1.1, 0.9, 148.0),
    "0.005in": FlexinolSize(0.005 * 0.0254, 75.0, 223 * 9.80665e-3, 0.320, 1.6, 1.4, 120.0),
    "0.006in": FlexinolSize(0.006 * 0.0254, 55.0, 321 * 9.80665e-3, 0.410, 2.0, 1.7, 118.0),
    "0.008in": FlexinolSize(0.008 * 0.0254, 29.0, 570 * 9.80665e-3, 0.660, 3.2, 2.7, 99.0),
    "0.010in": FlexinolSize(0.010 * 0.0254, 18.5, 891 * 9.80665e-3, 1.050, 5.4, 4.5, 74.0),
}


class FlexinolAlloy(NamedTuple):
    """Transformation temperatures (°C) of a Flexinol alloy, read from Dynalloy F1140's
    "typical temperature vs. strain characteristics" curves, which are measured at 172 MPa
    (hence ``WireConfig.reference_stress_mpa``)."""

    austenite_start_c: float
    austenite_finish_c: float
    martensite_start_c: float
    martensite_finish_c: float


FLEXINOL_ALLOYS: dict[str, FlexinolAlloy] = {
    "LT": FlexinolAlloy(68.0, 78.0, 52.0, 42.0),  # 70 °C (158 °F) "LT" alloy
    "HT": FlexinolAlloy(88.0, 98.0, 72.0, 62.0),  # 90 °C (194 °F) "HT" alloy
}

_DEFAULT_SIZE = FLEXINOL_SIZES["0.006in"]
_DEFAULT_ALLOY = FLEXINOL_ALLOYS["HT"]


@dataclasses.dataclass(frozen=True)
class WireConfig:
    """One SMA wire. Defaults: Dynalloy Flexinol 0.006 in (0.15 mm) HT, 0.2 m long."""

    diameter_m: float = knob(
        _DEFAULT_SIZE.diameter_m, "wire diameter (m); Flexinol 0.006 in = 0.1524 mm"
    )
    length_m: float = knob(
        0.2,
        "wire length when cold and stretched (m); 4 % of 0.2 m = 8 mm of tendon stroke, "
        "enough for 100 deg of a finger joint on a 4 mm moment arm",
    )
    resistance_ohm_per_m: float = knob(
        _DEFAULT_SIZE.resistance_ohm_per_m,
        "electrical resistance of the hot (austenite) wire (ohm/m); Dynalloy F1140: 55 ohm/m",
    )
    martensite_resistance_ratio: float = knob(
        0.8, "martensite/austenite resistivity (-); Dynalloy F1140: 80/100 micro-ohm cm"
    )
    density_kg_m3: float = knob(6450.0, "NiTi density (kg/m^3); Dynalloy F1140: 6.45 g/cm^3")
    specific_heat_j_kgk: float = knob(
        837.0, "specific heat (J/(kg K)); Dynalloy F1140: 0.2 cal/(g C)"
    )
    latent_heat_j_kg: float = knob(
        24_200.0, "latent heat of transformation (J/kg); Dynalloy F1140: 5.78 cal/g"
    )
    heat_transfer_w_m2k: float = knob(
        _DEFAULT_SIZE.heat_transfer_w_m2k,
        "still-air convection coefficient (W/(m^2 K)); calibrated to the datasheet HT "
        "relaxation time (1.7 s for 0.006 in), see FLEXINOL_SIZES",
    )
    austenite_start_c: float = knob(
        _DEFAULT_ALLOY.austenite_start_c, "A_s at the reference stress (C); Dynalloy HT: 88 C"
    )
    austenite_finish_c: float = knob(
        _DEFAULT_ALLOY.austenite_finish_c, "A_f at the reference stress (C); Dynalloy HT: 98 C"
    )
    martensite_start_c: float = knob(
        _DEFAULT_ALLOY.martensite_start_c, "M_s at the reference stress (C); Dynalloy HT: 72 C"
    )
    martensite_finish_c: float = knob(
        _DEFAULT_ALLOY.martensite_finish_c, "M_f at the reference stress (C); Dynalloy HT: 62 C"
    )
    reference_stress_mpa: float = knob(
        172.0,
        "stress at which the transformation temperatures hold (MPa); Dynalloy's "
        "temperature-strain curves are measured at 172 MPa",
    )
    stress_coeff_austenite_mpa_per_c: float = knob(
        13.8, "C_A, stress influence on A_s/A_f (MPa/C); Brinson 1993, Table 1 (NiTi)"
    )
    stress_coeff_martensite_mpa_per_c: float = knob(
        8.0, "C_M, stress influence on M_s/M_f (MPa/C); Brinson 1993, Table 1 (NiTi)"
    )
    max_recovery_strain: float = knob(
        0.04,
        "usable recoverable strain eps_L (-); Dynalloy: 3-5 %, 4 % for long cycle life",
    )
    austenite_modulus_gpa: float = knob(
        75.0, "Young's modulus, austenite (GPa); NiTi handbooks: 75-83 GPa"
    )
    martensite_modulus_gpa: float = knob(
        28.0, "Young's modulus, martensite (GPa); NiTi handbooks: 28-40 GPa"
    )
    rated_current_a: float = knob(
        _DEFAULT_SIZE.rated_current_a,
        "current for a ~1 s contraction (A); Dynalloy F1140: 410 mA for 0.006 in",
    )
    supply_voltage_v: float | None = knob(
        None,
        "PWM supply voltage (V); None: the voltage that drives the rated current through "
        "the hot wire, so duty 1 is the datasheet drive",
    )
    dt_s: float = knob(1e-3, "integration step (s); 1 ms is far inside the stability limit")

    def __post_init__(self) -> None:
        owner = "WireConfig"
        check_range(owner, "diameter_m", self.diameter_m, 1e-6, 1e-2)
        check_range(owner, "length_m", self.length_m, 1e-3, 10.0)
        check_range(owner, "resistance_ohm_per_m", self.resistance_ohm_per_m, 1e-3, 1e5)
        check_range(owner, "martensite_resistance_ratio", self.martensite_resistance_ratio, 0.1, 2)
        check_range(owner, "density_kg_m3", self.density_kg_m3, 1.0, 1e5)
        check_range(owner, "specific_heat_j_kgk", self.specific_heat_j_kgk, 1.0, 1e5)
        check_range(owner, "latent_heat_j_kg", self.latent_heat_j_kg, 0.0, 1e7)
        check_range(owner, "heat_transfer_w_m2k", self.heat_transfer_w_m2k, 1e-3, 1e6)
        check_range(owner, "max_recovery_strain", self.max_recovery_strain, 1e-4, 0.1)
        check_range(owner, "austenite_modulus_gpa", self.austenite_modulus_gpa, 1.0, 1e3)
        check_range(owner, "martensite_modulus_gpa", self.martensite_modulus_gpa, 1.0, 1e3)
        check_range(owner, "rated_current_a", self.rated_current_a, 1e-6, 1e3)
        check_range(owner, "dt_s", self.dt_s, 1e-7, 0.1)
        for name in ("stress_coeff_austenite_mpa_per_c", "stress_coeff_martensite_mpa_per_c"):
            check_range(owner, name, getattr(self, name), 1e-3, 1e4)
        if self.supply_voltage_v is not None:
            check_range(owner, "supply_voltage_v", self.supply_voltage_v, 0.0, 1e4)
        if not (self.austenite_start_c < self.austenite_finish_c):
            raise UserError(
                f"{owner}: austenite_start_c={self.austenite_start_c!r} must be below "
                f"austenite_finish_c={self.austenite_finish_c!r}"
            )
        if not (self.martensite_finish_c < self.martensite_start_c):
            raise UserError(
                f"{owner}: martensite_finish_c={self.martensite_finish_c!r} must be below "
                f"martensite_start_c={self.martensite_start_c!r}"
            )

    @property
    def area_m2(self) -> float:
        """Cross-section (m²)."""
        return math.pi * self.diameter_m**2 / 4.0

    @property
    def resistance_austenite_ohm(self) -> float:
        """Resistance of the whole hot wire (Ω)."""
        return self.resistance_ohm_per_m * self.length_m

    @property
    def voltage_v(self) -> float:
        """Supply voltage across the wire when the PWM is on (V)."""
        if self.supply_voltage_v is not None:
            return self.supply_voltage_v
        return self.rated_current_a * self.resistance_austenite_ohm

    @property
    def heat_capacity_j_k(self) -> float:
        """m c_p of the whole wire (J/K)."""
        return self.density_kg_m3 * self.area_m2 * self.length_m * self.specific_heat_j_kgk

    @property
    def latent_heat_j(self) -> float:
        """m Δh: heat absorbed by a full martensite → austenite change of the wire (J)."""
        return self.density_kg_m3 * self.area_m2 * self.length_m * self.latent_heat_j_kg

    @property
    def conductance_w_k(self) -> float:
        """h A_s: convective conductance of the whole wire to ambient (W/K)."""
        return self.heat_transfer_w_m2k * math.pi * self.diameter_m * self.length_m

    @property
    def time_constant_s(self) -> float:
        """Thermal time constant m c_p / (h A_s) (s), latent heat aside."""
        return self.heat_capacity_j_k / self.conductance_w_k

    def steady_temperature_c(self, duty: float, ambient_c: float) -> float:
        """Steady temperature at ``duty`` in the hot phase (°C): T_amb + D V²/(R h A_s)."""
        power = duty * self.voltage_v**2 / self.resistance_austenite_ohm
        return ambient_c + power / self.conductance_w_k


def flexinol(
    size: Literal["0.004in", "0.005in", "0.006in", "0.008in", "0.010in"] = "0.006in",
    alloy: Literal["LT", "HT"] = "HT",
    **overrides: object,
) -> WireConfig:
    """The ``WireConfig`` of a Flexinol wire from Dynalloy's tables, then ``overrides``."""
    check_choice("flexinol", "size", size, tuple(FLEXINOL_SIZES))
    check_choice("flexinol", "alloy", alloy, tuple(FLEXINOL_ALLOYS))
    row = FLEXINOL_SIZES[size]
    temps = FLEXINOL_ALLOYS[alloy]
    config = WireConfig(
        diameter_m=row.diameter_m,
        resistance_ohm_per_m=row.resistance_ohm_per_m,
        heat_transfer_w_m2k=row.heat_transfer_w_m2k,
        rated_current_a=row.rated_current_a,
        austenite_start_c=temps.austenite_start_c,
        austenite_finish_c=temps.austenite_finish_c,
        martensite_start_c=temps.martensite_start_c,
        martensite_finish_c=temps.martensite_finish_c,
    )
    return with_overrides(config, **overrides)


def _check_range_array(name: str, value: ArrayLike, low: float, high: float, what: str) -> Any:
    if isinstance(value, float | int):
        if not (low <= value <= high):  # NaN fails too
            raise UserError(f"{name}={float(value)!r} is {what} [{low:g}, {high:g}]")
        return float(value)
    arr = np.asarray(value, dtype=np.float64)
    lo, hi = float(arr.min(initial=low)), float(arr.max(initial=high))
    if not (lo >= low and hi <= high):  # NaN propagates through min/max and fails
        ok = (arr >= low) & (arr <= high)
        bad = float(arr[~ok].ravel()[0])
        raise UserError(f"{name}={bad!r} is {what} [{low:g}, {high:g}]")
    return arr


def check_duty(duty: ArrayLike) -> FloatArray | float:
    """``duty`` as a float or float array; a value outside [0, 1] or NaN raises ``UserError``."""
    return cast(
        "FloatArray | float",
        _check_range_array("duty", duty, 0.0, 1.0, "outside the allowed range"),
    )


def check_temperature(name: str, value: ArrayLike) -> FloatArray | float:
    """``value`` (°C) as a float or float array; NaN or a value outside [-100, 1000] °C
    raises ``UserError``."""
    return cast(
        "FloatArray | float",
        _check_range_array(name, value, -100.0, 1000.0, "not a temperature in"),
    )


class WireConstants(NamedTuple):
    """The step's constants of one wire configuration (plain floats: the JIT kernels read
    them as a tuple)."""

    dt: float  # integration step (s)
    heat_cap: float  # m c_p (J/K)
    latent: float  # m Δh (J)
    conductance: float  # h A_s (W/K)
    v2: float  # supply voltage squared (V²)
    r_hot: float  # austenite resistance (Ω)
    r_hot_drop: float  # R_A (1 − R_M/R_A) (Ω)
    inv_ca: float  # 1/C_A (C/MPa)
    inv_cm: float  # 1/C_M (C/MPa)
    as_ref: float  # A_s − σ_ref/C_A (C): the band start with the reference-stress shift
    mf_ref: float  # M_f − σ_ref/C_M (C)
    inv_band_a: float  # 1/(A_f − A_s) (1/K)
    inv_band_m: float  # 1/(M_s − M_f) (1/K)
    dg_scale: float  # −π/(2 (A_f − A_s))
    dh_scale: float  # π/(2 (M_s − M_f))


def wire_constants(cfg: WireConfig) -> WireConstants:
    """The ``WireConstants`` of ``cfg``."""
    band_a = cfg.austenite_finish_c - cfg.austenite_start_c
    band_m = cfg.martensite_start_c - cfg.martensite_finish_c
    r_hot = cfg.resistance_austenite_ohm
    inv_ca = 1.0 / cfg.stress_coeff_austenite_mpa_per_c
    inv_cm = 1.0 / cfg.stress_coeff_martensite_mpa_per_c
    return WireConstants(
        dt=cfg.dt_s,
        heat_cap=cfg.heat_capacity_j_k,
        latent=cfg.latent_heat_j,
        conductance=cfg.conductance_w_k,
        v2=cfg.voltage_v**2,
        r_hot=r_hot,
        r_hot_drop=r_hot * (1.0 - cfg.martensite_resistance_ratio),
        inv_ca=inv_ca,
        inv_cm=inv_cm,
        as_ref=cfg.austenite_start_c
        - cfg.reference_stress_mpa / cfg.stress_coeff_austenite_mpa_per_c,
        mf_ref=cfg.martensite_finish_c
        - cfg.reference_stress_mpa / cfg.stress_coeff_martensite_mpa_per_c,
        inv_band_a=1.0 / band_a,
        inv_band_m=1.0 / band_m,
        dg_scale=-0.5 * math.pi / band_a,
        dh_scale=0.5 * math.pi / band_m,
    )


# ---------------------------------------------------------------------- the numeric core
# Scalar functions of one wire, compiled by numba (one code path for single wires, banks
# and the hand's fused 1 kHz loop); without numba they run as plain Python, same results.


@njit(cache=True)
def major_heating(temp_c: float, stress: float, k: WireConstants) -> tuple[float, float]:
    """g_A = (1 + cos πu)/2 and dg_A/dT on the stress-shifted heating band."""
    # u = (T_eff − A_s)/(A_f − A_s), T_eff = T − (σ − σ_ref)/C_A, clipped to [0, 1]
    u = (temp_c - stress * k.inv_ca - k.as_ref) * k.inv_band_a
    c = math.cos(math.pi * min(max(u, 0.0), 1.0))
    return 0.5 + 0.5 * c, k.dg_scale * math.sqrt(max(1.0 - c * c, 0.0))


@njit(cache=True)
def major_cooling(temp_c: float, stress: float, k: WireConstants) -> tuple[float, float]:
    """h_M = (1 − cos πu)/2 (austenite fraction of the major cooling curve) and dh_M/dT."""
    # u = (T_eff − M_f)/(M_s − M_f), T_eff = T − (σ − σ_ref)/C_M, clipped to [0, 1]
    u = (temp_c - stress * k.inv_cm - k.mf_ref) * k.inv_band_m
    c = math.cos(math.pi * min(max(u, 0.0), 1.0))
    return 0.5 - 0.5 * c, k.dh_scale * math.sqrt(max(1.0 - c * c, 0.0))


@njit(cache=True)
def hysteresis_rule(
    temp_c: float,
    stress: float,
    xi: float,
    heat_scale: float,
    heat_xi: float,
    cool_scale: float,
    cool_xi: float,
    k: WireConstants,
) -> tuple[float, float, float, float, float]:
    """ξ reached at ``temp_c`` from ``xi`` on the branches through the anchors; returns
    (ξ_new, g_A, dg_A/dT, h_M, dh_M/dT) at ``temp_c``."""
    g, dg = major_heating(temp_c, stress, k)
    h, dh = major_cooling(temp_c, stress, k)
    # heating branch through its anchor, capped at the anchor's ξ; ξ only falls on it
    xi_heat = min(xi, min(heat_xi, heat_scale * g))
    # cooling branch through its anchor (austenite fraction capped at the anchor's,
    # 1 − ξ = min(1 − ξ_anchor, cool_scale · h_M)); ξ only rises on it
    xi_cool = max(xi, max(cool_xi, 1.0 - cool_scale * h))
    return (xi_heat if xi_heat < xi else xi_cool), g, dg, h, dh


@njit(cache=True)
def wire_step(
    duty: float,
    ambient_c: float,
    stress: float,
    temp: float,
    xi: float,
    heat_scale: float,
    heat_xi: float,
    cool_scale: float,
    cool_xi: float,
    slope_heat: float,
    slope_cool: float,
    k: WireConstants,
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """One ``dt`` of one wire (module notes, "Integration"). Returns the new (T, ξ,
    heat_scale, heat_xi, cool_scale, cool_xi, slope_heat, slope_cool) and the power (W)."""
    dt = k.dt
    # Joule heating from the PWM duty: P = D V² / R(ξ)
    power = duty * k.v2 / (k.r_hot - k.r_hot_drop * xi)
    # net heat flow: Joule heating minus convection to the (possibly changing) ambient
    q = power - k.conductance * (temp - ambient_c)
    # predictor: apparent heat capacity m c_p + m Δh |dξ/dT| of the branch being followed
    slope = slope_heat if q > 0.0 else slope_cool
    t_pred = temp + q * dt / (k.heat_cap - k.latent * slope)
    # hysteresis rule at the predicted temperature
    xi_rule, g, dg, h, dh = hysteresis_rule(
        t_pred, stress, xi, heat_scale, heat_xi, cool_scale, cool_xi, k
    )
    # (changes below 1e-12 are rounding, not a transformation: they leave the anchors)
    heated = xi_rule < xi - _EVENT
    cooled = xi_rule > xi + _EVENT
    # one Newton step on the implicit heat balance C (T' − T) − m Δh (ξ(T') − ξ) = Q dt,
    # along the branch that moved (slope dξ/dT ≤ 0 at T*), then ξ on that tangent
    moved_slope = heat_scale * dg if heated else (-cool_scale * dh if cooled else 0.0)
    residual = k.heat_cap * (t_pred - temp) - k.latent * (xi_rule - xi) - q * dt
    t_newton = t_pred - residual / (k.heat_cap - k.latent * moved_slope)
    xi_tangent = xi_rule + moved_slope * (t_newton - t_pred)
    xi_new = xi
    if heated:
        xi_new = min(max(xi_tangent, 0.0), xi)
    elif cooled:
        xi_new = min(max(xi_tangent, xi), 1.0)
    # corrector: the latent heat of the ξ actually reached (M → A absorbs it), so the
    # energy balance is exact
    temp_new = temp + (q * dt + k.latent * (xi_new - xi)) / k.heat_cap
    # anchors: a moving branch re-anchors the opposite one at the current point
    if heated:
        cool_scale = (1.0 - xi_new) / max(h, _TINY)
        cool_xi = xi_new
    if cooled:
        heat_scale = xi_new / max(g, _TINY)
        heat_xi = xi_new
    # branch slopes dξ/dT (≤ 0) for the next predictor; zero where off the branch
    slope_heat = heat_scale * dg if heat_scale * g >= xi_new - _EVENT else 0.0
    slope_cool = -cool_scale * dh if 1.0 - cool_scale * h <= xi_new + _EVENT else 0.0
    return (
        temp_new,
        xi_new,
        heat_scale,
        heat_xi,
        cool_scale,
        cool_xi,
        slope_heat,
        slope_cool,
        power,
    )


#: rows of the wire state matrix (n_rows, n_wires) that the kernels update in place
STATE_ROWS: tuple[str, ...] = (
    "temperature_c",
    "martensite_fraction",
    "heat_scale",
    "heat_xi",
    "cool_scale",
    "cool_xi",
    "slope_heat",
    "slope_cool",
    "energy_j",
    "power_w",
    "stress_mpa",
)


@njit(cache=True)
def wire_update(
    state: FloatArray, i: int, duty: float, ambient_c: float, stress: float, k: WireConstants
) -> None:
    """``wire_step`` of wire ``i`` of the state matrix (rows ``STATE_ROWS``), in place."""
    r = wire_step(
        duty,
        ambient_c,
        stress,
        state[0, i],
        state[1, i],
        state[2, i],
        state[3, i],
        state[4, i],
        state[5, i],
        state[6, i],
        state[7, i],
        k,
    )
    for j in range(8):
        state[j, i] = r[j]
    state[8, i] = state[8, i] + r[8] * k.dt  # energy drawn (J)
    state[9, i] = r[8]  # power of the step (W)
    state[10, i] = stress


@njit(cache=True)
def _bank_step(
    duty: FloatArray, ambient_c: FloatArray, stress: FloatArray, state: FloatArray, k: WireConstants
) -> None:
    """``wire_update`` of every wire (flat inputs), in place."""
    for i in range(duty.size):
        wire_update(state, i, duty[i], ambient_c[i], stress[i], k)


@njit(cache=True)
def _bank_rule(
    temp: FloatArray, stress: FloatArray, xi: FloatArray, anchors: FloatArray, k: WireConstants
) -> FloatArray:
    """``hysteresis_rule`` for every wire (flat inputs; ``anchors`` rows heat_scale,
    heat_xi, cool_scale, cool_xi); returns rows ξ_new, g, dg, h, dh."""
    n = temp.size
    out = np.empty((5, n))
    for i in range(n):
        r = hysteresis_rule(
            temp[i], stress[i], xi[i], anchors[0, i], anchors[1, i], anchors[2, i], anchors[3, i], k
        )
        for j in range(5):
            out[j, i] = r[j]
    return out


def _flat(value: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    """``value`` broadcast to ``shape``, as a contiguous flat float64 array."""
    return np.ascontiguousarray(np.broadcast_to(np.asarray(value, dtype=np.float64), shape)).ravel()


class _StateRow:
    """One row of ``SMAWireBank``'s state matrix, seen as an array of the bank's shape.

    Reading gives a view (in-place writes reach the state); assigning replaces the matrix
    by an updated copy, as every step does, so arrays handed out earlier keep their values.
    """

    def __init__(self, name: str) -> None:
        self.row = STATE_ROWS.index(name)

    def __get__(self, bank: SMAWireBank, owner: type | None = None) -> FloatArray:
        return bank.state[self.row].reshape(bank.shape)

    def __set__(self, bank: SMAWireBank, value: ArrayLike) -> None:
        state = bank.state.copy()
        state[self.row] = np.broadcast_to(np.asarray(value, dtype=np.float64), bank.shape).ravel()
        bank.state = state


class SMAWireBank:
    """Identical SMA wires of any array ``shape``, stepped together (float64; the numeric
    core is ``wire_step``, compiled by numba).

    State per wire: ``temperature_c`` (°C), ``martensite_fraction`` ξ (0–1), the anchors of
    the two hysteresis branches, the stress used in the last step (MPa), the electrical
    power of the last step (W) and the energy drawn since reset (J); all rows of one
    matrix ``state`` (``STATE_ROWS`` × wires) that the kernels advance.
    """

    temperature_c = _StateRow("temperature_c")
    martensite_fraction = _StateRow("martensite_fraction")
    stress_mpa = _StateRow("stress_mpa")
    power_w = _StateRow("power_w")
    energy_j = _StateRow("energy_j")
    # Heating branch: ξ = min(ξ, heat_xi, heat_scale · g_A(T_eff)); heat_xi = anchor ξ.
    _heat_scale = _StateRow("heat_scale")
    _heat_xi = _StateRow("heat_xi")
    # Cooling branch: ξ = max(ξ, cool_xi, 1 − cool_scale · h_M(T_eff)); cool_xi = anchor.
    _cool_scale = _StateRow("cool_scale")
    _cool_xi = _StateRow("cool_xi")
    # Branch slopes dξ/dT of the last rule evaluation, for the predictor's heat capacity.
    _slope_heat = _StateRow("slope_heat")
    _slope_cool = _StateRow("slope_cool")

    def __init__(
        self,
        config: WireConfig | None = None,
        shape: int | tuple[int, ...] = 1,
        *,
        ambient_c: float = 20.0,
    ) -> None:
        self.config = config if config is not None else WireConfig()
        self.shape: tuple[int, ...] = (shape,) if isinstance(shape, int) else tuple(shape)
        self.constants = wire_constants(self.config)
        self._sigma_ref = self.config.reference_stress_mpa
        n = int(np.prod(self.shape))
        self.state = np.zeros((len(STATE_ROWS), n))
        self.state[STATE_ROWS.index("martensite_fraction")] = 1.0
        self.reset(ambient_c=ambient_c)

    # ------------------------------------------------------------------ phase rule
    def phase_rule(
        self, temp_c: FloatArray, stress_mpa: FloatArray, xi: FloatArray
    ) -> tuple[FloatArray, ...]:
        """ξ reached at ``temp_c`` from the current ``xi`` and anchors (state unchanged).

        Returns (ξ_new, g_A, dg_A/dT, h_M, dh_M/dT) at ``temp_c``, each of ``shape``.
        """
        out = _bank_rule(
            _flat(temp_c, self.shape),
            _flat(stress_mpa, self.shape),
            _flat(xi, self.shape),
            self.state[2:6],  # heat_scale, heat_xi, cool_scale, cool_xi
            self.constants,
        )
        return tuple(row.reshape(self.shape) for row in out)

    # ------------------------------------------------------------------ public API
    def reset(
        self,
        *,
        ambient_c: ArrayLike = 20.0,
        martensite_fraction: ArrayLike = 1.0,
        stress_mpa: ArrayLike | None = None,
        mask: NDArray[np.bool_] | None = None,
    ) -> None:
        """Put wires (all, or those in ``mask``) at rest: temperature = ambient (°C), the
        given martensite fraction (default fully martensitic), both branch anchors there."""
        temp = np.broadcast_to(check_temperature("ambient_c", ambient_c), self.shape)
        xi = np.broadcast_to(np.asarray(martensite_fraction, dtype=np.float64), self.shape)
        if not bool(np.all((xi >= 0.0) & (xi <= 1.0))):
            raise UserError("martensite_fraction must lie in [0, 1]")
        sigma = np.broadcast_to(
            np.asarray(self._sigma_ref if stress_mpa is None else stress_mpa, dtype=np.float64),
            self.shape,
        )
        sel = np.ones(self.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        self.temperature_c[sel] = temp[sel]
        self.martensite_fraction[sel] = xi[sel]
        self.stress_mpa[sel] = sigma[sel]
        self.power_w[sel] = 0.0
        self.energy_j[sel] = 0.0
        _, g, dg, h, dh = self.phase_rule(
            self.temperature_c, self.stress_mpa, self.martensite_fraction
        )
        # both branch anchors at the current point (ξ, T) of the selected wires
        xi = self.martensite_fraction
        self._heat_scale[sel] = (xi / np.maximum(g, _TINY))[sel]
        self._cool_scale[sel] = ((1.0 - xi) / np.maximum(h, _TINY))[sel]
        self._heat_xi[sel] = xi[sel]
        self._cool_xi[sel] = xi[sel]
        self._slope_heat[sel] = (self._heat_scale * dg)[sel]
        self._slope_cool[sel] = (-self._cool_scale * dh)[sel]

    @property
    def recovered_strain(self) -> FloatArray:
        """Strain recovered by the shape-memory effect, ε_L (1 − ξ) (-)."""
        return self.config.max_recovery_strain * (1.0 - self.martensite_fraction)

    @property
    def modulus_pa(self) -> FloatArray:
        """Young's modulus of the phase mixture, ξ E_M + (1 − ξ) E_A (Pa)."""
        cfg = self.config
        e_m, e_a = cfg.martensite_modulus_gpa * 1e9, cfg.austenite_modulus_gpa * 1e9
        return e_a + (e_m - e_a) * self.martensite_fraction

    @property
    def resistance_ohm(self) -> FloatArray:
        """Electrical resistance of each wire in its present phase mixture (Ω)."""
        k = self.constants
        return k.r_hot - k.r_hot_drop * self.martensite_fraction

    def step(
        self,
        duty: ArrayLike,
        ambient_c: ArrayLike,
        stress_mpa: ArrayLike | None = None,
    ) -> FloatArray:
        """Advance every wire by ``dt_s``; return the martensite fraction ξ (view, shape).

        ``duty``: PWM duty ratio 0–1 (broadcast to ``shape``); ``ambient_c``: ambient
        temperature (°C), may change at every step; ``stress_mpa``: tensile stress in the
        wire (MPa), default the reference stress (a wire under the datasheet's 172 MPa).
        """
        duty_arr = check_duty(duty)
        amb = check_temperature("ambient_c", ambient_c)
        sigma = self._sigma_ref if stress_mpa is None else stress_mpa
        state = self.state.copy()  # arrays handed out before keep their values
        _bank_step(
            _flat(duty_arr, self.shape),
            _flat(amb, self.shape),
            _flat(sigma, self.shape),
            state,
            self.constants,
        )
        self.state = state
        return self.martensite_fraction

    def get_state(self) -> dict[str, FloatArray]:
        """A copy of the complete state (arrays only: fits a safetensors checkpoint)."""
        return {
            "temperature_c": self.temperature_c.copy(),
            "martensite_fraction": self.martensite_fraction.copy(),
            "stress_mpa": self.stress_mpa.copy(),
            "power_w": self.power_w.copy(),
            "energy_j": self.energy_j.copy(),
            "heat_scale": self._heat_scale.copy(),
            "heat_xi": self._heat_xi.copy(),
            "cool_scale": self._cool_scale.copy(),
            "cool_xi": self._cool_xi.copy(),
            "slope_heat": self._slope_heat.copy(),
            "slope_cool": self._slope_cool.copy(),
        }

    def set_state(self, state: dict[str, FloatArray]) -> None:
        """Restore a state from ``get_state`` (same shape)."""
        for key in ("temperature_c", "martensite_fraction", "stress_mpa", "power_w", "energy_j"):
            setattr(self, key, np.array(state[key], dtype=np.float64).reshape(self.shape))
        for key in ("heat_scale", "heat_xi", "cool_scale", "cool_xi", "slope_heat", "slope_cool"):
            value = np.array(state[key], dtype=np.float64).reshape(self.shape)
            setattr(self, f"_{key}", value)


def contraction_time_s(
    config: WireConfig,
    *,
    current_a: float | None = None,
    ambient_c: float = 20.0,
    stress_mpa: float | None = None,
    done_fraction: float = 0.125,
    max_time_s: float = 20.0,
) -> float:
    """Time (s) from power-on until ξ ≤ ``done_fraction`` for a cold wire under constant
    stress (default the reference 172 MPa) driven at ``current_a`` (default the rated
    current, as a voltage that drives it through the hot wire).

    ``done_fraction`` = 0.125 leaves the last 0.5 % of a 4 % stroke unused, as Dynalloy's
    figures do. Returns ``inf`` when the wire never gets there within ``max_time_s``.
    """
    current = config.rated_current_a if current_a is None else current_a
    voltage = current * config.resistance_austenite_ohm
    wire = SMAWireBank(with_overrides(config, supply_voltage_v=voltage), 1, ambient_c=ambient_c)
    for k in range(round(max_time_s / config.dt_s)):
        if wire.step(1.0, ambient_c, stress_mpa)[0] <= done_fraction:
            return (k + 1) * config.dt_s
    return math.inf


def relaxation_time_s(
    config: WireConfig,
    *,
    ambient_c: float = 20.0,
    stress_mpa: float | None = None,
    start_fraction: float = 0.125,
    done_fraction: float = 0.875,
    max_time_s: float = 60.0,
) -> float:
    """Cooling (relaxation) time (s) in still air: heat a cold wire at the rated drive until
    ξ ≤ ``start_fraction``, switch off, and time until ξ ≥ ``done_fraction`` (again the
    last 0.5 % of a 4 % stroke unused). Returns ``inf`` when it never relaxes."""
    wire = SMAWireBank(config, 1, ambient_c=ambient_c)
    for _ in range(round(max_time_s / config.dt_s)):
        if wire.step(1.0, ambient_c, stress_mpa)[0] <= start_fraction:
            break
    else:
        return math.inf
    for k in range(round(max_time_s / config.dt_s)):
        if wire.step(0.0, ambient_c, stress_mpa)[0] >= done_fraction:
            return (k + 1) * config.dt_s
    return math.inf
