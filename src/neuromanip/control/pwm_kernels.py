"""The per-tick arithmetic of the two-duty PWM controller
(``pwm.controller.PWMController.step``) as numba-compiled loops over the (batch,
n_actuators) wires.

``PWMController.step`` runs at 50 Hz for every hand; its element-wise part — which wires
settled, crept, drooped or started to move, the duty, the pulse bookkeeping and the thermal
observer — costs ~60 numpy calls on arrays of 8 numbers, more than the 1 kHz thermal model
of the hand. Here it is two compiled passes; the events they flag (learning, new hold
duties, re-planning) stay in ``pwm/controller.py`` with the networks. Same formulas, same
order, IEEE arithmetic (no fast-math): the results equal the numpy expressions they replace
(tests/test_pwm_controller.py).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.jit import njit

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: flags returned by ``tick_masks``
SETTLED_NEW, HOLD_EVENT, ONSET = 1, 2, 4


@njit(cache=True)
def observer_scalar(
    z: float,
    duty: float,
    prev_angle: float,
    angle: float,
    alpha: float,
    resistance_drop: float,
    latent_duty: float,
    span_rad: float,
) -> float:
    """One control period of the thermal observer of one wire (``pwm.observer`` notes):
    z ← max(z + α (D/(1 − r ξ̂_prev) − z) + κ (ξ̂_now − ξ̂_prev), 0), ξ̂ = 1 − clip(θ/span)."""
    xi_prev = 1.0 - min(max(prev_angle / span_rad, 0.0), 1.0)
    xi_now = 1.0 - min(max(angle / span_rad, 0.0), 1.0)
    # the mean power of the period over the hot wire's, then the first-order lag
    heating = duty / (1.0 - resistance_drop * xi_prev)
    # the latent heat: absorbed while ξ falls (the joint flexes), released while it rises
    return max(z + alpha * (heating - z) + latent_duty * (xi_now - xi_prev), 0.0)


@njit(cache=True)
def observer_array(
    z: FloatArray,
    duty: FloatArray,
    prev_angle: FloatArray,
    angle: FloatArray,
    alpha: float,
    resistance_drop: float,
    latent_duty: float,
    span_rad: float,
) -> FloatArray:
    """``observer_scalar`` for every wire (2-D arrays of one shape); a new array."""
    out = np.empty_like(z)
    for b in range(z.shape[0]):
        for a in range(z.shape[1]):
            out[b, a] = observer_scalar(
                z[b, a],
                duty[b, a],
                prev_angle[b, a],
                angle[b, a],
                alpha,
                resistance_drop,
                latent_duty,
                span_rad,
            )
    return out


@njit(cache=True)
def tick_masks(
    angles: FloatArray,
    reference: FloatArray,
    lower_limit: FloatArray,
    remaining_s: FloatArray,
    since_end_s: FloatArray,
    settle_s: float,
    learned: BoolArray,
    settled_angle: FloatArray,
    drift_rad: float,
    onset_seen: BoolArray,
    start_angle: FloatArray,
    direction: IntArray,
    onset_rad: float,
    settled: BoolArray,
    new_settled: BoolArray,
    creep: BoolArray,
    droop: BoolArray,
    onset: BoolArray,
) -> int:
    """Step 1–4's masks of ``PWMController.step`` (written into the last five arrays):

    settled = pulse over ∧ settle time passed ∧ active; new_settled = settled ∧ not yet
    learned; creep / droop = settled ∧ the angle moved more than ±``drift_rad`` since it
    settled; onset = pulse running ∧ no onset seen ∧ moved ``onset_rad`` in its direction.
    Returns the flags (``SETTLED_NEW | HOLD_EVENT | ONSET``) of the masks with any entry.
    """
    flags = 0
    for b in range(angles.shape[0]):
        for a in range(angles.shape[1]):
            active = reference[b, a] > lower_limit[a]
            s = remaining_s[b, a] <= 0.0 and since_end_s[b, a] >= settle_s and active
            settled[b, a] = s
            new_settled[b, a] = s and not learned[b, a]
            drift = angles[b, a] - settled_angle[b, a] if s else 0.0
            creep[b, a] = drift > drift_rad
            droop[b, a] = drift < -drift_rad
            onset[b, a] = (
                remaining_s[b, a] > 0.0
                and not onset_seen[b, a]
                and (angles[b, a] - start_angle[b, a]) * direction[b, a] > onset_rad
            )
            if new_settled[b, a]:
                flags |= SETTLED_NEW
            if creep[b, a] or droop[b, a]:
                flags |= HOLD_EVENT
            if onset[b, a]:
                flags |= ONSET
    return flags


@njit(cache=True)
def tick_duty(
    angles: FloatArray,
    reference: FloatArray,
    lower_limit: FloatArray,
    direction: IntArray,
    hold_duty: FloatArray,
    remaining_s: FloatArray,
    pulse_s: FloatArray,
    since_end_s: FloatArray,
    z: FloatArray,
    prev_angle: FloatArray,
    period_s: float,
    move_duty: FloatArray,
    stage: IntArray,
    approach_z: FloatArray,
    approach_duty: FloatArray,
    alpha: float,
    resistance_drop: float,
    latent_duty: float,
    span_rad: float,
) -> FloatArray:
    """Steps 5–6 of ``PWMController.step``, in place on the pulse bookkeeping, ``z``,
    ``prev_angle``, ``stage`` and ``move_duty``; returns the duty.

    The move's duty ``move_duty`` (per wire: the move duty up, off down) for the pulse, the
    hold duty after it; the last period of a pulse mixes them in proportion (``frac`` of
    the period left); a wire at rest is off. An onset-gated move in stage 1 (heating or
    cooling towards its edge) whose observer z has reached ``approach_z`` (in the move's
    direction) enters stage 2: its duty becomes ``approach_duty``.
    """
    duty = np.empty_like(angles)
    for b in range(angles.shape[0]):
        for a in range(angles.shape[1]):
            rem = remaining_s[b, a]
            moving = rem > 0.0
            if stage[b, a] == 1 and direction[b, a] * (z[b, a] - approach_z[b, a]) >= 0.0:
                stage[b, a] = 2
                move_duty[b, a] = approach_duty[b, a]
            frac = min(max(rem / period_s, 0.0), 1.0)
            move = move_duty[b, a]
            hold = hold_duty[b, a]
            d = frac * move + (1.0 - frac) * hold if moving else hold
            if not (reference[b, a] > lower_limit[a] or moving):
                d = 0.0
            duty[b, a] = d
            used = min(rem, period_s)
            if moving:
                pulse_s[b, a] = pulse_s[b, a] + used
                since_end_s[b, a] = period_s - used
            else:
                since_end_s[b, a] = since_end_s[b, a] + period_s
            remaining_s[b, a] = max(rem - period_s, 0.0)
            z[b, a] = observer_scalar(
                z[b, a],
                d,
                prev_angle[b, a],
                angles[b, a],
                alpha,
                resistance_drop,
                latent_duty,
                span_rad,
            )
            prev_angle[b, a] = angles[b, a]
    return duty
