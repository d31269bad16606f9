"""A saved SMA controller as a policy: the networks of the seed's two-duty PWM controller
(seed 002, section 5), loaded into a ``PWMController`` for a hand and wrapped as a callable
(reference angles, measured angles) -> PWM duty per wire, one call per 50 Hz tick.

The checkpoints are the SMA study's (``neuromanip sma`` run folder,
``checkpoints/<phase>.safetensors``, written by ``studies.sma.bench.Bench.save_controller``,
kind ``sma-pwm-controller``): the controller's ``PWMConfig`` in the metadata, the timing
and edge networks as tensors. The hand (its actuators and joint limits) is the one given,
else the run folder's ``config.json`` ``hand`` beside ``checkpoints/``, else the default
``HandConfig()``.

Each call passes the reference on (``set_reference``: a changed reference starts a move,
an unchanged one changes nothing) and runs one control period (``step``), as
``control.pwm.loop.run_control`` does; the controller keeps learning (Eq. 10) unless
``policy.controller.use_networks(learning=False)``. ``policy.controller`` is the
``PWMController`` itself (for ``run_control``); ``policy.duty`` is the tele slave's
``DutyController`` call (without the slave adapter's reference thinning); ``policy.act``
maps an observation of ``neuromanip/SMAHand-v0`` (angles, references) to its action.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.control.pwm.config import PWMConfig
from neuromanip.control.pwm.controller import PWMController
from neuromanip.errors import UserError
from neuromanip.rl.config_json import config_from_json
from neuromanip.rl.kinds import SMA_CONTROLLER_KIND
from neuromanip.runs import load_checkpoint
from neuromanip.sim.sma.hand import HandConfig, SMAHand

FloatArray = NDArray[np.float64]


class SMAControllerPolicy:
    """A ``PWMController`` as a callable: (reference_rad, measured_rad) -> duty (0–1)."""

    def __init__(self, controller: PWMController, name: str = "sma-pwm") -> None:
        self.controller = controller
        self.name = name

    @property
    def config(self) -> PWMConfig:
        """The controller's configuration (its control period included)."""
        return self.controller.config

    def reset(self) -> None:
        """Hands at rest, wires cold; the networks keep what they learnt."""
        self.controller.reset()

    def __call__(self, reference_rad: ArrayLike, measured_rad: ArrayLike) -> FloatArray:
        """One control period: duty per wire for the references and measured angles (rad).

        Arrays of shape (n_actuators,) for a controller of batch 1, else
        (batch, n_actuators); the duty has the shape of ``measured_rad``.
        """
        c = self.controller
        measured = np.asarray(measured_rad, dtype=np.float64)
        single = measured.ndim == 1
        seen = measured.reshape(c.shape) if single else measured
        ref = np.asarray(reference_rad, dtype=np.float64)
        c.set_reference(ref.reshape(c.shape) if ref.ndim == 1 and single else ref, seen)
        duty = np.asarray(c.step(seen), dtype=np.float64)
        return duty[0] if single else duty

    def act(self, obs: ArrayLike) -> NDArray[np.float32]:
        """An action of ``neuromanip/SMAHand-v0`` (duty per wire, float32) from one of its
        observations: [angles (n), references (n), last duties (n, optional)] (rad)."""
        x = np.asarray(obs, dtype=np.float64).reshape(-1)
        n = self.controller.n_actuators
        if x.shape[0] not in (2 * n, 3 * n):
            raise ValueError(f"observation has {x.shape[0]} values, expected {2 * n} or {3 * n}")
        return self(x[n : 2 * n], x[:n]).astype(np.float32)

    def duty(
        self, reference_rad: ArrayLike, measured_rad: ArrayLike, *, ambient_c: float, dt_s: float
    ) -> FloatArray:
        """The tele slave's ``DutyController`` call (``ambient_c`` is learnt, not given)."""
        del ambient_c
        if abs(dt_s - self.config.control_period_s) > 1e-9:
            raise UserError(
                f"the PWM controller runs every {self.config.control_period_s:g} s, "
                f"called with {dt_s!r} s"
            )
        return self(reference_rad, measured_rad)


def run_folder_hand(path: str | Path) -> HandConfig | None:
    """The ``hand`` of the run folder a checkpoint ``<run>/checkpoints/x.safetensors`` is
    in (its ``config.json``), or None when there is none."""
    config_file = Path(path).parent.parent / "config.json"
    if Path(path).parent.name != "checkpoints" or not config_file.is_file():
        return None
    try:
        saved = json.loads(config_file.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if not isinstance(saved, dict) or "hand" not in saved:
        return None
    return config_from_json(HandConfig, saved["hand"], source=str(config_file))


def load_sma_policy(
    path: str | Path, *, hand: HandConfig | None = None, batch: int = 1
) -> SMAControllerPolicy:
    """The controller of an SMA-study checkpoint for ``batch`` hands (module notes)."""
    source = f"checkpoint {str(path)!r}"
    tensors, meta = load_checkpoint(path, kind=SMA_CONTROLLER_KIND)
    config = config_from_json(PWMConfig, meta.get("config"), source=source)
    hand_config = hand if hand is not None else run_folder_hand(path) or HandConfig()
    model = SMAHand(hand_config, batch=1)
    controller = PWMController(
        config,
        batch=batch,
        n_actuators=model.n_actuators,
        limits_rad=model.actuated_limits_rad,
        actuator_names=model.actuator_names,
        fit_prior=False,
    )
    try:
        controller.load_state_dict(tensors)
    except RuntimeError as exc:  # networks of another hand or PWMConfig
        first = str(exc).splitlines()[0]
        raise UserError(f"{source}: networks do not fit this hand ({first})") from None
    return SMAControllerPolicy(controller, f"sma-pwm ({config.network}, {Path(path).name})")
