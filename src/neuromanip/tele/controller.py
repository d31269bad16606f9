"""The slave's SMA controller: the seed's two-duty PWM controller (``control.pwm``) behind
the slave's ``DutyController`` interface, and how its networks are obtained.

The adapter (``PWMDutyController``)
    ``control.pwm.PWMController`` is move based (seed section 5, Figures 8–9): a *changed*
    reference starts a move whose pulse length its timing network gives, then a hold duty
    keeps the joint; a move trains the networks (Eq. 10) once it has settled. An operator's
    reference, though, is a stream (a glove at 50 Hz changes every sample by a fraction of
    a degree). Each new value would start a new, tiny move and none would ever settle, so
    the adapter passes a joint's reference on only when it differs from the one last passed
    by at least ``min_change_deg`` (``PWMAdapterConfig``), or when the operator's reference
    has stayed put for ``steady_s`` (then any difference). A reference at the joint's lower
    limit (0, the rest) is passed at once: the wire is switched off.

    ``ambient_c`` is not given to the controller: it follows the room through the edges it
    learns (the seed's "continuous retuning"). ``dt_s`` must be the controller's period.

Its networks
    ``controller_state=None``: the physical prior the controller builds (``PWMController``'s
    ``_prior_timing``/``_prior_edges``), retuned online while the session runs. A path: a
    controller checkpoint of the SMA study (``neuromanip sma`` run folder,
    ``checkpoints/<phase>.safetensors``, kind ``sma-pwm-controller``), whose stored
    ``PWMConfig`` is used so the networks' shapes match.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.config import with_overrides
from neuromanip.control.pwm.config import NOISY_SENSOR, PWMConfig
from neuromanip.control.pwm.controller import PWMController
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import SMAHand
from neuromanip.tele.config import CONTROLLER_KINDS as CONTROLLER_KINDS
from neuromanip.tele.config import ControllerKind as ControllerKind
from neuromanip.tele.config import PWMAdapterConfig as PWMAdapterConfig
from neuromanip.tele.config import check_controller_kind as check_controller_kind

FloatArray = NDArray[np.float64]
#: The checkpoint kind the SMA study writes (``studies.sma.CHECKPOINT_KIND``).
SMA_CHECKPOINT_KIND = "sma-pwm-controller"


def pwm_config_from_json(data: Any, *, source: str) -> PWMConfig:
    """A ``PWMConfig`` from its JSON form (a checkpoint's metadata); ``UserError`` naming
    ``source`` for an unknown field or a bad value."""
    if not isinstance(data, dict):
        raise UserError(f"{source}: the checkpoint holds no PWMConfig")
    fields = {f.name for f in dataclasses.fields(PWMConfig)}
    unknown = sorted(set(data) - fields)
    if unknown:
        raise UserError(f"{source}: unknown PWMConfig field(s) {', '.join(unknown)}")
    return PWMConfig(**data)


def load_pwm_state(
    path: str | Path, *, control_period_s: float
) -> tuple[PWMConfig, dict[str, Any]]:
    """The ``PWMConfig`` and network tensors of an SMA-study controller checkpoint, with the
    control period set to the slave's."""
    from neuromanip.runs import load_checkpoint

    tensors, meta = load_checkpoint(path, kind=SMA_CHECKPOINT_KIND)
    config = pwm_config_from_json(meta.get("config"), source=f"--controller-state {path}")
    return dataclasses.replace(config, control_period_s=control_period_s), tensors


class PWMDutyController:
    """``control.pwm.PWMController`` (batch 1) as a slave ``DutyController`` (module notes)."""

    def __init__(
        self,
        hand: SMAHand,
        *,
        control_hz: float = 50.0,
        config: PWMConfig | None = None,
        adapter: PWMAdapterConfig | None = None,
        state_path: str | Path | None = None,
        noisy_sensor: bool = False,
    ) -> None:
        period = 1.0 / control_hz
        tensors: dict[str, Any] | None = None
        if state_path is not None:
            config, tensors = load_pwm_state(state_path, control_period_s=period)
        config = dataclasses.replace(config or PWMConfig(), control_period_s=period)
        if noisy_sensor:
            # Angles from the camera: control.pwm.NOISY_SENSOR's settings, and each picture
            # is used one control tick after it was taken (tele.feedback), which is the
            # sensor delay the controller derives its onset lag from.
            config = with_overrides(config, **NOISY_SENSOR, sensor_delay_s=period)
        self.pwm = PWMController(
            config,
            batch=1,
            n_actuators=hand.n_actuators,
            limits_rad=hand.actuated_limits_rad,
            actuator_names=hand.actuator_names,
        )
        if tensors is not None:
            try:
                self.pwm.load_state_dict(tensors)
            except RuntimeError as exc:  # shapes that do not match this hand
                first = str(exc).splitlines()[0]
                raise UserError(
                    f"--controller-state {state_path}: networks do not fit this hand ({first})"
                ) from None
        self.adapter = adapter or PWMAdapterConfig()
        self.period_s = period
        self.networks = "prior" if state_path is None else f"state {Path(state_path).name}"
        self.name = f"sma-pwm ({config.network}, {self.networks})"
        self.reset()

    def reset(self) -> None:
        """Back to rest (wires cold); the networks keep what they learnt."""
        self.pwm.reset()
        n = self.pwm.n_actuators
        self.passed_rad = np.zeros(n)
        self._last_ref = np.zeros(n)
        self._steady_s = np.zeros(n)
        self._since_move_s = np.full(n, np.inf)

    def warm_up(self) -> None:
        """Evaluate both networks once (torch's first call is slow), changing nothing."""
        import torch

        with torch.no_grad():
            self.pwm.timing_network(torch.zeros(1, 3, dtype=torch.float64))
            self.pwm.edge_network(torch.zeros(1, 2, dtype=torch.float64))

    @property
    def moves(self) -> int:
        """Moves the PWM controller has started."""
        return int(self.pwm.moves.sum())

    def duty(
        self,
        reference_rad: FloatArray,
        measured_rad: FloatArray,
        *,
        ambient_c: float,
        dt_s: float,
    ) -> FloatArray:
        """PWM duty 0–1 per wire for the pulled joints' reference and measured angles."""
        del ambient_c  # learnt through the hysteresis edges, not given
        if abs(dt_s - self.period_s) > 1e-9:
            raise UserError(
                f"the PWM controller runs every {self.period_s:g} s, called with {dt_s!r} s"
            )
        ref = np.asarray(reference_rad, dtype=np.float64)
        measured = np.asarray(measured_rad, dtype=np.float64)
        cfg = self.adapter
        same = ref == self._last_ref
        self._steady_s = np.where(same, self._steady_s + dt_s, 0.0)
        self._last_ref = ref.copy()
        lower = self.pwm.limits_rad[:, 0]
        change = np.abs(ref - self.passed_rad)
        new = (change >= math.radians(cfg.min_change_deg)) & (change > 0)
        new |= (self._steady_s >= cfg.steady_s - 1e-9) & (change > 0)
        self._since_move_s += dt_s
        new &= self._since_move_s >= cfg.min_interval_s - 1e-9
        new |= (ref <= lower) & (self.passed_rad > lower)  # rest: switch off at once
        self._since_move_s = np.where(new, 0.0, self._since_move_s)
        if new.any():
            self.passed_rad = np.where(new, ref, self.passed_rad)
            self.pwm.set_reference(self.passed_rad[None, :], measured[None, :])
        return np.asarray(self.pwm.step(measured[None, :])[0], dtype=np.float64)
