"""What the estimator computes once per camera and hand (step 1 of the package notes): the
fingers' flexion planes and their homographies, the per-stage matching constants, the
markers and links that never move, the self-occlusion table (``_bias_table``), and the
plane geometry of a finger's chain that the later steps share."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import HandConfig
from neuromanip.sim.sma.mjcf import (
    HandGeometry,
    flexion_planes,
    forward_kinematics,
    passive_pose_rad,
)
from neuromanip.vision.angles.config import EstimatorConfig
from neuromanip.vision.angles.result import ESTIMATED_INDEX
from neuromanip.vision.camera import PinholeCamera
from neuromanip.vision.segment import MarkerSegmenter
from neuromanip.vision.segment_config import SegmentConfig

FloatArray = NDArray[np.float64]


class Calibration:
    """The calibrated constants of one camera and hand, as arrays and as Python floats for
    the per-picture loops (the base of ``JointAngleEstimator``)."""

    def __init__(
        self,
        camera: PinholeCamera,
        *,
        geometry: HandGeometry | None = None,
        passive_pose: ArrayLike | None = None,
        hand: HandConfig | None = None,
        config: EstimatorConfig | None = None,
        segment: SegmentConfig | None = None,
    ) -> None:
        self.camera = cam = camera
        self.geometry = geo = geometry or HandGeometry()
        self.config = cfg = config or EstimatorConfig()
        self.segmenter = MarkerSegmenter(segment)
        pose = passive_pose_rad() if passive_pose is None else np.asarray(passive_pose, float)
        if pose.shape != (20,) or not np.isfinite(pose).all():
            raise UserError(f"passive_pose must be 20 finite angles (rad), got {pose.shape}")
        self.passive_pose = pose.copy()
        self.passive_pose[ESTIMATED_INDEX] = 0.0
        limits = (hand or HandConfig()).limits_rad()
        self._limits = limits[ESTIMATED_INDEX].reshape(4, 3, 2)
        self._margin = math.radians(cfg.limit_margin_deg)
        self._links = geo.links_m()[1:]  # (4, 3) the fingers' links
        self._focal = math.sqrt(cam.fx * cam.fy)

        # 1. The fingers' flexion planes in the camera frame and their homographies.
        origin, e1, e2 = flexion_planes(geo, self.passive_pose[[0, 4, 8, 12, 16]])
        rot = cam.rotation
        self._o_cam = (origin[1:] - cam.position) @ rot.T  # (4, 3)
        self._e1_cam, self._e2_cam = e1[1:] @ rot.T, e2[1:] @ rot.T
        k = np.array([[cam.fx, 0.0, cam.cx], [0.0, cam.fy, cam.cy], [0.0, 0.0, 1.0]])
        #: plane (m, along e1/e2 from the knuckle) → image (px), per finger, (4, 3, 3)
        self.plane_to_image = np.einsum(
            "ij,fjk->fik", k, np.stack([self._e1_cam, self._e2_cam, self._o_cam], axis=2)
        )
        self.image_to_plane = np.linalg.inv(self.plane_to_image)
        self._to_plane_rows = self.image_to_plane.tolist()
        self._to_image_rows = self.plane_to_image.tolist()

        knuckle_z = self._o_cam[:, 2]
        marker_px = self._focal * geo.marker_radius_m / knuckle_z  # (4,)
        self._confusion_px = cfg.confusion * marker_px
        self._radial_loose_m = (
            (3.0 * cfg.residual_px + self._confusion_px) * knuckle_z / (self._focal)
        )
        self._confusion_rad = (
            self._confusion_px[:, None] * knuckle_z[:, None] / (self._focal * self._links)
        )

        # Markers that never move in the picture (the thumb's four and the four knuckles)
        # and the thumb's links.
        rest = forward_kinematics(geo, self.passive_pose)
        static = np.concatenate([rest[0], rest[1:, 0]])  # (8, 3)
        self._static_px, static_z = cam.project(static)
        self._static_z = static_z
        self._static_r = self._focal * geo.marker_radius_m / static_z
        self._static_r2 = self._static_r**2
        thumb_px, thumb_z = cam.project(rest[0])
        self._thumb_a, self._thumb_b = thumb_px[:3], thumb_px[1:]
        self._thumb_za, self._thumb_zb = thumb_z[:3], thumb_z[1:]
        self._thumb_r = self._focal * geo.link_radius_m / np.maximum(thumb_z[:3], thumb_z[1:])

        self._tilt, self._bias, self._visible = _bias_table(geo.link_radius_m / geo.marker_radius_m)

        # The same constants as Python floats for the per-picture loops.
        self._links_list: list[list[float]] = self._links.tolist()
        self._lo: list[list[float]] = self._limits[..., 0].tolist()
        self._hi: list[list[float]] = self._limits[..., 1].tolist()
        self._confusion_px_list: list[float] = self._confusion_px.tolist()
        self._confusion_rad_list: list[list[float]] = self._confusion_rad.tolist()
        self._radial_loose_list: list[float] = self._radial_loose_m.tolist()
        self._planes_cam = [
            (tuple(o), tuple(a), tuple(b))
            for o, a, b in zip(
                self._o_cam.tolist(), self._e1_cam.tolist(), self._e2_cam.tolist(), strict=True
            )
        ]
        # per finger and stage of the matching (``_candidates``): the link length, the
        # squared distances it may span, the flexion range with the confusion margin and
        # with the plain margin, the residual limits and the plane-to-image rows
        self._stage: list[list[tuple[Any, ...]]] = []
        for f in range(4):
            radial = self._radial_loose_list[f]
            stages = []
            for j in range(3):
                length = self._links_list[f][j]
                wide = self._margin + self._confusion_rad_list[f][j]
                lo, hi = self._lo[f][j], self._hi[f][j]
                stages.append(
                    (
                        length,
                        (length + radial) ** 2,
                        (length - radial) ** 2 if length > radial else -1.0,
                        lo - wide,
                        hi + wide,
                        lo - self._margin,
                        hi + self._margin,
                        cfg.residual_px,
                        cfg.residual_px + self._confusion_px_list[f],
                        self._to_image_rows[f],
                    )
                )
            self._stage.append(stages)
        self._tilt_list: list[float] = self._tilt.tolist()
        self._tilt_step = float(self._tilt[1] - self._tilt[0])
        self._bias_list: list[float] = self._bias.tolist()
        self._hidden_list: list[float] = (1.0 - self._visible).tolist()
        self._static_markers = [
            (float(u), float(v), float(z), float(r))
            for (u, v), z, r in zip(self._static_px, self._static_z, self._static_r, strict=True)
        ]
        self._thumb_links = [
            (*map(float, (*a, za, *b, zb, r)), -1, -1, *_box(a, b))
            for a, za, b, zb, r in zip(
                self._thumb_a,
                self._thumb_za,
                self._thumb_b,
                self._thumb_zb,
                self._thumb_r,
                strict=True,
            )
        ]

    # ------------------------------------------------------------------ geometry
    def _plane_chain(
        self, f: int, theta: list[float], m: int
    ) -> list[tuple[float, float, float, float]]:
        """Finger f's joints 1..m in its flexion plane: (x, y, px, py) with (x, y) the
        joint (m) and (px, py) = Σ_{i<=k} L_i (−sin φ_i, cos φ_i), the derivative of the
        joint's position along the chain's last heading (step 1 of the module notes)."""
        links = self._links_list[f]
        phi = x = y = px = py = 0.0
        out = []
        for k in range(m):
            phi += theta[k]
            c, s = math.cos(phi), math.sin(phi)
            length = links[k]
            x += length * c
            y += length * s
            px -= length * s
            py += length * c
            out.append((x, y, px, py))
        return out

    def _image_points(self, f: int, theta: list[float], m: int) -> list[tuple[float, float, float]]:
        """Image position (px) and depth (m) of finger f's knuckle and its first m markers
        at flexion ``theta``: (u, v, z) each."""
        (a, b, c), (d, e, g), (p, q, r) = self._to_image_rows[f]
        out = [(c / r, g / r, r)]
        for x, y, _, _ in self._plane_chain(f, theta, m):
            w = p * x + q * y + r  # the third row of K [R e1, R e2, R (o − c)]: the depth
            out.append(((a * x + b * y + c) / w, (d * x + e * y + g) / w, w))
        return out


def _box(a: ArrayLike, b: ArrayLike) -> tuple[float, float, float, float]:
    """The bounding box (u_min, u_max, v_min, v_max) of the image segment a–b."""
    ua, va = (float(x) for x in np.ravel(a))
    ub, vb = (float(x) for x in np.ravel(b))
    return min(ua, ub), max(ua, ub), min(va, vb), max(va, vb)


@functools.cache
def _bias_table(
    link_over_marker: float, n_tilt: int = 91, n_grid: int = 64
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Self-occlusion of a marker sphere (radius 1) by one link (radius ρ < 1) leaving its
    centre at a tilt γ towards the camera, seen orthographically along +z.

    Ray casting over a grid on the sphere's disc: the ray through disc point s is hidden if
    it enters the link's cylinder before it reaches the sphere's front surface. Returns the
    tilts γ (rad, 0 to just under 90°), the visible part's centroid offset along the link's
    image direction (sphere radii, ≤ 0) and the visible fraction of the disc.
    """
    tilt = np.linspace(0.0, math.radians(89.5), n_tilt)
    g = (np.arange(n_grid) + 0.5) / n_grid * 2.0 - 1.0
    gx, gy = np.meshgrid(g, g)
    inside = gx**2 + gy**2 < 1.0
    s = np.column_stack([gx[inside], gy[inside], np.zeros(int(inside.sum()))])
    front = -np.sqrt(1.0 - s[:, 0] ** 2 - s[:, 1] ** 2)  # the sphere's surface (view +z)
    view = np.array([0.0, 0.0, 1.0])
    bias, visible = np.zeros(n_tilt), np.zeros(n_tilt)
    for i, gamma in enumerate(tilt):
        axis = np.array([math.cos(gamma), 0.0, -math.sin(gamma)])  # towards the camera
        s_perp = s - np.outer(s @ axis, axis)
        v_perp = view - (view @ axis) * axis
        qa = float(v_perp @ v_perp)
        qb = s_perp @ v_perp
        qc = (s_perp * s_perp).sum(1) - link_over_marker**2
        disc = qb * qb - qa * qc
        entry = (-qb - np.sqrt(np.maximum(disc, 0.0))) / qa
        along = (s + entry[:, None] * view) @ axis
        seen = ~((disc > 0) & (entry < front) & (along >= 0))
        bias[i] = float(s[seen, 0].mean()) if seen.any() else 0.0
        visible[i] = float(seen.mean())
    tilt.setflags(write=False)
    bias.setflags(write=False)
    visible.setflags(write=False)
    return tilt, bias, visible
