"""Shape-memory-alloy actuator wire: Joule heating, convection, latent heat and hysteretic
phase kinetics (seed 002, section 2 and 5; Liang and Rogers 1990): ``SMAWireBank``, wires
of any array shape stepped together, and the datasheet validations ``contraction_time_s``
and ``relaxation_time_s``.

The wire's constants and their datasheet sources are in ``neuromanip.sim.sma.datasheet``
(``WireConfig``, ``flexinol``), the model and its integration with the compiled scalar
kernels in ``neuromanip.sim.sma.wire_kernels``; their names stay importable from here.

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

import math
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.config import with_overrides
from neuromanip.errors import UserError
from neuromanip.sim.sma.datasheet import (
    FLEXINOL_ALLOYS,
    FLEXINOL_SIZES,
    FlexinolAlloy,
    FlexinolSize,
    WireConfig,
    flexinol,
)
from neuromanip.sim.sma.wire_kernels import (
    STATE_ROWS,
    TINY,
    WireConstants,
    bank_rule,
    bank_step,
    hysteresis_rule,
    major_cooling,
    major_heating,
    wire_constants,
    wire_step,
    wire_update,
)

__all__ = [
    "FLEXINOL_ALLOYS",
    "FLEXINOL_SIZES",
    "STATE_ROWS",
    "FlexinolAlloy",
    "FlexinolSize",
    "SMAWireBank",
    "WireConfig",
    "WireConstants",
    "check_duty",
    "check_temperature",
    "contraction_time_s",
    "flexinol",
    "hysteresis_rule",
    "major_cooling",
    "major_heating",
    "relaxation_time_s",
    "wire_constants",
    "wire_step",
    "wire_update",
]

FloatArray = NDArray[np.float64]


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
        out = bank_rule(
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
        self._heat_scale[sel] = (xi / np.maximum(g, TINY))[sel]
        self._cool_scale[sel] = ((1.0 - xi) / np.maximum(h, TINY))[sel]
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
        bank_step(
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
