"""The thermal observer of the PWM controller: the wire's temperature above ambient in
units of "duty of a hot wire", estimated from the duty applied and datasheet constants.

A first-order lag with the wire's time constant, the martensite's lower resistance (more
power at the same voltage) and the latent heat taken or given while the angle changes:

    z ← z + (1 − e^{−Δt/τ}) (D / (1 − r ξ̂) − z) + κ Δξ̂,   ξ̂ = 1 − θ / θ_span

(tests/test_pwm_controller.py checks it against the simulated wire to ~1 K). The per-wire
arithmetic is the compiled ``pwm_kernels.observer_array``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from neuromanip.control.pwm.config import DEG, FloatArray, PWMConfig
from neuromanip.control.pwm_kernels import observer_array

if TYPE_CHECKING:
    from neuromanip.sim.sma.wire import WireConfig


def clip01(x: FloatArray) -> FloatArray:
    """``x`` clipped to [0, 1] (as ``np.clip``, at a fraction of its call overhead)."""
    return np.minimum(np.maximum(x, 0.0), 1.0)


def observer_constants(wire: WireConfig) -> dict[str, float]:
    """The observer's constants derived from a wire's datasheet values.

    ``time_constant_s`` = m c_p / (h A_s); ``resistance_drop`` r = 1 − R_M/R_A;
    ``latent_duty`` κ = m Δh / (m c_p ΔT₁) with ΔT₁ = V²/(R_A h A_s) the steady temperature
    rise of the hot wire per unit duty: the latent heat of a full transformation, in duty.
    """
    rise_per_duty = wire.voltage_v**2 / wire.resistance_austenite_ohm / wire.conductance_w_k
    return {
        "time_constant_s": wire.time_constant_s,
        "resistance_drop": 1.0 - wire.martensite_resistance_ratio,
        "latent_duty": wire.latent_heat_j / (wire.heat_capacity_j_k * rise_per_duty),
        "rise_per_duty_k": rise_per_duty,
    }


def observer_update(
    config: PWMConfig,
    z: FloatArray,
    duty: FloatArray,
    prev_angle_rad: FloatArray,
    angle_rad: FloatArray,
) -> FloatArray:
    """One control period of the thermal observer (module notes): z in duty units of a hot
    wire, i.e. (T_wire − T_ambient) / ΔT₁ with ΔT₁ from ``observer_constants``."""
    arrays = np.broadcast_arrays(
        *(np.asarray(v, dtype=np.float64) for v in (z, duty, prev_angle_rad, angle_rad))
    )
    z2, duty2, prev2, now2 = (np.ascontiguousarray(v).reshape(1, -1) for v in arrays)
    out = observer_array(z2, duty2, prev2, now2, *observer_args(config))
    return out.reshape(arrays[0].shape)


def observer_args(config: PWMConfig) -> tuple[float, float, float, float]:
    """(α = 1 − e^{−Δt/τ}, r, κ, θ_span rad): the observer's constants of ``config``."""
    alpha = 1.0 - math.exp(-config.control_period_s / config.time_constant_s)
    span = config.transformation_span_deg * DEG
    return alpha, config.resistance_drop, config.latent_duty, span
