"""The seed's Figures 13-18 at one pose: the pictures the card settings and the green box
give, written as PNGs, what the segmentation finds in each, and Fig. 18's recognised
joints; and every view of one all-fingers-alike pose with the markers each detects
(``views_picture``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from neuromanip.runs import atomic_write_bytes
from neuromanip.sim.sma.mjcf import SceneConfig, forward_kinematics, passive_pose_rad
from neuromanip.studies.camera.accuracy import touching_pairs
from neuromanip.studies.camera.config import CameraStudyConfig
from neuromanip.studies.camera.figures import sequence_figure, views_figure
from neuromanip.vision.angles.estimator import JointAngleEstimator
from neuromanip.vision.angles.result import ESTIMATED_INDEX, AngleEstimate
from neuromanip.vision.camera import (
    DARKENED_SETTINGS,
    NORMAL_SETTINGS,
    TUNED_SETTINGS,
    HandCamera,
    Image,
    ImageModel,
)
from neuromanip.vision.views import HandCameras, fused_estimator, views_by_name

FloatArray = NDArray[np.float64]
#: The pose of the views picture: every finger at MCP 45, PIP 20, DIP 30 deg, half closed,
#: where the seed's view loses every marker to its neighbours and the side camera does not.
ALIKE_FLEXION_DEG: tuple[float, float, float] = (45.0, 20.0, 30.0)


def write_png(path: Path, image: Image) -> None:
    """Write an RGB picture as a PNG, atomically."""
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


def picture_sequence(figures: Path, pose: FloatArray) -> dict[str, Any]:
    """Figures 13-18 of the seed at one pose, written into the folder ``figures``, and
    what the segmentation finds in each (red blobs and pixels, markers with a blob,
    angles measured)."""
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
        write_png(figures / f"{stem}.png", image)
        if stem == "fig17_saturation_255":
            write_png(figures / "fig18_recognised.png", recognised(image, estimate))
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
    sequence_figure(panels, info, figures / "sequence")
    return info


def views_picture(figures: Path, config: CameraStudyConfig) -> dict[str, Any]:
    """Every view (the seed's, then ``config.views``) of the fingers flexed alike
    (``ALIKE_FLEXION_DEG``) in the green box, tuned settings: each picture enlarged with
    its detected markers (``views_<camera>.png``, ``views.{png,svg}``); per view the joints
    measured and the touching marker pairs, and the fused joints measured."""
    pose = passive_pose_rad()
    pose[ESTIMATED_INDEX] = np.radians(np.tile(ALIKE_FLEXION_DEG, 4))
    with HandCameras(SceneConfig(), views_by_name(config.views)) as cameras:
        images = cameras.capture(pose, TUNED_SETTINGS)
        fused = fused_estimator(cameras, rule=config.fusion)
        estimate = fused.estimate(images)
        info: dict[str, Any] = {"fused_angles_measured": int((~estimate.missing).sum())}
        panels = []
        for v, name in enumerate(cameras.names):
            seen = estimate.views[v]
            big = recognised(images[v], seen)
            write_png(figures / f"views_{name}.png", big)
            pairs = touching_pairs(cameras.cameras[v], fused.estimators[v], pose, seen.missing)
            info[name] = {
                "angles_measured": int((~seen.missing).sum()),
                "touching": sorted(set(pairs)),
            }
            panels.append((name, big, f"{int((~seen.missing).sum())} of 12 angles"))
    views_figure(panels, figures / "views")
    return info
