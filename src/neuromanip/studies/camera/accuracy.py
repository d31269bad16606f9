"""How well the red markers give the joint angles: each condition's poses through every
view and its estimator, fused (``vision.angles.fusion``), the errors against the
simulator's pose, the headline numbers, for the fused readings and for the seed's view
alone.

An angle is *measured* if the estimator returns one; its error is against the
simulator's pose. ``missing_rate`` is the fraction not measured, ``missing_rate_moving``
the same over the joints the SMA wires pull (each finger's MCP and DIP: the closed loop's
readings), ``wrong_rate`` the fraction of measured angles off by more than
``claims.WRONG_DEG`` (3 deg). ``touching`` says why the seed's view misses a marker: the
marker pairs (by the poses' true projections) whose discs touch or overlap there.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.sma.mjcf import MARKER_NAMES, forward_kinematics
from neuromanip.studies.camera.claims import WRONG_DEG
from neuromanip.studies.camera.conditions import condition_setup
from neuromanip.studies.camera.config import CONDITIONS, CameraStudyConfig
from neuromanip.vision.angles.estimator import JointAngleEstimator
from neuromanip.vision.angles.fusion import FusedEstimator
from neuromanip.vision.angles.result import ESTIMATED_INDEX, ESTIMATED_JOINTS
from neuromanip.vision.camera import ImageModel, PinholeCamera
from neuromanip.vision.views import HandCameras, fused_estimator, views_by_name

FloatArray = NDArray[np.float64]
#: Columns of the joints the SMA wires pull (MCP and DIP of each finger) in the 12.
MOVING: tuple[int, ...] = tuple(
    k for k, name in enumerate(ESTIMATED_JOINTS) if name.endswith((".mcp", ".dip"))
)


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
        "missing_rate_moving": float(1.0 - measured[:, list(MOVING)].mean()),
        "median_error_deg": float(np.median(ok)) if ok.size else None,
        "p95_error_deg": float(np.percentile(ok, 95)) if ok.size else None,
        "max_error_deg": float(ok.max()) if ok.size else None,
        "wrong_rate": float((ok > WRONG_DEG).mean()) if ok.size else 0.0,
        "wrong": int((ok > WRONG_DEG).sum()),
        "missing_by_reason": counts,
        "median_error_deg_by_joint": per_joint,
        "missing_rate_by_kind": {
            kind: float(1.0 - measured[:, j::3].mean())
            for j, kind in enumerate(("mcp", "pip", "dip"))
        },
    }


def touching_pairs(
    camera: PinholeCamera, estimator: JointAngleEstimator, pose: FloatArray, missing: Any
) -> list[str]:
    """For each joint the view misses, the marker at the distal end of its link (MCP: the
    PIP marker, PIP: the DIP marker, DIP: the fingertip's) and the nearest other marker,
    if their discs (true projections) come within the estimator's clearance:
    ``"index.pip~middle.pip"``, names sorted."""
    uv, z = camera.project(forward_kinematics(estimator.geometry, pose).reshape(20, 3))
    radius = estimator._focal * estimator.geometry.marker_radius_m / z
    gap = estimator.config.clearance_px
    out = []
    for f in range(4):
        for j in range(3):
            if not missing[3 * f + j]:
                continue
            me = 4 * (f + 1) + j + 1  # digits thumb first; markers mcp, pip, dip, tip
            dist = np.hypot(*(uv - uv[me]).T) - radius - radius[me]
            dist[me] = np.inf
            k = int(np.argmin(dist))
            if dist[k] < gap:
                out.append("~".join(sorted((MARKER_NAMES[me], MARKER_NAMES[k]))))
    return out


def evaluate(
    cameras: HandCameras,
    fused: FusedEstimator,
    settings: ImageModel,
    poses: FloatArray,
    rng: np.random.Generator,
) -> dict[str, Any]:
    """Per pose the fused and every view's errors (deg, NaN where missing) and reasons,
    and the seed's view's touching marker pairs."""
    n_views = len(fused.estimators)
    errors = np.full((len(poses), 12), np.nan)
    view_errors = np.full((n_views, len(poses), 12), np.nan)
    reasons: list[tuple[str, ...]] = []
    view_reasons: list[list[tuple[str, ...]]] = [[] for _ in range(n_views)]
    touching: dict[str, int] = {}
    for i, pose in enumerate(poses):
        cameras.world.place_red_objects(rng)
        estimate = fused.estimate(cameras.capture(pose, settings, rng))
        truth = pose[ESTIMATED_INDEX]
        errors[i] = np.degrees(np.abs(estimate.angles_rad - truth))
        reasons.append(estimate.reasons)
        for v, seen in enumerate(estimate.views):
            view_errors[v, i] = np.degrees(np.abs(seen.angles_rad - truth))
            view_reasons[v].append(seen.reasons)
        for pair in touching_pairs(
            cameras.cameras[0], fused.estimators[0], pose, estimate.views[0].missing
        ):
            touching[pair] = touching.get(pair, 0) + 1
    return {
        "errors": errors,
        "reasons": reasons,
        "view_errors": view_errors,
        "view_reasons": view_reasons,
        "touching": dict(sorted(touching.items(), key=lambda kv: -kv[1])[:8]),
    }


def measure_condition(name: str, config: CameraStudyConfig, poses: FloatArray) -> dict[str, Any]:
    """Condition ``name`` over ``poses`` (its red objects and sensor noise seeded by
    ``[config.seed, index of the condition]``) through the seed's camera and
    ``config.views``, fused by ``config.fusion``: ``summary`` (fused, ``summarise``),
    ``single_view`` (the seed's view alone), ``views`` (each view's summary, by camera
    name), ``touching`` and the per-angle ``errors_deg`` / ``errors_deg_single_view``
    ((poses, 12) lists, NaN where missing)."""
    scene, settings = condition_setup(name, config)
    with HandCameras(scene, views_by_name(config.views)) as cameras:
        fused = fused_estimator(cameras, rule=config.fusion)
        rng = np.random.default_rng([config.seed, CONDITIONS.index(name)])
        out = evaluate(cameras, fused, settings, poses, rng)
        names = cameras.names
    views = {
        cam: summarise(out["view_errors"][v], out["view_reasons"][v]) for v, cam in enumerate(names)
    }
    return {
        "summary": summarise(out["errors"], out["reasons"]),
        "single_view": views[names[0]],
        "views": views,
        "touching": out["touching"],
        "errors_deg": out["errors"].tolist(),
        "errors_deg_single_view": out["view_errors"][0].tolist(),
    }


def errors_of(phase: dict[str, Any], key: str = "errors_deg") -> FloatArray:
    """The (poses, 12) errors (deg) of a saved ``measure_condition`` (null -> NaN)."""
    return np.array(phase[key], dtype=np.float64).reshape(-1, 12)
