"""Baselines for the SMA hand (seed 002, section 5 comparison asked by the issue).

* ``PIDController`` — a PID law on the PWM duty (``control.pid``; re-exported here).
* The plain-MLP controller is the two-duty PWM controller with its generalised networks
  replaced by one-hidden-layer tanh MLPs of similar parameter count, trained online by SGD
  on the same samples: ``mlp_controller()`` (``PWMConfig(network="mlp")``).

Both follow the ``pwm.Controller`` protocol and run in ``pwm.run_control``.
"""

from __future__ import annotations

from collections.abc import Sequence

from numpy.typing import ArrayLike

from neuromanip.config import with_overrides
from neuromanip.control.pid import PIDConfig as PIDConfig
from neuromanip.control.pid import PIDController as PIDController
from neuromanip.control.pwm.config import PWMConfig
from neuromanip.control.pwm.controller import PWMController


def mlp_controller(
    config: PWMConfig | None = None,
    *,
    batch: int = 1,
    n_actuators: int = 8,
    limits_rad: ArrayLike | None = None,
    actuator_names: Sequence[str] | None = None,
) -> PWMController:
    """The two-duty PWM controller with plain MLPs in place of the generalised networks."""
    cfg = with_overrides(config if config is not None else PWMConfig(), network="mlp")
    return PWMController(
        cfg,
        batch=batch,
        n_actuators=n_actuators,
        limits_rad=limits_rad,
        actuator_names=actuator_names,
    )
