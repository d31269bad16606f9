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
                 the tuned card settings at ``camera_rate_hz`` by the seed's camera and the
                 added ``views``, segmented, angles from the markers of each view, fused
                 (``fusion``); a joint no view measures is NaN and the controller holds its
                 last valid reading.
         camera_single  the same through the seed's camera alone.
         (with ``watch_truth`` the cameras, fused and the seed's alone, also watch the
         truth's staircase without feeding it back: their missing readings on the same
         poses, ``watched_missing_rate_*``, the issue's ``missing_fraction_*``)
         truth_where_seen  the simulator's angles wherever the fused camera reads one,
                 held elsewhere: the camera's missing readings without its angle errors.
                 truth -> truth_where_seen -> camera splits the camera loop's error into
                 the controller's, the missing readings' and the reading errors' shares.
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

import time
from typing import Any

import numpy as np

from neuromanip.config import with_overrides
from neuromanip.control.pwm.config import NOISY_SENSOR, PWMConfig
from neuromanip.control.pwm.controller import PWMController
from neuromanip.control.pwm.loop import Segment, run_control, staircase
from neuromanip.sim.sma.hand import HandConfig, SMAHand
from neuromanip.studies.camera.claims import DESIRED_DEG
from neuromanip.studies.camera.config import PROTOCOLS, SOURCES, ClosedLoopConfig
from neuromanip.vision.feedback import CameraAngles, CameraMeasure
from neuromanip.vision.views import views_by_name

TOLERANT = "_tolerant"  # a source measured with the controller's NOISY_SENSOR settings

__all__ = [
    "DESIRED_DEG",
    "PROTOCOLS",
    "SOURCES",
    "ClosedLoopConfig",
    "fig11_rows",
    "flat_results",
    "moving_mask",
    "protocol_segments",
    "run_closed_loop",
]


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
    sensor = CameraAngles(seed=cfg.seed, views=views_by_name(cfg.views), rule=cfg.fusion)
    sensors = {"camera": sensor, "truth_where_seen": sensor}
    if "camera_single" in cfg.sources or (cfg.watch_truth and "truth" in cfg.sources):
        sensors["camera_single"] = CameraAngles(seed=cfg.seed)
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
                    cfg, settings[suffix], hand_cfg, sensors, trained[suffix], segments, moving,
                    source.removesuffix(TOLERANT), t,
                )  # fmt: skip
    finally:
        for one in {id(s): s for s in sensors.values()}.values():
            one.close()
    out["hands"] = cfg.hands
    out["joints"] = 8
    out["camera_rate_hz"] = cfg.camera_rate_hz
    out["views"] = ["hand_cam", *cfg.views]
    out["fusion"] = cfg.fusion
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
    sensors: dict[str, CameraAngles],
    trained: dict[str, Any],
    segments: list[Segment],
    moving: np.ndarray,
    source: str,
    t: float,
) -> dict[str, Any]:
    """One staircase of ``cfg.hands`` hands from the trained networks, the controller given
    ``source``'s angles (truth, noisy_truth, camera, camera_single or truth_where_seen;
    ``sensors`` the cameras by source) and the settings ``pwm`` it was trained with;
    numbers over the ``moving`` actuators (hands, 8)."""
    begin = time.perf_counter()
    hand = SMAHand(hand_cfg, batch=cfg.hands, ambient_c=cfg.ambient_c)
    sensors["camera"].prepare(hand)
    controller = _controller(pwm, cfg.hands, hand)
    controller.load_state_dict({k: v.clone() for k, v in trained.items()})
    camera = (
        CameraMeasure(
            hand,
            sensors[source],
            rate_hz=cfg.camera_rate_hz,
            truth_where_seen=source == "truth_where_seen",
        )
        if source in sensors
        else None
    )
    measure: Any = camera
    if source == "noisy_truth":
        rng = np.random.default_rng([cfg.seed, 7])
        sigma = np.radians(cfg.noise_deg)

        def measure(angles: np.ndarray, _t: float) -> np.ndarray:
            return angles + sigma * rng.standard_normal(angles.shape)

    watchers: dict[str, CameraMeasure] = {}
    if source == "truth" and cfg.watch_truth:
        # the cameras watch the truth's staircase, not fed back: their readings of the
        # very same poses, fused and of the seed's view alone
        watchers = {
            name: CameraMeasure(hand, sensors[key], rate_hz=cfg.camera_rate_hz)
            for name, key in (("fused", "camera"), ("single_view", "camera_single"))
            if key in sensors
        }

        def measure(angles: np.ndarray, t_s: float) -> np.ndarray:
            for watcher in watchers.values():
                watcher(angles, t_s)
            return angles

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
    for name, watcher in watchers.items():
        result[f"watched_missing_rate_{name}"] = watcher.missing_rate
        result[f"watched_missing_rate_moving_{name}"] = float(
            watcher.missing_frames_moving(moving) / max(watcher.frames * int(moving.sum()), 1)
        )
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


def flat_results(loop: dict[str, Any], noise_deg: float) -> dict[str, Any]:
    """``run_closed_loop``'s numbers as the study's flat ``closed_loop_*`` results: per
    protocol (all fingers without infix, one finger as ``one_finger_``) and source the
    worst |error|, the fraction within the band and the Fig. 11 table; the cameras'
    missing and held rates (the fused views' unsuffixed, the others with their source as
    suffix); the loop's scale; and the issue's headline keys (``HEADLINE``)."""
    flat: dict[str, Any] = {}
    for protocol in PROTOCOLS:
        if protocol not in loop:
            continue
        tag = "" if protocol == "all_fingers" else f"{protocol}_"
        runs = loop[protocol]
        for source in SOURCES:
            if source in runs:
                run = runs[source]
                flat[f"closed_loop_{tag}max_error_deg_{source}"] = run["max_abs_error_deg"]
                flat[f"closed_loop_{tag}within_band_rate_{source}"] = run["within_band_rate"]
                flat[f"closed_loop_{tag}table_{source}"] = run["table"]
        # the same for every source (the protocol's moving actuators)
        if runs:
            first = next(iter(runs.values()))
            flat[f"closed_loop_{tag}measurements_per_step"] = first["measurements_per_step"]
        truth = runs.get("truth", {})
        for key, value in truth.items():
            if key.startswith("watched_"):
                flat[f"closed_loop_{tag}{key}"] = value
        for source in ("camera", "camera_tolerant", "camera_single", "truth_where_seen"):
            camera = runs.get(source)
            if camera is None:
                continue
            suffix = "" if source == "camera" else f"_{source}"
            for key in (
                "missing_rate",
                "held_tick_rate",
                "held_tick_rate_moving",
                "missing_rate_by_actuator",
            ):
                flat[f"closed_loop_{tag}{key}{suffix}"] = camera[key]
    flat.update(headline(flat))
    return {
        **flat,
        "closed_loop_noise_deg": noise_deg,
        "closed_loop_hands": loop["hands"],
        "closed_loop_joints": loop["joints"],
        "closed_loop_camera_rate_hz": loop["camera_rate_hz"],
        "closed_loop_views": loop.get("views", ["hand_cam"]),
        "closed_loop_fusion": loop.get("fusion", "agree"),
    }


#: The issue's headline keys (issue 17 part 3) and the flat key each is read from.
HEADLINE: dict[str, str] = {
    "missing_fraction_all_fingers": "closed_loop_watched_missing_rate_moving_fused",
    "missing_fraction_all_fingers_single_view": (
        "closed_loop_watched_missing_rate_moving_single_view"
    ),
    "missing_fraction_one_finger": "closed_loop_one_finger_watched_missing_rate_moving_fused",
    "missing_fraction_one_finger_single_view": (
        "closed_loop_one_finger_watched_missing_rate_moving_single_view"
    ),
    "closed_loop_worst_error_deg": "closed_loop_max_error_deg_camera",
    "closed_loop_worst_error_deg_single_view": "closed_loop_max_error_deg_camera_single",
    "closed_loop_worst_error_deg_tolerant": "closed_loop_max_error_deg_camera_tolerant",
    "closed_loop_one_finger_worst_error_deg": "closed_loop_one_finger_max_error_deg_camera",
    "closed_loop_one_finger_worst_error_deg_single_view": (
        "closed_loop_one_finger_max_error_deg_camera_single"
    ),
}


def headline(flat: dict[str, Any]) -> dict[str, Any]:
    """The issue's keys (``HEADLINE``) where their source was run, and the split of the
    fused camera loop's worst error (all fingers): ``closed_loop_error_control_deg`` (the
    truth's), ``..._missing_deg`` (truth_where_seen's less the truth's: readings held
    where the views miss) and ``..._reading_deg`` (the camera's less truth_where_seen's:
    the angle errors and their effect on the learning controller)."""
    out = {key: flat[source] for key, source in HEADLINE.items() if source in flat}
    truth = flat.get("closed_loop_max_error_deg_truth")
    seen = flat.get("closed_loop_max_error_deg_truth_where_seen")
    camera = flat.get("closed_loop_max_error_deg_camera")
    if truth is not None:
        out["closed_loop_error_control_deg"] = truth
        if seen is not None:
            out["closed_loop_error_missing_deg"] = seen - truth
            if camera is not None:
                out["closed_loop_error_reading_deg"] = camera - seen
    return out
