"""How well the red markers give the joint angles: each condition's poses through the
camera and the estimator, the errors against the simulator's pose, the headline numbers.

An angle is *measured* if the estimator returns one; its error is against the
simulator's pose. ``missing_rate`` is the fraction not measured, ``wrong_rate`` the
fraction of measured angles off by more than ``claims.WRONG_DEG`` (3 deg).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.studies.camera.claims import WRONG_DEG
from neuromanip.studies.camera.conditions import condition_setup
from neuromanip.studies.camera.config import CONDITIONS, CameraStudyConfig
from neuromanip.vision.angles.estimator import JointAngleEstimator
from neuromanip.vision.angles.result import ESTIMATED_INDEX
from neuromanip.vision.camera import HandCamera, ImageModel

FloatArray = NDArray[np.float64]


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


def measure_condition(name: str, config: CameraStudyConfig, poses: FloatArray) -> dict[str, Any]:
    """Condition ``name`` over ``poses`` (its red objects and sensor noise seeded by
    ``[config.seed, index of the condition]``): ``summary`` (``summarise``) and the
    per-angle ``errors_deg`` ((poses, 12) lists, NaN where missing)."""
    scene, settings = condition_setup(name, config)
    with HandCamera(scene) as camera:
        estimator = JointAngleEstimator(camera.camera, geometry=camera.world.geometry)
        rng = np.random.default_rng([config.seed, CONDITIONS.index(name)])
        errors, reasons = evaluate(camera, estimator, settings, poses, rng)
    return {"summary": summarise(errors, reasons), "errors_deg": errors.tolist()}


def errors_of(phase: dict[str, Any]) -> FloatArray:
    """The (poses, 12) errors (deg) of a saved ``measure_condition`` (null -> NaN)."""
    return np.array(phase["errors_deg"], dtype=np.float64).reshape(-1, 12)
