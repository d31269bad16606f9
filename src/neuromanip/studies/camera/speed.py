"""How fast the camera pipeline runs (``benchmarks/camera_speed.py`` is the fuller
measurement of the seed's view).

``segment_fps`` is segmentation + angle estimation of a picture of the seed's view,
``render_fps`` rendering + image model + segmentation, ``render_estimate_fps`` the whole
loop, all of the seed's view; with added views, ``segment_fps_by_view`` is the same
``segment_fps`` for each view (the goal is per view), ``fused_segment_fps`` segmentation +
angles of every view + the fusion per moment (so ``fused_segment_fps_per_view`` =
``fused_segment_fps`` x views) and ``fused_render_estimate_fps`` the whole loop of every
view. All on one thread (OpenCV's threads set to 1), frames per CPU second of the process
(one dedicated core); ``*_wall`` by the wall clock, with ``load_average``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from neuromanip.studies.camera.conditions import condition_setup
from neuromanip.studies.camera.config import CameraStudyConfig
from neuromanip.vision.angles.estimator import JointAngleEstimator
from neuromanip.vision.angles.fusion import FusedEstimator
from neuromanip.vision.camera import TUNED_SETTINGS, HandCamera
from neuromanip.vision.views import HandCameras, fused_estimator, views_by_name

FloatArray = NDArray[np.float64]


def _timed(work: Callable[[int], Any], frames: int) -> tuple[float, float]:
    """Frames per CPU second and per wall second of ``work(i)`` for i < frames."""
    wall, cpu = time.perf_counter(), time.process_time()
    for i in range(frames):
        work(i)
    return frames / max(time.process_time() - cpu, 1e-9), frames / (time.perf_counter() - wall)


def measure_speed(
    camera: HandCamera,
    estimator: JointAngleEstimator,
    poses: FloatArray,
    frames: int,
    cameras: HandCameras | None = None,
    fused: FusedEstimator | None = None,
) -> dict[str, Any]:
    """Frames per second of the seed's view (``segment_fps``, ``render_fps``,
    ``render_estimate_fps``) and, given ``cameras`` and ``fused``, of every view and the
    fused pipeline (module notes), on one thread (OpenCV's threads set to 1; the GL
    rasteriser's own thread counts in the CPU clock). Each by the CPU clock of this process
    (frames per CPU second: the rate of one dedicated core) and, as ``*_wall``, by the wall
    clock, which on a shared machine falls with the load."""
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    out: dict[str, Any] = {}
    try:
        pose_list = [poses[i % len(poses)] for i in range(frames)]
        images = [camera.capture(p, TUNED_SETTINGS) for p in pose_list[: min(frames, 64)]]
        stages: dict[str, Callable[[int], Any]] = {
            "segment_fps": lambda i: estimator.estimate(images[i % len(images)]),
            "render_fps": lambda i: estimator.segmenter.blobs(
                camera.capture(pose_list[i], TUNED_SETTINGS)
            ),
            "render_estimate_fps": lambda i: estimator.estimate(
                camera.capture(pose_list[i], TUNED_SETTINGS)
            ),
        }
        if cameras is not None and fused is not None:
            views = [cameras.capture(p, TUNED_SETTINGS) for p in pose_list[: min(frames, 64)]]
            by_view = []
            for v, est in enumerate(fused.estimators):

                def one_view(i: int, v: int = v, est: JointAngleEstimator = est) -> Any:
                    return est.estimate(views[i % len(views)][v])

                by_view.append(_timed(one_view, frames)[0])
            out["segment_fps_by_view"] = dict(zip(cameras.names, by_view, strict=True))
            out["segment_fps_slowest_view"] = min(by_view)
            stages["fused_segment_fps"] = lambda i: fused.estimate(views[i % len(views)])
            stages["fused_render_estimate_fps"] = lambda i: fused.estimate(
                cameras.capture(pose_list[i], TUNED_SETTINGS)
            )
        for key, work in stages.items():
            out[key], out[f"{key}_wall"] = _timed(work, frames)
        if fused is not None and "fused_segment_fps" in out:
            out["fused_segment_fps_per_view"] = out["fused_segment_fps"] * len(fused.estimators)
    finally:
        cv2.setNumThreads(threads)
    out["load_average"] = os.getloadavg()[0]
    return out


def box_speed(config: CameraStudyConfig, poses: FloatArray) -> dict[str, Any]:
    """``measure_speed`` in the headline condition (the green box) over ``poses``,
    ``config.speed_frames`` frames per stage, the seed's view and ``config.views``."""
    scene, _ = condition_setup("box", config)
    with HandCamera(scene) as camera, HandCameras(scene, views_by_name(config.views)) as cams:
        estimator = JointAngleEstimator(camera.camera, geometry=camera.world.geometry)
        fused = fused_estimator(cams, rule=config.fusion)
        return measure_speed(camera, estimator, poses, config.speed_frames, cams, fused)
