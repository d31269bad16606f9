"""The seed's PWM controller (``control.pwm.PWMController``) as a policy of
``neuromanip/SMAHand-v0``: the classical peer of an RL agent on the same env.

``PWMPolicy(env)()`` is the duty for the next step. It reads the env's float64 view of
what the observation shows (``measured_angles_rad``, ``reference_rad``, ``segment_start``)
rather than the float32 observation, and gives the controller a new reference at each
protocol segment's first step, as ``control.pwm.run_control`` does: through the env, the
controller produces exactly the duties and angles it produces under ``run_control``
(``tests/test_sma_env.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.control.pwm.config import PWMConfig
from neuromanip.control.pwm.controller import PWMController
from neuromanip.envs.sma_hand import SMAHandEnv
from neuromanip.errors import UserError


class PWMPolicy:
    """Drive an ``SMAHandEnv`` (or a wrapper of one) with a ``PWMController``.

    ``controller``: a controller for one hand of the env's actuators (default: a new one
    from ``config``, networks from the physical prior, learning on). Call ``reset()`` with
    each ``env.reset()`` (the controller forgets its moves, keeps its networks).
    """

    def __init__(
        self,
        env: Any,
        controller: PWMController | None = None,
        *,
        config: PWMConfig | None = None,
    ) -> None:
        inner = env.unwrapped
        if not isinstance(inner, SMAHandEnv):
            raise UserError(f"PWMPolicy drives an SMAHandEnv, not {type(inner).__name__}")
        self.env = inner
        if controller is None:
            controller = PWMController(
                config,
                batch=1,
                n_actuators=inner.n_actuators,
                limits_rad=inner.limits_rad,
                actuator_names=inner.hand.actuator_names,
            )
        if controller.batch != 1 or controller.n_actuators != inner.n_actuators:
            raise UserError("PWMPolicy: the controller must drive one hand of the env's wires")
        period = controller.config.control_period_s
        if abs(period - inner.config.control_period_s) > 1e-12:
            raise UserError(
                f"PWMPolicy: the controller's period {period} s differs from the env's "
                f"{inner.config.control_period_s} s"
            )
        self.controller = controller

    def reset(self) -> None:
        """Forget the moves in progress (a new episode); the networks stay."""
        self.controller.reset()

    def __call__(self, observation: Any = None) -> NDArray[np.float64]:
        """The duties (0–1) for the env's next step, (n_actuators,)."""
        env = self.env
        angles = env.measured_angles_rad[None, :]
        if env.segment_start:
            self.controller.set_reference(env.reference_rad[None, :], angles)
        return np.asarray(self.controller.step(angles), dtype=np.float64)[0]
