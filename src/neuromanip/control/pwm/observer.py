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

from neuromanip.control.pwm.config import DEG, FloatArray, PWMConfig, onset_delay_s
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
    """(α = 1 − e^{−Δt/τ}, r, κ, θ_span rad): the observer's constants of ``config``;
    with ``observer=False`` (the ablation) α = 1 and κ = 0: z is the steady state of the
    duty applied."""
    span = config.transformation_span_deg * DEG
    if not config.observer:
        return 1.0, config.resistance_drop, 0.0, span
    alpha = 1.0 - math.exp(-config.control_period_s / config.time_constant_s)
    return alpha, config.resistance_drop, config.latent_duty, span


def heating_rate(
    config: PWMConfig, z: FloatArray, duty: FloatArray, angle_rad: FloatArray
) -> FloatArray:
    """The observer's dz/dt (duty units per s) at ``z`` under ``duty``: (D/(1 − r ξ̂) − z)/τ
    (the heat balance of the first-order lag above, before the latent heat)."""
    xi = 1.0 - clip01(np.asarray(angle_rad) / (config.transformation_span_deg * DEG))
    heating = np.asarray(duty) / (1.0 - config.resistance_drop * xi)
    return (heating - np.asarray(z)) / config.time_constant_s


def derived_onset_lag(
    config: PWMConfig,
    z: FloatArray,
    duty: FloatArray,
    angle_rad: FloatArray,
    travel_rad: FloatArray | float = 0.0,
) -> FloatArray:
    """How far z has moved since the true onset when the controller sees it (duty units,
    ≥ 0): the heat for the ``travel_rad`` the joint moved to the onset threshold (the
    transformation width plus the latent heat per ``transformation_span_deg``), plus
    |dz/dt| of the observer (``heating_rate``) times ``onset_delay_s`` (the joint's lag,
    the sensor's delay, the median filter's). With ``config.onset_lag`` set, that number."""
    if config.onset_lag is not None:
        return np.full(np.shape(z), config.onset_lag)
    z_per_rad = (config.transformation_width + config.latent_duty) / (
        config.transformation_span_deg * DEG
    )
    travel = np.abs(np.asarray(travel_rad, dtype=np.float64)) * z_per_rad
    delay = np.abs(heating_rate(config, z, duty, angle_rad)) * onset_delay_s(config)
    return travel + delay
