"""Dynalloy's Flexinol actuator wire as data: the datasheet's sizes and alloys, each value
with its source, and ``WireConfig``, one wire's constants (light: no numba import).

Defaults: Dynalloy Flexinol 0.006 in (0.15 mm) "HT" (90 °C) wire, 0.2 m long. Each constant's
source is given beside it in ``WireConfig`` and in ``FLEXINOL_SIZES`` / ``FLEXINOL_ALLOYS``;
``flexinol()`` builds the configuration of another size or alloy from those tables. The wire
model that uses them is ``neuromanip.sim.sma.wire``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal, NamedTuple

from neuromanip.config import Knobs, check_choice, knob, with_overrides
from neuromanip.errors import UserError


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
class WireConfig(Knobs):
    """One SMA wire. Defaults: Dynalloy Flexinol 0.006 in (0.15 mm) HT, 0.2 m long."""

    diameter_m: float = knob(
        _DEFAULT_SIZE.diameter_m,
        "wire diameter (m); Flexinol 0.006 in = 0.1524 mm",
        range=(1e-6, 1e-2),
    )
    length_m: float = knob(
        0.2,
        "wire length when cold and stretched (m); 4 % of 0.2 m = 8 mm of tendon stroke, "
        "enough for 100 deg of a finger joint on a 4 mm moment arm",
        range=(1e-3, 10.0),
    )
    resistance_ohm_per_m: float = knob(
        _DEFAULT_SIZE.resistance_ohm_per_m,
        "electrical resistance of the hot (austenite) wire (ohm/m); Dynalloy F1140: 55 ohm/m",
        range=(1e-3, 1e5),
    )
    martensite_resistance_ratio: float = knob(
        0.8,
        "martensite/austenite resistivity (-); Dynalloy F1140: 80/100 micro-ohm cm",
        range=(0.1, 2),
    )
    density_kg_m3: float = knob(
        6450.0, "NiTi density (kg/m^3); Dynalloy F1140: 6.45 g/cm^3", range=(1.0, 1e5)
    )
    specific_heat_j_kgk: float = knob(
        837.0, "specific heat (J/(kg K)); Dynalloy F1140: 0.2 cal/(g C)", range=(1.0, 1e5)
    )
    latent_heat_j_kg: float = knob(
        24_200.0,
        "latent heat of transformation (J/kg); Dynalloy F1140: 5.78 cal/g",
        range=(0.0, 1e7),
    )
    heat_transfer_w_m2k: float = knob(
        _DEFAULT_SIZE.heat_transfer_w_m2k,
        "still-air convection coefficient (W/(m^2 K)); calibrated to the datasheet HT "
        "relaxation time (1.7 s for 0.006 in), see FLEXINOL_SIZES",
        range=(1e-3, 1e6),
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
        13.8,
        "C_A, stress influence on A_s/A_f (MPa/C); Brinson 1993, Table 1 (NiTi)",
        range=(1e-3, 1e4),
    )
    stress_coeff_martensite_mpa_per_c: float = knob(
        8.0,
        "C_M, stress influence on M_s/M_f (MPa/C); Brinson 1993, Table 1 (NiTi)",
        range=(1e-3, 1e4),
    )
    max_recovery_strain: float = knob(
        0.04,
        "usable recoverable strain eps_L (-); Dynalloy: 3-5 %, 4 % for long cycle life",
        range=(1e-4, 0.1),
    )
    austenite_modulus_gpa: float = knob(
        75.0, "Young's modulus, austenite (GPa); NiTi handbooks: 75-83 GPa", range=(1.0, 1e3)
    )
    martensite_modulus_gpa: float = knob(
        28.0, "Young's modulus, martensite (GPa); NiTi handbooks: 28-40 GPa", range=(1.0, 1e3)
    )
    rated_current_a: float = knob(
        _DEFAULT_SIZE.rated_current_a,
        "current for a ~1 s contraction (A); Dynalloy F1140: 410 mA for 0.006 in",
        range=(1e-6, 1e3),
    )
    supply_voltage_v: float | None = knob(
        None,
        "PWM supply voltage (V); None: the voltage that drives the rated current through "
        "the hot wire, so duty 1 is the datasheet drive",
        range=(0.0, 1e4),
    )
    dt_s: float = knob(
        1e-3, "integration step (s); 1 ms is far inside the stability limit", range=(1e-7, 0.1)
    )

    def check(self) -> None:
        """Each transformation band has its start below its finish."""
        owner = "WireConfig"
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
