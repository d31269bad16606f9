"""Closed loop through the camera (seed 002, sections 6-7): the SMA hand's PWM controller
given the joint angles the camera measures instead of the simulator's, Figure 11 both ways.

Protocol
    1. Train: ``train_trials`` staircases (rest, then 10, 20, ..., 90 deg, *seed* Fig. 11)
       at ``ambient_c`` on ``train_hands`` hands from the controller's physical prior, with
       the simulator's angles (as ``studies.sma``'s training).
    2. Measure, once per source, from copies of the trained networks: one staircase of
       ``hands`` hands side by side (the seed's 10 trials), the networks still learning
       online from what that source reports.
         truth   the simulator's angles at every control tick (50 Hz);
         camera  ``vision.feedback.CameraMeasure``: each hand rendered at 160 x 120 with
                 the tuned card settings at ``camera_rate_hz``, segmented, angles from the
                 markers; a joint the camera does not measure is NaN and the controller
                 holds its last valid reading.
    The hands of both runs hold their undriven joints in the camera scene's pose, so the
    two differ only in where the controller's angles come from. Errors are always of the
    true angles at the end of each step, as in ``studies.sma``.

Numbers (``run_closed_loop``): per source the Fig. 11 rows (desired, min and max angle over
hands x 8 joints, max |error|), its overall max |error| and the fraction within the
1-deg band; for the camera how often a reading was missing (per picture and per joint, and
the control ticks that ran on a held value).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from neuromanip.config import check_range, knob
from neuromanip.control.pwm import PWMConfig, PWMController, run_control, staircase
from neuromanip.sim.sma_hand import HandConfig, SMAHand
from neuromanip.vision.feedback import CameraAngles, CameraMeasure

DESIRED_DEG: tuple[int, ...] = tuple(range(10, 100, 10))  # seed, Fig. 11
SOURCES: tuple[str, ...] = ("truth", "camera")


@dataclasses.dataclass(frozen=True)
class ClosedLoopConfig:
    """Scale of the closed-loop experiment."""

    hands: int = knob(10, "hands measured side by side per source: the seed's 10 trials")
    train_hands: int = knob(2, "hands trained side by side (simulator angles)")
    train_trials: int = knob(10, "training staircases before the measurement")
    ambient_c: float = knob(20.0, "ambient temperature (C)")
    step_s: float = knob(4.0, "time each desired angle is held (s), as studies.sma")
    rest_s: float = knob(8.0, "rest (wires off) before the staircase (s), as studies.sma")
    camera_rate_hz: float = knob(
        50.0,
        "camera frames per second: PAL video, 50 fields/s (a 160 x 120 picture fits in one "
        "field), the controller's 50 Hz period",
    )
    band_deg: float = knob(1.0, "the goal band (deg): within +-1 deg")
    seed: int = knob(0, "seed of the controller's networks and of the camera noise")

    def __post_init__(self) -> None:
        owner = "ClosedLoopConfig"
        check_range(owner, "hands", self.hands, 1, 1000)
        check_range(owner, "train_hands", self.train_hands, 1, 1000)
        check_range(owner, "train_trials", self.train_trials, 0, 1000)
        check_range(owner, "ambient_c", self.ambient_c, -40.0, 60.0)
        check_range(owner, "step_s", self.step_s, 0.1, 600.0)
        check_range(owner, "rest_s", self.rest_s, 0.0, 600.0)
        check_range(owner, "camera_rate_hz", self.camera_rate_hz, 0.1, 1000.0)
        check_range(owner, "band_deg", self.band_deg, 0.0, 90.0)


def _controller(pwm: PWMConfig, batch: int, hand: SMAHand) -> PWMController:
    return PWMController(
        pwm,
        batch=batch,
        n_actuators=hand.n_actuators,
        limits_rad=hand.actuated_limits_rad,
        actuator_names=hand.actuator_names,
    )


def fig11_rows(final_deg: np.ndarray) -> list[dict[str, float]]:
    """Fig. 11 rows from the true angles (deg) at the end of each step, (9, hands, joints):
    desired, min, max (over hands and joints) and max |error|."""
    rows = []
    for k, desired in enumerate(DESIRED_DEG):
        err = final_deg[k] - desired
        rows.append(
            {
                "desired_deg": float(desired),
                "min_deg": float(final_deg[k].min()),
                "max_deg": float(final_deg[k].max()),
                "max_abs_error_deg": float(np.abs(err).max()),
            }
        )
    return rows


def run_closed_loop(
    config: ClosedLoopConfig, hand_config: HandConfig | None = None
) -> dict[str, Any]:
    """Train once, then one Fig. 11 staircase per source (see the module notes)."""
    cfg = config
    hand_cfg = hand_config or HandConfig()
    start = time.perf_counter()
    pwm = PWMConfig(seed=cfg.seed)
    protocol = staircase(DESIRED_DEG, step_s=cfg.step_s, rest_s=cfg.rest_s)
    sensor = CameraAngles(seed=cfg.seed)
    try:
        trainer_hand = SMAHand(hand_cfg, batch=cfg.train_hands, ambient_c=cfg.ambient_c)
        sensor.prepare(trainer_hand)
        trainer = _controller(pwm, cfg.train_hands, trainer_hand)
        t = 0.0
        for _ in range(cfg.train_trials):
            trainer.reset()
            trainer_hand.reset(ambient_c=cfg.ambient_c)
            trace = run_control(
                trainer, trainer_hand, protocol, cfg.ambient_c, start_time_s=t,
                band_deg=cfg.band_deg,
            )  # fmt: skip
            t = trace.end_time_s
        trained = trainer.state_dict()
        out: dict[str, Any] = {"train_wall_s": time.perf_counter() - start}
        for source in SOURCES:
            begin = time.perf_counter()
            hand = SMAHand(hand_cfg, batch=cfg.hands, ambient_c=cfg.ambient_c)
            sensor.prepare(hand)
            controller = _controller(pwm, cfg.hands, hand)
            controller.load_state_dict({k: v.clone() for k, v in trained.items()})
            camera = (
                CameraMeasure(hand, sensor, rate_hz=cfg.camera_rate_hz)
                if source == "camera"
                else None
            )
            trace = run_control(
                controller, hand, protocol, cfg.ambient_c, start_time_s=t,
                band_deg=cfg.band_deg, measure=camera,
            )  # fmt: skip
            steps = [s for s in trace.segments if s.reference_rad.max() > 0]
            final = np.degrees(np.stack([s.final_angle_rad for s in steps]))
            err = final - np.array(DESIRED_DEG, dtype=np.float64)[:, None, None]
            result: dict[str, Any] = {
                "table": fig11_rows(final),
                "max_abs_error_deg": float(np.abs(err).max()),
                "within_band_rate": float((np.abs(err) <= cfg.band_deg).mean()),
                "wall_s": time.perf_counter() - begin,
            }
            if camera is not None:
                ticks = sum(round(s.duration_s / pwm.control_period_s) for s in protocol)
                result.update(
                    {
                        "pictures": camera.frames * cfg.hands,
                        "missing_rate": camera.missing_rate,
                        "missing_rate_by_actuator": dict(
                            zip(
                                hand.actuator_names,
                                (camera.missing_frames / max(camera.frames * cfg.hands, 1))
                                .round(6)
                                .tolist(),
                                strict=True,
                            )
                        ),
                        "held_tick_rate": float(
                            trace.missing_ticks.sum() / max(ticks * cfg.hands * hand.n_actuators, 1)
                        ),
                    }
                )
            out[source] = result
    finally:
        sensor.close()
    out["hands"] = cfg.hands
    out["joints"] = 8
    out["camera_rate_hz"] = cfg.camera_rate_hz
    out["wall_s"] = time.perf_counter() - start
    return out


def closed_loop_figure(
    loop: dict[str, Any], paper: tuple[tuple[int, int, int], ...], stem: Any
) -> None:
    """Fig. 11 both ways: min-max of the measured angle per desired angle, truth and
    camera, next to the seed's."""
    from neuromanip.figures import new_figure, save_figure

    fig, ax = new_figure(6.5, 4.0)
    width = 2.2
    series = [("paper", [(lo, hi) for _, lo, hi in paper], "0.5")]
    for source, colour in (("truth", "tab:blue"), ("camera", "tab:red")):
        series.append(
            (source, [(r["min_deg"], r["max_deg"]) for r in loop[source]["table"]], colour)
        )
    for k, (name, ranges, colour) in enumerate(series):
        for desired, (lo, hi) in zip(DESIRED_DEG, ranges, strict=True):
            x = desired + (k - 1) * width
            ax.plot([x, x], [lo, hi], color=colour, lw=4, solid_capstyle="butt",
                    label=name if desired == DESIRED_DEG[0] else None)  # fmt: skip
    ax.plot([5, 95], [5, 95], color="k", lw=0.6, ls="--")
    ax.set_xlabel("desired angle (deg)")
    ax.set_ylabel("measured angle, min to max (deg)")
    ax.set_title(
        f"Fig. 11 closed loop: max |error| truth {loop['truth']['max_abs_error_deg']:.1f}, "
        f"camera {loop['camera']['max_abs_error_deg']:.1f} deg",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    save_figure(fig, stem)
