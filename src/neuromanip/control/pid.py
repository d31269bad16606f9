"""The PID baseline for the SMA hand (seed 002, section 5 comparison asked by the issue).

``PIDController`` — a PID law on the PWM duty at the 50 Hz control rate, with a constant
feed-forward duty, derivative on the measured angle (no kick on a reference step) and
conditional integration (the integral is frozen while the duty is saturated and the error
would drive it further: no wind-up). The integral is the only adaptation: it absorbs an
ambient change by itself. Gains: see ``PIDConfig``. It follows the ``pwm.Controller``
protocol and runs in ``pwm.run_control``.

Light: numpy only (the CLI reads ``PIDConfig`` for ``--help``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from neuromanip.config import Knobs, knob
from neuromanip.control.actuators import actuator_setup, check_angles, check_reference
from neuromanip.control.pwm.config import DEG, FloatArray


@dataclasses.dataclass(frozen=True)
class PIDConfig(Knobs):
    """PID on the duty. Gains per degree of error, chosen on the Fig. 11 staircase (two at
    20 C, one at 30 C, 2 hands): kp in {0.006, 0.01, 0.015}, ki in {0.0015, 0.003}, kd 0 —
    kp 0.015, ki 0.003 gave the lowest rms error with the shortest settling (0.6 s); no
    setting kept every step within 1 deg (the hysteresis makes the loop hunt)."""

    control_period_s: float = knob(0.02, "control period (s): 50 Hz", range=(1e-3, 1.0))
    feedforward_duty: float = knob(
        0.3,
        "constant duty added to the PID output (0-1): the middle of the hold window",
        range=(0.0, 1.0),
    )
    kp_per_deg: float = knob(0.015, "proportional gain (duty per deg of error)", range=(0.0, 10.0))
    ki_per_deg_s: float = knob(0.003, "integral gain (duty per deg s)", range=(0.0, 10.0))
    kd_per_deg_per_s: float = knob(
        0.0, "derivative gain on the measured angle (duty per deg/s)", range=(0.0, 10.0)
    )


class PIDController:
    """``batch`` × ``n_actuators`` PID loops on the duty (``pwm.Controller`` protocol).

    A reference at the lower limit (0) is the rest position: duty 0, integral reset.
    """

    def __init__(
        self,
        config: PIDConfig | None = None,
        *,
        batch: int = 1,
        n_actuators: int = 8,
        limits_rad: ArrayLike | None = None,
        actuator_names: Sequence[str] | None = None,
    ) -> None:
        self.config = config if config is not None else PIDConfig()
        setup = actuator_setup(
            batch, n_actuators, limits_rad, actuator_names, default_upper_rad=math.radians(100.0)
        )
        self.batch, self.n_actuators = batch, n_actuators
        self.shape, self.limits_rad, self.actuator_names = setup
        self.reset()

    def reset(self) -> None:
        """Zero references, integrals and the last angle."""
        self.reference_rad = np.zeros(self.shape)
        self.integral_deg_s = np.zeros(self.shape)
        self.prev_angle_rad = np.full(self.shape, np.nan)
        self.moves = np.zeros(self.shape, dtype=np.int64)

    def set_reference(self, reference_rad: ArrayLike, angles_rad: FloatArray) -> None:
        """New references (rad, within the joint limits)."""
        ref = check_reference(reference_rad, self.limits_rad, self.shape, self.actuator_names)
        check_angles("angles_rad", angles_rad, self.shape)
        changed = ref != self.reference_rad
        self.moves[changed] += 1
        self.reference_rad = ref
        rest = ref <= self.limits_rad[:, 0]
        self.integral_deg_s[rest] = 0.0

    def step(self, angles_rad: FloatArray) -> FloatArray:
        """Duty for the next period: ff + kp e + ki ∫e − kd dθ/dt, clipped to [0, 1]."""
        cfg = self.config
        angles = check_angles("angles_rad", angles_rad, self.shape)
        err_deg = (self.reference_rad - angles) / DEG
        prev = np.where(np.isnan(self.prev_angle_rad), angles, self.prev_angle_rad)
        rate_deg_s = (angles - prev) / DEG / cfg.control_period_s
        self.prev_angle_rad = angles
        raw = (
            cfg.feedforward_duty
            + cfg.kp_per_deg * err_deg
            + cfg.ki_per_deg_s * self.integral_deg_s
            - cfg.kd_per_deg_per_s * rate_deg_s
        )
        # conditional integration: not while saturated in the direction of the error
        saturated = ((raw >= 1.0) & (err_deg > 0)) | ((raw <= 0.0) & (err_deg < 0))
        self.integral_deg_s = np.where(
            saturated, self.integral_deg_s, self.integral_deg_s + err_deg * cfg.control_period_s
        )
        rest = self.reference_rad <= self.limits_rad[:, 0]
        return np.where(rest, 0.0, np.clip(raw, 0.0, 1.0))
