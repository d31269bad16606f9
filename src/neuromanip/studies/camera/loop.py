"""Closed loop through the camera (seed 002, sections 6-7): the SMA hand's PWM controller
given the joint angles the camera measures instead of the simulator's, Figure 11 both ways.

Protocol
    1. Train: ``train_trials`` staircases (rest, then 10, 20, ..., 90 deg, *seed* Fig. 11)
       at ``ambient_c`` on ``train_hands`` hands from the controller's physical prior, with
       the simulator's angles (as ``studies.sma``'s training); once with the seed's
       settings and once with ``NOISY_SENSOR``'s when a ``*_tolerant`` source is asked.
    2. Measure, once per protocol and source, from copies of the trained networks: one
       staircase of ``hands`` hands side by side (the seed's 10 trials), the networks
       still learning online from what that source reports. Protocols:
         all_fingers  every actuator steps to each desired angle (as ``studies.sma``);
         one_finger   hand b moves only finger b mod 4, the others rest straight (the
                      seed's Figs. 8-9 move "a finger"; in one view the fingers flexed
                      alike hide each other's markers, one finger alone does not).
       Sources:
         truth   the simulator's angles at every control tick (50 Hz);
         noisy_truth  the simulator's angles plus Gaussian noise (``noise_deg``, about
                 the camera's median error): how much of the camera's result is the
                 controller's sensitivity to measurement noise;
         camera  ``vision.feedback.CameraMeasure``: each hand rendered at 160 x 120 with
                 the tuned card settings at ``camera_rate_hz``, segmented, angles from the
                 markers; a joint the camera does not measure is NaN and the controller
                 holds its last valid reading.
         truth_tolerant, noisy_truth_tolerant, camera_tolerant  the same readings, the
                 controller with ``control.pwm.NOISY_SENSOR`` (median of 3 readings, 1 deg
                 thresholds for onset and creep/droop) instead of the seed's exact-angle
                 settings, in training too (the onset threshold is where edges are learnt).
    The hands of both runs hold their undriven joints in the camera scene's pose, so the
    two differ only in where the controller's angles come from. Errors are always of the
    true angles at the end of each step, as in ``studies.sma``.

Numbers (``run_closed_loop``, under ``[protocol][source]``): the Fig. 11 rows (desired, min
and max angle over the moving actuators of all hands, max |error|), the overall max |error|
and the fraction within the 1-deg band; for the camera how often a reading was missing (per
picture and per joint, and the control ticks that ran on a held value).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from neuromanip.config import check_range, knob, with_overrides
from neuromanip.control.pwm import (
    NOISY_SENSOR,
    PWMConfig,
    PWMController,
    Segment,
    run_control,
    staircase,
)
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import HandConfig, SMAHand
from neuromanip.vision.feedback import CameraAngles, CameraMeasure

DESIRED_DEG: tuple[int, ...] = tuple(range(10, 100, 10))  # seed, Fig. 11
SOURCES: tuple[str, ...] = (
    "truth",
    "noisy_truth",
    "camera",
    "truth_tolerant",
    "noisy_truth_tolerant",
    "camera_tolerant",
)
TOLERANT = "_tolerant"  # a source measured with the controller's NOISY_SENSOR settings
COLOURS = ("tab:blue", "tab:orange", "tab:red", "tab:cyan", "tab:olive", "tab:purple")  # per source
PROTOCOLS: tuple[str, ...] = ("all_fingers", "one_finger")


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
    noise_deg: float = knob(
        0.2,
        "noisy_truth source: the simulator's angles plus Gaussian noise of this standard "
        "deviation (deg) at every tick; 0.2 ~ the camera's median angle error (0.19 deg)",
    )
    protocols: tuple[str, ...] = knob(
        PROTOCOLS,
        "staircases measured: all_fingers (every actuator, as studies.sma), one_finger "
        "(hand b moves finger b mod 4 only)",
    )
    sources: tuple[str, ...] = knob(
        SOURCES, f"where the controller's angles come from, any of {', '.join(SOURCES)}"
    )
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
        check_range(owner, "noise_deg", self.noise_deg, 0.0, 45.0)
        for name in self.sources:
            if name not in SOURCES:
                raise UserError(f"{owner}: unknown source {name!r}; valid: {', '.join(SOURCES)}")
        for name in self.protocols:
            if name not in PROTOCOLS:
                raise UserError(
                    f"{owner}: unknown protocol {name!r}; valid: {', '.join(PROTOCOLS)}"
                )


def _controller(pwm: PWMConfig, batch: int, hand: SMAHand) -> PWMController:
    return PWMController(
        pwm,
        batch=batch,
        n_actuators=hand.n_actuators,
        limits_rad=hand.actuated_limits_rad,
        actuator_names=hand.actuator_names,
    )


def fig11_rows(final_deg: np.ndarray) -> list[dict[str, float]]:
    """Fig. 11 rows from the true angles (deg) at the end of each step, (9, ...): desired,
    min, max (over the measurements of the step) and max |error|."""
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


def protocol_segments(protocol: str, hands: int, step_s: float, rest_s: float) -> list[Segment]:
    """The staircase of ``protocol``: ``all_fingers`` drives every actuator to each desired
    angle (as ``studies.sma``); ``one_finger`` drives only finger ``b mod 4`` of hand b (its
    MCP and distal units), the others resting straight (the seed: "moving a finger")."""
    steps = staircase(DESIRED_DEG, step_s=step_s, rest_s=rest_s)
    if protocol == "all_fingers":
        return steps
    return [Segment(s.duration_s, float(s.reference_rad) * moving_mask(hands)) for s in steps]


def moving_mask(hands: int) -> np.ndarray:
    """(hands, 8): 1 on the two actuators of finger b mod 4 of hand b (``one_finger``)."""
    mask = np.zeros((hands, 8))
    for b in range(hands):
        mask[b, 2 * (b % 4) : 2 * (b % 4) + 2] = 1.0
    return mask


def run_closed_loop(
    config: ClosedLoopConfig, hand_config: HandConfig | None = None
) -> dict[str, Any]:
    """Train once, then one Fig. 11 staircase per protocol and source (see the module
    notes); results under ``[protocol][source]``."""
    cfg = config
    hand_cfg = hand_config or HandConfig()
    start = time.perf_counter()
    seed_settings = PWMConfig(seed=cfg.seed)
    settings = {  # source suffix -> the controller's settings, trained and measured alike
        "": seed_settings,
        TOLERANT: with_overrides(seed_settings, **NOISY_SENSOR),
    }
    sensor = CameraAngles(seed=cfg.seed)
    out: dict[str, Any] = {}
    try:
        trained: dict[str, dict[str, Any]] = {}
        t = 0.0
        for suffix, pwm in settings.items():
            if any(s.endswith(TOLERANT) == bool(suffix) for s in cfg.sources):
                trained[suffix], t = _train(cfg, pwm, hand_cfg, sensor)
        out["train_wall_s"] = time.perf_counter() - start
        for protocol in cfg.protocols:
            segments = protocol_segments(protocol, cfg.hands, cfg.step_s, cfg.rest_s)
            moving = (
                moving_mask(cfg.hands) > 0
                if protocol == "one_finger"
                else np.ones((cfg.hands, 8), dtype=bool)
            )
            out[protocol] = {}
            for source in cfg.sources:
                suffix = TOLERANT if source.endswith(TOLERANT) else ""
                out[protocol][source] = _measure(
                    cfg, settings[suffix], hand_cfg, sensor, trained[suffix], segments, moving,
                    source.removesuffix(TOLERANT), t,
                )  # fmt: skip
    finally:
        sensor.close()
    out["hands"] = cfg.hands
    out["joints"] = 8
    out["camera_rate_hz"] = cfg.camera_rate_hz
    out["wall_s"] = time.perf_counter() - start
    return out


def _train(
    cfg: ClosedLoopConfig, pwm: PWMConfig, hand_cfg: HandConfig, sensor: CameraAngles
) -> tuple[dict[str, Any], float]:
    """``cfg.train_trials`` staircases on the simulator's angles from the physical prior,
    the undriven joints in the camera scene's pose (as measured): the trained state and the
    simulated time at the end."""
    training = staircase(DESIRED_DEG, step_s=cfg.step_s, rest_s=cfg.rest_s)
    hand = SMAHand(hand_cfg, batch=cfg.train_hands, ambient_c=cfg.ambient_c)
    sensor.prepare(hand)
    trainer = _controller(pwm, cfg.train_hands, hand)
    t = 0.0
    for _ in range(cfg.train_trials):
        trainer.reset()
        hand.reset(ambient_c=cfg.ambient_c)
        trace = run_control(
            trainer, hand, training, cfg.ambient_c, start_time_s=t, band_deg=cfg.band_deg
        )
        t = trace.end_time_s
    return trainer.state_dict(), t


def _measure(
    cfg: ClosedLoopConfig,
    pwm: PWMConfig,
    hand_cfg: HandConfig,
    sensor: CameraAngles,
    trained: dict[str, Any],
    segments: list[Segment],
    moving: np.ndarray,
    source: str,
    t: float,
) -> dict[str, Any]:
    """One staircase of ``cfg.hands`` hands from the trained networks, the controller given
    ``source``'s angles (truth, noisy_truth or camera) and the settings ``pwm`` it was
    trained with; numbers over the ``moving`` actuators (hands, 8)."""
    begin = time.perf_counter()
    hand = SMAHand(hand_cfg, batch=cfg.hands, ambient_c=cfg.ambient_c)
    sensor.prepare(hand)
    controller = _controller(pwm, cfg.hands, hand)
    controller.load_state_dict({k: v.clone() for k, v in trained.items()})
    camera = CameraMeasure(hand, sensor, rate_hz=cfg.camera_rate_hz) if source == "camera" else None
    measure: Any = camera
    if source == "noisy_truth":
        rng = np.random.default_rng([cfg.seed, 7])
        sigma = np.radians(cfg.noise_deg)

        def measure(angles: np.ndarray, _t: float) -> np.ndarray:
            return angles + sigma * rng.standard_normal(angles.shape)

    trace = run_control(
        controller, hand, segments, cfg.ambient_c, start_time_s=t, band_deg=cfg.band_deg,
        measure=measure,
    )  # fmt: skip
    steps = [s for s in trace.segments if s.reference_rad.max() > 0]
    final = np.degrees(np.stack([s.final_angle_rad[moving] for s in steps]))  # (9, N)
    err = final - np.array(DESIRED_DEG, dtype=np.float64)[:, None]
    result: dict[str, Any] = {
        "table": fig11_rows(final),
        "max_abs_error_deg": float(np.abs(err).max()),
        "within_band_rate": float((np.abs(err) <= cfg.band_deg).mean()),
        "measurements_per_step": int(final.shape[1]),
        "wall_s": time.perf_counter() - begin,
    }
    if camera is not None:
        ticks = sum(round(s.duration_s / pwm.control_period_s) for s in segments)
        pictures = max(camera.frames * cfg.hands, 1)
        by_actuator = (camera.missing_frames / pictures).round(6).tolist()
        result.update(
            {
                "pictures": camera.frames * cfg.hands,
                "missing_rate": camera.missing_rate,
                "missing_rate_by_actuator": dict(
                    zip(hand.actuator_names, by_actuator, strict=True)
                ),
                "held_tick_rate": float(
                    trace.missing_ticks.sum() / max(ticks * cfg.hands * hand.n_actuators, 1)
                ),
                "held_tick_rate_moving": float(
                    trace.missing_ticks[moving].sum() / max(ticks * int(moving.sum()), 1)
                ),
            }
        )
    return result


def closed_loop_figure(
    loop: dict[str, Any], paper: tuple[tuple[int, int, int], ...], stem: Any
) -> None:
    """Fig. 11 both ways, one panel per protocol: min-max of the measured angle per desired
    angle, simulator's and camera's angles, next to the seed's."""
    import matplotlib.pyplot as plt

    from neuromanip.figures import save_figure

    protocols = [p for p in PROTOCOLS if p in loop]
    fig, axes = plt.subplots(
        1, len(protocols), figsize=(5.2 * len(protocols), 4.0), squeeze=False,
        constrained_layout=True,
    )  # fmt: skip
    for ax, protocol in zip(axes[0], protocols, strict=True):
        runs = loop[protocol]
        series = [("paper", [(lo, hi) for _, lo, hi in paper], "0.5")]
        for source, colour in zip(SOURCES, COLOURS, strict=True):
            if source in runs:
                ranges = [(r["min_deg"], r["max_deg"]) for r in runs[source]["table"]]
                series.append((source, ranges, colour))
        width = 9.0 / (len(series) + 1)
        for k, (name, ranges, colour) in enumerate(series):
            for desired, (lo, hi) in zip(DESIRED_DEG, ranges, strict=True):
                x = desired + (k - (len(series) - 1) / 2) * width
                ax.plot([x, x], [lo, hi], color=colour, lw=3, solid_capstyle="butt",
                        label=name if desired == DESIRED_DEG[0] else None)  # fmt: skip
        ax.plot([5, 95], [5, 95], color="k", lw=0.6, ls="--")
        ax.set_xlabel("desired angle (deg)")
        ax.set_ylabel("measured angle, min to max (deg)")
        worst = ", ".join(
            f"{s.replace('_', ' ')} {runs[s]['max_abs_error_deg']:.1f}"
            for s in SOURCES
            if s in runs
        )
        ax.set_title(f"{protocol.replace('_', ' ')}: max |error| (deg)\n{worst}", fontsize=8)
        ax.legend(fontsize=8)
    save_figure(fig, stem)
