"""How fast the camera pipeline runs (``benchmarks/camera_speed.py`` is the fuller
measurement).

``segment_fps`` is segmentation + angle estimation of a picture, ``render_fps``
rendering + image model + segmentation, ``render_estimate_fps`` the whole loop, all on
one thread (OpenCV's threads set to 1), frames per CPU second of the process (one
dedicated core); ``*_wall`` by the wall clock, with ``load_average``.
"""

from __future__ import annotations

import os
import time

import cv2
import numpy as np
from numpy.typing import NDArray

from neuromanip.studies.camera.conditions import condition_setup
from neuromanip.studies.camera.config import CameraStudyConfig
from neuromanip.vision.angles.estimator import JointAngleEstimator
from neuromanip.vision.camera import TUNED_SETTINGS, HandCamera

FloatArray = NDArray[np.float64]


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


def box_speed(config: CameraStudyConfig, poses: FloatArray) -> dict[str, float]:
    """``measure_speed`` in the headline condition (the green box) over ``poses``,
    ``config.speed_frames`` frames per stage."""
    scene, _ = condition_setup("box", config)
    with HandCamera(scene) as camera:
        estimator = JointAngleEstimator(camera.camera, geometry=camera.world.geometry)
        return measure_speed(camera, estimator, poses, config.speed_frames)
