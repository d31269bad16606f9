"""Camera pipeline throughput at 160 × 120 on one thread, against issue 7's limits:
segmentation + angle estimation ≥ 2,000 frames/s, rendering + segmentation ≥ 200 frames/s.

Stages timed, interleaved round by round in one run (so that the machine's load falls on
all of them alike), over ``--frames`` random poses:
    segment              HSV thresholds + components (``MarkerSegmenter.blobs``)
    segment_fps          segment + joint angles (``JointAngleEstimator.estimate``)
    segment_fps_v0       the same with the first estimator (commit 732e047^, kept in
                         benchmarks/_angles_v0.py), the peer the speed-up is measured against
    render               MuJoCo offscreen render (EGL; llvmpipe on a machine without a GPU)
    render_fps           render + image model (brightness 16, saturation 255) + segment
    render_estimate_fps  the whole loop: render + image model + segment + angles
    segment_fps_side     segment + joint angles of the side camera's picture (issue 17)
    fused_segment_fps    both views' segment + angles + their fusion, per moment (its
                         ``_per_view`` is that times the two views: the per-view goal)

Two clocks: ``*_cpu`` is frames per CPU second of this process (all its threads, the GL
rasteriser's included): the rate of one dedicated core, what the limits ask for; the plain
keys are frames per wall second, which on a shared machine fall with the load (reported
next to them). Each figure is the median over ``--rounds`` rounds.

    MUJOCO_GL=egl LP_NUM_THREADS=1 python benchmarks/camera_speed.py --frames 300
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("LP_NUM_THREADS", "1")  # llvmpipe: one rasteriser thread

import cv2
import numpy as np

from neuromanip.runs import atomic_write_json
from neuromanip.studies.camera.study import random_poses
from neuromanip.vision.angles import JointAngleEstimator
from neuromanip.vision.camera import TUNED_SETTINGS, HandCamera
from neuromanip.vision.views import HandCameras, fused_estimator

LIMITS = {"segment_fps": 2000.0, "render_fps": 200.0, "segment_fps_side": 2000.0}


def _v0_estimator(camera: HandCamera) -> Any:
    """The first estimator (numpy on arrays per picture), for the side-by-side figure."""
    path = Path(__file__).parent / "_angles_v0.py"
    spec = importlib.util.spec_from_file_location("neuromanip_angles_v0", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.JointAngleEstimator(camera.camera, geometry=camera.world.geometry)


def one_round(work: Callable[[int], object], frames: int) -> tuple[float, float]:
    """(frames per wall second, frames per CPU second) of one pass of ``work(i)``."""
    wall, cpu = time.perf_counter(), time.process_time()
    for i in range(frames):
        work(i)
    return frames / (time.perf_counter() - wall), frames / (time.process_time() - cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).parent / "results" / "camera_speed.json"
    )
    args = parser.parse_args()
    cv2.setNumThreads(1)
    poses = random_poses(args.frames, np.random.default_rng(args.seed))
    n = len(poses)
    load_before = os.getloadavg()
    with HandCamera() as camera, HandCameras() as cameras:
        estimator = JointAngleEstimator(camera.camera, geometry=camera.world.geometry)
        fused = fused_estimator(cameras)
        views = [cameras.capture(p, TUNED_SETTINGS) for p in poses]
        old = _v0_estimator(camera)
        images = [camera.capture(p, TUNED_SETTINGS) for p in poses]
        differ = sum(
            not np.allclose(estimator.estimate(im).angles_rad, old.estimate(im).angles_rad,
                            atol=1e-9, equal_nan=True)
            for im in images
        )  # fmt: skip
        stages: dict[str, Callable[[int], object]] = {
            "segment": lambda i: estimator.segmenter.blobs(images[i]),
            "segment_fps": lambda i: estimator.estimate(images[i]),
            "segment_fps_v0": lambda i: old.estimate(images[i]),
            "render": lambda i: camera.render(poses[i]),
            "render_fps": lambda i: estimator.segmenter.blobs(
                camera.capture(poses[i], TUNED_SETTINGS)
            ),
            "render_estimate_fps": lambda i: estimator.estimate(
                camera.capture(poses[i], TUNED_SETTINGS)
            ),
            "segment_fps_side": lambda i: fused.estimators[1].estimate(views[i][1]),
            "fused_segment_fps": lambda i: fused.estimate(views[i]),
        }
        for work in stages.values():  # warm-up
            one_round(work, min(n, 20))
        samples: dict[str, list[tuple[float, float]]] = {k: [] for k in stages}
        for _ in range(args.rounds):
            for key, work in stages.items():
                samples[key].append(one_round(work, n))
        from OpenGL import GL

        renderer = GL.glGetString(GL.GL_RENDERER)
    rates: dict[str, float] = {}
    for key, values in samples.items():
        rates[key] = float(np.median([w for w, _ in values]))
        rates[f"{key}_cpu"] = float(np.median([c for _, c in values]))
    rates["fused_segment_fps_per_view_cpu"] = 2.0 * rates["fused_segment_fps_cpu"]
    rates["fused_segment_fps_per_view"] = 2.0 * rates["fused_segment_fps"]
    result = {
        **rates,
        "limits": LIMITS,
        "meets_cpu": {k: rates[f"{k}_cpu"] >= v for k, v in LIMITS.items()},
        "meets_wall": {k: rates[k] >= v for k, v in LIMITS.items()},
        "speedup_vs_v0_cpu": rates["segment_fps_cpu"] / rates["segment_fps_v0_cpu"],
        # pictures whose angles differ from the first estimator's (it let a lone PIP
        # candidate take another finger's blob; otherwise the same to 2e-15 rad)
        "frames_differing_from_v0": int(differ),
        "frames": n,
        "rounds": args.rounds,
        "gl_renderer": renderer.decode() if isinstance(renderer, bytes) else str(renderer),
        "lp_num_threads": os.environ.get("LP_NUM_THREADS"),
        "machine": f"{platform.machine()} {platform.processor()} {os.cpu_count()} CPUs",
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
    }
    atomic_write_json(args.out, result)
    print(f"{'stage':22s} {'CPU clock':>12s} {'wall clock':>12s}   limit")
    for key in stages:
        limit = LIMITS.get(key)
        note = f"{limit:.0f}" if limit else ""
        print(f"{key:22s} {rates[key + '_cpu']:9.0f} /s {rates[key]:9.0f} /s   {note}")
    print(
        f"speed-up of segmentation + angles vs the first estimator: "
        f"{result['speedup_vs_v0_cpu']:.2f}x (angles differ in {differ} of {n} pictures); load "
        f"{load_before[0]:.1f} -> {result['load_average_after'][0]:.1f}; GL renderer: "
        f"{result['gl_renderer']}; results: {args.out}"
    )


if __name__ == "__main__":
    main()
