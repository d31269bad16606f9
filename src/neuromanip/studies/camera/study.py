"""Camera feedback study (seed 002, section 7, Figures 13–18): how well the red markers
give the joint angles, and under which conditions they fail.

Conditions (``CONDITIONS``; each over the same seeded random poses)
    box             green hand in the green box, the seed's tuned card settings
                    (brightness 16, saturation 255): the headline numbers
    no_box          the laboratory behind the hand, no red objects, tuned settings
    red_objects     the laboratory with ``red_objects`` red things scattered in view,
                    moved at every pose, tuned settings
    copper          the bare copper hand (red joints) in the green box, tuned settings
    normal_settings the green box with the card's defaults (128 / 128 / 128)
    noise           the green box, tuned settings, sensor noise σ = ``noise_std`` levels
    one_finger      the green box, tuned settings, one random finger flexed, the others
                    straight (the seed's Figure 11 experiment moves one joint at a time)

Random poses: every flexion joint of the four fingers uniform within its limits,
independently; the undriven joints at ``passive_pose_rad()``. An angle is *measured* if
the estimator returns one; its error is against the simulator's pose. ``missing_rate``
is the fraction not measured, ``wrong_rate`` the fraction of measured angles off by more
than 3°.

Speed: ``segment_fps`` is segmentation + angle estimation of a picture, ``render_fps``
rendering + image model + segmentation, both on one thread (OpenCV's threads set to 1),
frames per CPU second of the process (one dedicated core); ``*_wall`` by the wall clock,
with ``load_average`` (``benchmarks/camera_speed.py`` is the fuller measurement).

Closed loop (``studies.camera_loop``): the SMA PWM controller trained on the simulator's
angles, then Fig. 11 staircases of ``loop_hands`` hands with the simulator's angles, with
them plus 0.2 deg Gaussian noise (``noisy_truth``: the controller's own noise sensitivity)
and with the camera's (``vision.feedback.CameraMeasure``; a joint the camera misses is held
at its last valid reading), all fingers together (``closed_loop_*``) and one finger per hand
(``closed_loop_one_finger_*``). ``closed_loop.json`` keeps that part: a rerun with the same
options reuses it.

Scales: ``CameraStudyConfig()`` is the full study; ``quick_config()`` the one
``neuromanip reproduce --scale quick`` runs (under a minute on two cores).

Run folder::

    config.json   results.json
    figures/fig13_normal.png  fig14_green_box.png  fig16_brightness_16.png
            fig17_saturation_255.png  fig18_recognised.png  copper_hand.png
            sequence.{png,svg}  errors.{png,svg}  fig11_closed_loop.{png,svg}
    closed_loop.json
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from neuromanip.config import check_range, knob
from neuromanip.errors import UserError
from neuromanip.figures import new_figure, save_figure
from neuromanip.runs import atomic_write_bytes, atomic_write_json, to_jsonable
from neuromanip.sim.sma.hand import HandConfig
from neuromanip.sim.sma.mjcf import SceneConfig, forward_kinematics, passive_pose_rad
from neuromanip.studies.camera.loop import (
    PROTOCOLS,
    SOURCES,
    ClosedLoopConfig,
    closed_loop_figure,
    run_closed_loop,
)
from neuromanip.studies.sma.study import PAPER_FIG11
from neuromanip.vision.angles import (
    ESTIMATED_INDEX,
    AngleEstimate,
    JointAngleEstimator,
)
from neuromanip.vision.camera import (
    DARKENED_SETTINGS,
    NORMAL_SETTINGS,
    TUNED_SETTINGS,
    HandCamera,
    Image,
    ImageModel,
)

FloatArray = NDArray[np.float64]

CONDITIONS: tuple[str, ...] = (
    "box",
    "no_box",
    "red_objects",
    "copper",
    "normal_settings",
    "noise",
    "one_finger",
)
WRONG_DEG = 3.0
#: The pose of the Figure 13–18 pictures (flexion, deg: MCP, PIP, DIP of index, middle,
#: ring, little): the fingers curled less towards the little finger, none hidden.
DEMO_FLEXION_DEG: tuple[float, ...] = (60, 40, 20, 40, 30, 20, 20, 20, 20, 5, 10, 10)


def demo_pose() -> FloatArray:
    """The 20-DOF pose (rad) of the figures."""
    pose = passive_pose_rad()
    pose[ESTIMATED_INDEX] = np.radians(DEMO_FLEXION_DEG)
    return pose


@dataclasses.dataclass(frozen=True)
class CameraStudyConfig:
    """What the camera study runs."""

    poses: int = knob(100, "random hand poses per condition")
    seed: int = knob(0, "seed of the poses, the red objects and the sensor noise")
    red_objects: int = knob(8, "red objects in the laboratory for 'red_objects'")
    noise_std: float = knob(4.0, "sensor noise (8-bit levels) for the 'noise' condition")
    speed_frames: int = knob(200, "frames timed for segment_fps and render_fps")
    conditions: tuple[str, ...] = knob(CONDITIONS, "conditions to run (see the module notes)")
    closed_loop: bool = knob(True, "run the Fig. 11 closed loop through the camera")
    loop_hands: int = knob(10, "hands per source in the closed loop: the seed's 10 trials")
    loop_train_trials: int = knob(10, "training staircases of the closed loop's controller")
    loop_step_s: float = knob(4.0, "closed loop: time each desired angle is held (s)")
    loop_rest_s: float = knob(8.0, "closed loop: rest before the staircase (s)")

    def __post_init__(self) -> None:
        owner = "CameraStudyConfig"
        check_range(owner, "poses", self.poses, 1, 100_000)
        check_range(owner, "red_objects", self.red_objects, 1, 64)
        check_range(owner, "noise_std", self.noise_std, 0.0, 100.0)
        check_range(owner, "speed_frames", self.speed_frames, 1, 100_000)
        check_range(owner, "loop_hands", self.loop_hands, 1, 1000)
        check_range(owner, "loop_train_trials", self.loop_train_trials, 0, 1000)
        for name in self.conditions:
            if name not in CONDITIONS:
                raise UserError(
                    f"{owner}: unknown condition {name!r}; valid: {', '.join(CONDITIONS)}"
                )
        if "box" not in self.conditions:
            raise UserError(f"{owner}: conditions must include 'box' (the headline numbers)")


def quick_config() -> CameraStudyConfig:
    """The quick scale (``neuromanip reproduce --scale quick``): every condition, figure
    and table on 20 poses per condition, 100 timed frames, and the closed loop with one
    hand per source after 3 training staircases (under a minute on two cores)."""
    return CameraStudyConfig(poses=20, speed_frames=100, loop_hands=1, loop_train_trials=3)


def condition_setup(name: str, config: CameraStudyConfig) -> tuple[SceneConfig, ImageModel]:
    """The scene and the card settings of a condition."""
    if name in ("box", "one_finger"):
        return SceneConfig(), TUNED_SETTINGS
    if name == "no_box":
        return SceneConfig(green_box=False), TUNED_SETTINGS
    if name == "red_objects":
        return SceneConfig(green_box=False, red_objects=config.red_objects), TUNED_SETTINGS
    if name == "copper":
        return SceneConfig(hand_colour="copper"), TUNED_SETTINGS
    if name == "normal_settings":
        return SceneConfig(), NORMAL_SETTINGS
    if name == "noise":
        return SceneConfig(), dataclasses.replace(TUNED_SETTINGS, noise_std=config.noise_std)
    raise KeyError(name)


def random_poses(n: int, rng: np.random.Generator, *, one_finger: bool = False) -> FloatArray:
    """``n`` 20-DOF poses (rad): flexion uniform within the limits (all four fingers, or
    one random finger with the others straight), the undriven joints at the passive pose."""
    limits = HandConfig().limits_rad()[ESTIMATED_INDEX]
    poses = np.tile(passive_pose_rad(), (n, 1))
    flex = rng.uniform(limits[:, 0], limits[:, 1], size=(n, 12))
    if one_finger:
        keep = np.zeros((n, 12), dtype=bool)
        finger = rng.integers(0, 4, size=n)
        for j in range(3):
            keep[np.arange(n), 3 * finger + j] = True
        flex = np.where(keep, flex, 0.0)
    poses[:, ESTIMATED_INDEX] = flex
    return poses


def summarise(errors_deg: FloatArray, reasons: list[tuple[str, ...]]) -> dict[str, Any]:
    """Headline numbers of one condition from (poses, 12) errors (NaN = missing)."""
    measured = ~np.isnan(errors_deg)
    ok = errors_deg[measured]
    counts: dict[str, int] = {}
    for row in reasons:
        for r in row:
            if r:
                counts[r] = counts.get(r, 0) + 1
    per_joint = [
        float(np.nanmedian(errors_deg[:, k])) if measured[:, k].any() else None for k in range(12)
    ]
    return {
        "angles": int(errors_deg.size),
        "measured": int(ok.size),
        "missing_rate": float(1.0 - measured.mean()),
        "median_error_deg": float(np.median(ok)) if ok.size else None,
        "p95_error_deg": float(np.percentile(ok, 95)) if ok.size else None,
        "max_error_deg": float(ok.max()) if ok.size else None,
        "wrong_rate": float((ok > WRONG_DEG).mean()) if ok.size else 0.0,
        "missing_by_reason": counts,
        "median_error_deg_by_joint": per_joint,
        "missing_rate_by_kind": {
            kind: float(1.0 - measured[:, j::3].mean())
            for j, kind in enumerate(("mcp", "pip", "dip"))
        },
    }


def evaluate(
    camera: HandCamera,
    estimator: JointAngleEstimator,
    settings: ImageModel,
    poses: FloatArray,
    rng: np.random.Generator,
) -> tuple[FloatArray, list[tuple[str, ...]]]:
    """Errors (deg, (poses, 12), NaN where missing) and reasons of each pose's estimate."""
    errors = np.full((len(poses), 12), np.nan)
    reasons = []
    for i, pose in enumerate(poses):
        camera.world.place_red_objects(rng)
        estimate = estimator.estimate(camera.capture(pose, settings, rng))
        errors[i] = np.degrees(np.abs(estimate.angles_rad - pose[ESTIMATED_INDEX]))
        reasons.append(estimate.reasons)
    return errors, reasons


def measure_speed(
    camera: HandCamera,
    estimator: JointAngleEstimator,
    poses: FloatArray,
    frames: int,
) -> dict[str, float]:
    """Frames per second of segmentation + angle estimation (``segment_fps``), of
    rendering + image model + segmentation (``render_fps``) and of the whole loop
    (``render_estimate_fps``), on one thread (OpenCV's threads set to 1; the GL
    rasteriser's own thread counts in the CPU clock). Each by the CPU clock of this process
    (frames per CPU second: the rate of one dedicated core) and, as ``*_wall``, by the wall
    clock, which on a shared machine falls with the load."""
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        pose_list = [poses[i % len(poses)] for i in range(frames)]
        images = [camera.capture(p, TUNED_SETTINGS) for p in pose_list[: min(frames, 64)]]
        stages = {
            "segment_fps": lambda i: estimator.estimate(images[i % len(images)]),
            "render_fps": lambda i: estimator.segmenter.blobs(
                camera.capture(pose_list[i], TUNED_SETTINGS)
            ),
            "render_estimate_fps": lambda i: estimator.estimate(
                camera.capture(pose_list[i], TUNED_SETTINGS)
            ),
        }
        out: dict[str, float] = {}
        for key, work in stages.items():
            wall, cpu = time.perf_counter(), time.process_time()
            for i in range(frames):
                work(i)
            out[key] = frames / max(time.process_time() - cpu, 1e-9)
            out[f"{key}_wall"] = frames / (time.perf_counter() - wall)
    finally:
        cv2.setNumThreads(threads)
    out["load_average"] = os.getloadavg()[0]
    return out


# ---------------------------------------------------------------------- figures
def _write_png(path: Path, image: Image) -> None:
    ok, data = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError(f"could not encode {path}")
    atomic_write_bytes(path, data.tobytes())


def recognised(image: Image, estimate: AngleEstimate, scale: int = 4) -> Image:
    """The seed's Fig. 18: the picture enlarged, the recognised joints circled and each
    measured finger's fitted skeleton drawn."""
    big = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    for f in range(4):
        pts = estimate.markers_px[f]
        prev = None
        for j in range(3):
            if np.isnan(pts[j, 0]):
                prev = None
                continue
            centre = (round((pts[j, 0] + 0.5) * scale), round((pts[j, 1] + 0.5) * scale))
            cv2.circle(big, centre, 3 * scale, (255, 255, 0), 1, cv2.LINE_AA)
            if prev is not None:
                cv2.line(big, prev, centre, (255, 255, 255), 1, cv2.LINE_AA)
            prev = centre
    return np.asarray(big, dtype=np.uint8)


def picture_sequence(out: Path, pose: FloatArray) -> dict[str, Any]:
    """Figures 13–18 of the seed at one pose, and what the segmentation finds in each."""
    figures = out / "figures"
    stages: list[tuple[str, str, SceneConfig, ImageModel]] = [
        ("fig13_normal", "Fig. 13 normal picture", SceneConfig(green_box=False, red_objects=6),
         NORMAL_SETTINGS),
        ("fig14_green_box", "Fig. 14 green box", SceneConfig(), NORMAL_SETTINGS),
        ("fig16_brightness_16", "Fig. 16 brightness 128 -> 16", SceneConfig(), DARKENED_SETTINGS),
        ("fig17_saturation_255", "Fig. 17 saturation 128 -> 255", SceneConfig(), TUNED_SETTINGS),
        ("copper_hand", "bare copper hand, tuned", SceneConfig(hand_colour="copper"),
         TUNED_SETTINGS),
    ]  # fmt: skip
    rng = np.random.default_rng(0)
    info: dict[str, Any] = {}
    panels = []
    for stem, title, scene, settings in stages:
        with HandCamera(scene) as camera:
            camera.world.place_red_objects(rng)
            image = camera.capture(pose, settings)
            estimator = JointAngleEstimator(camera.camera, geometry=camera.world.geometry)
            blobs = estimator.segmenter.blobs(image)
            estimate = estimator.estimate(image)
            truth, _ = camera.camera.project(forward_kinematics(camera.world.geometry, pose))
        _write_png(figures / f"{stem}.png", image)
        if stem == "fig17_saturation_255":
            _write_png(figures / "fig18_recognised.png", recognised(image, estimate))
        mask = estimator.segmenter.mask(image)
        near = [
            bool(len(blobs) and np.hypot(*(blobs.centroids - p).T).min() < 1.5)
            for p in truth.reshape(20, 2)
        ]
        info[stem] = {
            "red_blobs": len(blobs),
            "red_pixels": int((mask > 0).sum()),
            "markers_with_a_blob": int(sum(near)),
            "angles_measured": int((~estimate.missing).sum()),
        }
        panels.append((stem, title, image, mask))
    fig, _ = new_figure(12.0, 4.6)
    fig.clear()
    grid = fig.subplots(2, len(panels))
    for k, (stem, title, image, mask) in enumerate(panels):
        grid[0, k].imshow(image, interpolation="nearest")
        grid[0, k].set_title(title, fontsize=8)
        grid[1, k].imshow(mask, cmap="gray", interpolation="nearest")
        found = info[stem]
        grid[1, k].set_title(
            f"red: {found['red_blobs']} blobs, {found['angles_measured']} angles", fontsize=8
        )
        for ax in grid[:, k]:
            ax.set_xticks([])
            ax.set_yticks([])
    save_figure(fig, figures / "sequence")
    return info


def _error_figure(out: Path, errors: dict[str, FloatArray]) -> None:
    fig, ax = new_figure(7.0, 3.6)
    names = list(errors)
    data = [e[~np.isnan(e)] for e in errors.values()]
    ax.boxplot([d if d.size else np.array([np.nan]) for d in data], showfliers=True)
    ax.set_xticks(range(1, len(names) + 1), names, rotation=20, fontsize=8)
    ax.axhline(WRONG_DEG, color="r", lw=0.8, ls="--")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylabel("joint-angle error (deg)")
    for k, e in enumerate(errors.values()):
        ax.text(k + 1, 0.02, f"missing {np.isnan(e).mean():.0%}", ha="center", fontsize=7)
    save_figure(fig, out / "figures" / "errors")


# ---------------------------------------------------------------------- the study
def run_camera_study(config: CameraStudyConfig, out: str | Path) -> dict[str, Any]:
    """Run every condition, time the pipeline, write the figures and ``results.json``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "config.json", {"camera_study": to_jsonable(config)})
    start = time.perf_counter()
    rng = np.random.default_rng(config.seed)
    poses = random_poses(config.poses, rng)
    single = random_poses(config.poses, np.random.default_rng(config.seed + 1), one_finger=True)
    conditions: dict[str, Any] = {}
    errors: dict[str, FloatArray] = {}
    speed: dict[str, float] = {}
    for name in config.conditions:
        scene, settings = condition_setup(name, config)
        with HandCamera(scene) as camera:
            estimator = JointAngleEstimator(camera.camera, geometry=camera.world.geometry)
            cond_rng = np.random.default_rng([config.seed, CONDITIONS.index(name)])
            err, reasons = evaluate(
                camera, estimator, settings, single if name == "one_finger" else poses, cond_rng
            )
            if name == "box":
                speed = measure_speed(camera, estimator, poses, config.speed_frames)
        conditions[name] = summarise(err, reasons)
        errors[name] = err
    box = conditions["box"]
    results: dict[str, Any] = {
        "median_error_deg": box["median_error_deg"],
        "max_error_deg": box["max_error_deg"],
        "missing_rate": box["missing_rate"],
        "wrong_rate": box["wrong_rate"],
        "conditions": conditions,
        **speed,
        "targets": {
            "median_error_deg": 1.0,
            "max_error_deg": 3.0,
            "segment_fps": 2000.0,
            "render_fps": 200.0,
        },
        "poses": config.poses,
        "image_size": [SceneConfig().width_px, SceneConfig().height_px],
    }
    if config.closed_loop:
        results.update(_closed_loop(config, out))
    results["sequence"] = picture_sequence(out, demo_pose())
    _error_figure(out, errors)
    results["wall_s"] = time.perf_counter() - start
    atomic_write_json(out / "results.json", _finite(results))
    return results


def _closed_loop(config: CameraStudyConfig, out: Path) -> dict[str, Any]:
    """The closed-loop part (reused from ``closed_loop.json`` when its options match) and
    its figure, as flat results."""
    loop_config = ClosedLoopConfig(
        hands=config.loop_hands,
        train_trials=config.loop_train_trials,
        step_s=config.loop_step_s,
        rest_s=config.loop_rest_s,
        seed=config.seed,
    )
    path = out / "closed_loop.json"
    options = to_jsonable(loop_config)
    loop: dict[str, Any] | None = None
    if path.exists():
        saved = json.loads(path.read_text())
        if saved.get("options") == json.loads(json.dumps(options)):
            loop = saved["results"]
    if loop is None:
        loop = run_closed_loop(loop_config)
        atomic_write_json(path, {"options": options, "results": _finite(loop)})
    closed_loop_figure(loop, PAPER_FIG11, out / "figures" / "fig11_closed_loop")
    flat: dict[str, Any] = {}
    for protocol in PROTOCOLS:
        if protocol not in loop:
            continue
        # all fingers (the SMA study's protocol) without infix, one finger as "one_finger_"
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
        camera = runs.get("camera")
        if camera is not None:
            flat.update(
                {
                    f"closed_loop_{tag}missing_rate": camera["missing_rate"],
                    f"closed_loop_{tag}held_tick_rate": camera["held_tick_rate"],
                    f"closed_loop_{tag}held_tick_rate_moving": camera["held_tick_rate_moving"],
                    f"closed_loop_{tag}missing_rate_by_actuator": camera[
                        "missing_rate_by_actuator"
                    ],
                }
            )
    return {
        **flat,
        "closed_loop_noise_deg": loop_config.noise_deg,
        "paper_fig11_table": [
            {"desired_deg": d, "min_deg": lo, "max_deg": hi} for d, lo, hi in PAPER_FIG11
        ],
        "closed_loop_hands": loop["hands"],
        "closed_loop_joints": loop["joints"],
        "closed_loop_camera_rate_hz": loop["camera_rate_hz"],
    }


def _finite(value: Any) -> Any:
    """NaN and infinities as None (JSON has neither)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
