"""The SMA study's test bench: simulated hands, PWM and PID controllers, the Fig. 11
staircase protocol, per-staircase error summaries and the controller checkpoints."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.control.baselines import PIDConfig, PIDController
from neuromanip.control.pwm.config import NetworkKind, PWMConfig
from neuromanip.control.pwm.controller import PWMController
from neuromanip.control.pwm.loop import (
    Controller,
    MeasureFn,
    SegmentResult,
    run_control,
    staircase,
)
from neuromanip.runs import load_checkpoint, save_checkpoint, to_jsonable
from neuromanip.sim.sma.hand import HandConfig, SMAHand
from neuromanip.studies.sma.claims import DESIRED_DEG
from neuromanip.studies.sma.config import SMAStudyConfig

CHECKPOINT_KIND = "sma-pwm-controller"

Trials = list[list[SegmentResult]]
"""The segments of each staircase of a run of staircases."""


def step_errors_deg(segments: Sequence[SegmentResult]) -> np.ndarray:
    """Final errors (deg) of the staircase steps, (steps, hands, joints)."""
    return np.array([s.error_deg for s in segments if float(np.max(s.reference_rad)) > 0.0])


def summary(segments: Sequence[SegmentResult], band_deg: float) -> dict[str, float]:
    """Tracking numbers of the staircase steps among ``segments`` (rests left out)."""
    steps = [s for s in segments if float(np.max(s.reference_rad)) > 0.0]
    err = step_errors_deg(steps)
    settle = np.array([s.settling_s for s in steps])
    energy = np.array([s.energy_j for s in steps])
    return {
        "max_abs_error_deg": float(np.abs(err).max()),
        "rms_error_deg": float(np.sqrt(np.mean(err**2))),
        "within_band_fraction": float(np.mean(np.abs(err) <= band_deg)),
        "settling_s_mean": float(np.nanmean(settle)) if np.isfinite(settle).any() else math.nan,
        "unsettled_fraction": float(np.mean(~np.isfinite(settle))),
        "energy_j_per_step_per_hand": float(energy.mean()),
    }


def within_band(segments: Sequence[SegmentResult], band_deg: float) -> bool:
    """True when every step of every joint ended within ``band_deg``."""
    return float(np.abs(step_errors_deg(segments)).max()) <= band_deg


@dataclasses.dataclass
class Bench:
    """The hands and controllers of one study run, and where its checkpoints go."""

    config: SMAStudyConfig
    pwm: PWMConfig
    pid: PIDConfig
    hand: HandConfig
    out: Path

    # -------------------------------------------------------------- hands, controllers
    def new_hand(self, batch: int, ambient_c: float) -> SMAHand:
        """``batch`` simulated hands at ``ambient_c``."""
        return SMAHand(self.hand, batch=batch, ambient_c=ambient_c)

    def new_pwm(
        self, batch: int, *, network: NetworkKind = "generalised", fit_prior: bool = True
    ) -> PWMController:
        """A PWM controller with a ``network`` of timing (from the prior with ``fit_prior``)."""
        cfg = dataclasses.replace(self.pwm, network=network)
        hand = self.new_hand(1, 20.0)
        return PWMController(
            cfg,
            batch=batch,
            n_actuators=hand.n_actuators,
            limits_rad=hand.actuated_limits_rad,
            actuator_names=hand.actuator_names,
            fit_prior=fit_prior,
        )

    def new_pid(self, batch: int) -> PIDController:
        """The PID-on-duty baseline for ``batch`` hands."""
        hand = self.new_hand(1, 20.0)
        return PIDController(
            self.pid,
            batch=batch,
            n_actuators=hand.n_actuators,
            limits_rad=hand.actuated_limits_rad,
            actuator_names=hand.actuator_names,
        )

    def with_batch(self, controller: PWMController, batch: int) -> PWMController:
        """A controller of another batch size sharing the same (learning) networks."""
        twin = self.new_pwm(batch, network=controller.config.network, fit_prior=False)
        twin.use_networks(
            timing=controller.timing_network,
            edges=controller.edge_network,
            learning=controller.learning,
        )
        return twin

    # -------------------------------------------------------------- checkpoints
    def checkpoint(self, name: str) -> Path:
        """The checkpoint file of the controller saved after phase ``name``."""
        return self.out / "checkpoints" / f"{name}.safetensors"

    def save_controller(self, name: str, controller: PWMController) -> None:
        """Save ``controller``'s networks as checkpoint ``name``."""
        save_checkpoint(
            self.checkpoint(name),
            controller.state_dict(),
            {"config": to_jsonable(controller.config)},
            kind=CHECKPOINT_KIND,
        )

    def load_controller(
        self, name: str, *, network: NetworkKind = "generalised", batch: int
    ) -> PWMController:
        """A controller for ``batch`` hands with the networks of checkpoint ``name``."""
        controller = self.new_pwm(batch, network=network, fit_prior=False)
        tensors, _ = load_checkpoint(self.checkpoint(name), kind=CHECKPOINT_KIND)
        controller.load_state_dict(tensors)
        return controller

    # -------------------------------------------------------------- the protocol
    def staircases(
        self,
        controller: Controller,
        hand: SMAHand,
        trials: int,
        ambient: float | Callable[[float], float],
        *,
        stop_when_within: bool = False,
        start_time_s: float = 0.0,
        record: bool = False,
        measure: MeasureFn | None = None,
    ) -> tuple[Trials, float, Any]:
        """Run up to ``trials`` staircases; with ``stop_when_within`` stop after the first
        one whose every step is within the band; ``measure``: what the controller sees
        (``run_control``'s hook; None = the true angles). Returns (per-trial segments,
        time, last trace)."""
        cfg = self.config
        protocol = staircase(DESIRED_DEG, step_s=cfg.step_s, rest_s=cfg.rest_s)
        out: Trials = []
        t, trace = start_time_s, None
        for _ in range(trials):
            reset = getattr(controller, "reset", None)
            if callable(reset):
                reset()
            hand.reset(ambient_c=ambient(t) if callable(ambient) else ambient)
            trace = run_control(
                controller,
                hand,
                protocol,
                ambient,
                start_time_s=t,
                band_deg=cfg.band_deg,
                record=record,
                measure=measure,
            )
            t = trace.end_time_s
            out.append(trace.segments)
            if stop_when_within and within_band(trace.segments, cfg.band_deg):
                break
        return out, t, trace
