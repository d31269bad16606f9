"""Joint angles from the red markers (seed 002, section 7): blob centroids → marker image
positions → flexion angles, through the calibrated camera and the hand's kinematics.

What is measured
    The twelve flexion joints of the four long fingers (``ESTIMATED_JOINTS``: ``mcp``,
    ``pip``, ``dip`` of index, middle, ring and little), the joints the SMA wires move. The
    sideways joints and the thumb are not driven: they hold the pose they were set to
    (``passive_pose_rad``), which the estimator is given, like the camera and the link
    lengths. Nothing is tuned by hand: the camera's intrinsics and pose are read from the
    simulator's camera (``camera.camera_from_mujoco``), the geometry from ``HandGeometry``.

Method
    1. Plane homographies. A finger flexes in a plane through its knuckle (MCP) spanned by
       the straight finger's direction e1 and the flexion direction e2
       (``flexion_planes``): a joint at chain heading φ_k = θ_1 + … + θ_k lies at
       Σ L_k (cos φ_k, sin φ_k) in that plane. The camera maps the plane to the image by
       the homography H = K [R e1, R e2, R (o − c)], so H⁻¹ takes a blob centroid to the
       plane point it shows (and H's third row gives that point's depth).
    2. Matching, per finger, proximal to distal: the PIP marker is a blob at the proximal
       link's length from the knuckle (image residual ≤ ``residual_px``) at a flexion
       within the joint's limits (± ``limit_margin_deg``); the DIP marker a blob at the
       middle link's length from the fitted PIP joint, the fingertip one at the distal
       link's length from the DIP joint. Every branch is followed; the longest chains win
       and a marker is accepted only where they all agree on its blob. A stage is not
       accepted if a misshapen blob (merged or part hidden) lies near where the marker
       should be: that blob may be the marker, displaced. Blobs on the markers that never
       move (thumb, knuckles) are theirs. Fingers are settled together: a blob one finger
       takes for certain leaves the others' chains, and a blob that another finger's
       chains of two or more markers could take is not used (``exclusive``). A lone PIP
       marker is not enough (it may be the DIP or the tip with the PIP hidden: at a PIP
       angle near 106° the DIP lies at the proximal link's length from the knuckle).
    3. Fit. First each marker's direction from the fitted previous joint; then
       Gauss–Newton on the image residuals of all of a finger's matched markers, which
       also uses their distances along the links. Each marker's own links hide part of its
       sphere and pull the blob's centroid off the joint centre; that offset is modelled
       (``_bias_table``, ray casting) and removed from the centroids before the fit.
    4. Checks, so that an occluded or merged marker makes its angles missing, never wrong:
       a blob claimed twice; a disc not wholly inside the picture; a blob area outside
       [``area_ratio_min``, ``area_ratio_max``] × the visible disc area π (f r / Z)² (less
       what the marker's own links hide), or a bounding box wider than ``size_ratio_max`` ×
       the diameter; and, from the fitted pose, another marker's disc within
       ``clearance_px`` of its disc (the blobs touch) or a link in front of it that close.
       A rejected marker drops the angles that depend on it (MCP needs PIP and DIP; PIP
       needs PIP and DIP; DIP needs PIP, DIP and tip).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.config import check_range, knob
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import JOINT_NAMES, HandConfig
from neuromanip.sim.sma.mjcf import (
    FINGERS,
    HandGeometry,
    HandScene,
    SceneConfig,
    flexion_planes,
    forward_kinematics,
    passive_pose_rad,
)
from neuromanip.vision.camera import Image, PinholeCamera, camera_from_mujoco, check_image
from neuromanip.vision.segment import Blobs, MarkerSegmenter, SegmentConfig

FloatArray = NDArray[np.float64]

_LOWER = np.tril(np.ones((3, 3)))
_EYE = np.eye(3)
FLEXIONS: tuple[str, ...] = ("mcp", "pip", "dip")
#: The joints the camera measures, in this order everywhere (finger by finger).
ESTIMATED_JOINTS: tuple[str, ...] = tuple(f"{f}.{j}" for f in FINGERS for j in FLEXIONS)
#: Their indices in the 20-DOF pose.
ESTIMATED_INDEX: NDArray[np.int64] = np.array(
    [JOINT_NAMES.index(name) for name in ESTIMATED_JOINTS], dtype=np.int64
)
#: Why an angle is missing.
MISSING_REASONS: tuple[str, ...] = (
    "not_found",  # no blob where the marker can be
    "ambiguous",  # more than one blob could be the marker
    "shared",  # the blob is claimed by two markers
    "border",  # the marker's disc is not wholly inside the picture
    "area",  # the blob's area is not one whole marker's
    "shape",  # the blob's bounding box is too large
    "occluded",  # the fitted pose puts another marker or a link on the marker's disc
)


@dataclasses.dataclass(frozen=True)
class EstimatorConfig:
    """Tolerances of the marker matching and of the occlusion checks."""

    residual_px: float = knob(
        1.2, "largest distance (px) between a blob centroid and the fitted marker"
    )
    limit_margin_deg: float = knob(
        4.0, "a matched joint may lie this far outside its limits (deg); then clipped"
    )
    area_ratio_min: float = knob(
        0.70,
        "smallest blob area / visible marker disc area (-); unoccluded markers measure "
        "0.72-0.91 (1st-99th percentile): the thresholds cut the dark rim",
    )
    area_ratio_max: float = knob(0.95, "largest blob area / visible marker disc area (-)")
    size_ratio_max: float = knob(
        1.02,
        "largest blob bounding-box side / marker diameter (-); unoccluded markers: <= 1.03 "
        "(99th percentile); a marker partly merged with one behind it grows",
    )
    clearance_px: float = knob(
        1.0, "gap (px) required between a used marker's disc and anything that may touch it"
    )
    confusion: float = knob(
        1.0,
        "a misshapen blob (merged or part hidden) within this many marker radii (plus "
        "residual_px) of where a marker should be makes its match uncertain",
    )
    exclusive: bool = knob(
        True, "a blob that another finger's chains of two or more markers could take is unused"
    )

    def __post_init__(self) -> None:
        owner = "EstimatorConfig"
        check_range(owner, "residual_px", self.residual_px, 0.01, 50.0)
        check_range(owner, "limit_margin_deg", self.limit_margin_deg, 0.0, 45.0)
        check_range(owner, "area_ratio_min", self.area_ratio_min, 0.0, 1.0)
        check_range(owner, "area_ratio_max", self.area_ratio_max, self.area_ratio_min, 100.0)
        check_range(owner, "size_ratio_max", self.size_ratio_max, 0.1, 100.0)
        check_range(owner, "clearance_px", self.clearance_px, -10.0, 50.0)
        check_range(owner, "confusion", self.confusion, 0.0, 10.0)


@dataclasses.dataclass(frozen=True)
class AngleEstimate:
    """One picture's result.

    ``angles_rad``: (12,) in ``ESTIMATED_JOINTS`` order, NaN where missing;
    ``markers_px``: (4, 3, 2) fitted image positions of each finger's PIP, DIP and tip
    markers (NaN where not measured); ``reasons``: per joint, ``""`` if measured, else one
    of ``MISSING_REASONS``.
    """

    angles_rad: FloatArray
    markers_px: FloatArray
    reasons: tuple[str, ...]

    def as_dict(self) -> dict[str, float | None]:
        """Angles (rad) by joint name, ``None`` for missing ones."""
        return {
            name: (None if math.isnan(value) else float(value))
            for name, value in zip(ESTIMATED_JOINTS, self.angles_rad.tolist(), strict=True)
        }

    @property
    def missing(self) -> NDArray[np.bool_]:
        """True where an angle is missing, (12,)."""
        return np.isnan(self.angles_rad)


@dataclasses.dataclass(frozen=True)
class _Frame:
    """One picture's blobs as plain lists (fast scalar access in the matching loops)."""

    plane: list[dict[int, tuple[float, float]]]  # per finger, usable blob: (e1, e2) point (m)
    centroids: list[list[float]]
    areas: list[int]
    sizes: list[int]  # larger bounding-box side (px)
    usable: list[list[tuple[int, float, float, float, float]]]  # per finger, valid blobs:
    # (index, plane x, plane y, centroid x, centroid y)


class JointAngleEstimator:
    """Marker blobs → flexion angles for one calibrated camera and hand (see module notes)."""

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

    # ------------------------------------------------------------------ public API
    def estimate(self, image: Image) -> AngleEstimate:
        """Angles from an RGB picture of the calibrated size."""
        check_image(image, width=self.camera.width, height=self.camera.height)
        return self.estimate_from_blobs(self.segmenter.blobs(image))

    def estimate_from_blobs(self, blobs: Blobs) -> AngleEstimate:
        """Angles from already segmented blobs.

        Per picture the work is a dozen blobs and at most twelve markers, so steps 2-4 run
        as plain Python on floats, finger by finger (numpy's per-call cost on arrays this
        small is larger than the arithmetic)."""
        chains: list[tuple[int, ...]] = [()] * 4
        reasons = [["not_found"] * 3 for _ in range(4)]
        if len(blobs):
            chains, reasons = self._match(blobs)
        centroids = blobs.centroids.tolist()
        theta: list[list[float]] = [[0.0, 0.0, 0.0] for _ in range(4)]
        visible: list[list[float]] = [[1.0, 1.0, 1.0] for _ in range(4)]
        points: list[list[tuple[float, float, float]]] = [[] for _ in range(4)]
        for f, chain in enumerate(chains):
            if chain:
                # 3. Fit, with each marker's centroid less its self-occlusion offset.
                target = [centroids[b] for b in chain]
                theta[f] = self._sequential_finger(f, target)
                shift, visible[f] = self._occlusion_finger(f, theta[f], len(chain))
                target = [[t[0] - s[0], t[1] - s[1]] for t, s in zip(target, shift, strict=False)]
                for _ in range(2):
                    theta[f] = self._gauss_newton_finger(f, theta[f], target)
            points[f] = self._image_points(f, theta[f], len(chain))
        # 4. Checks.
        why = self._reject(blobs, chains, points, visible)
        out: list[str] = []
        for f in range(4):
            for j in range(3):
                if not reasons[f][j]:
                    bad = [why[f][k] for k in range(j + 1) if why[f][k]]
                    reasons[f][j] = bad[0] if bad else ""
            if not reasons[f][0] and reasons[f][1]:
                reasons[f][0] = reasons[f][1]  # the PIP marker needs the DIP's confirmation
            out.extend(reasons[f])
        nan = math.nan
        angles = [theta[k // 3][k % 3] if not out[k] else nan for k in range(12)]
        markers = [  # the measured ones are a prefix of each finger's markers
            points[k // 3][k % 3 + 1][:2] if not out[k] else (nan, nan) for k in range(12)
        ]
        return AngleEstimate(
            angles_rad=np.array(angles),
            markers_px=np.array(markers).reshape(4, 3, 2),
            reasons=tuple(out),
        )

    def pose_from_angles(self, angles_rad: ArrayLike) -> FloatArray:
        """The 20-DOF pose (rad) of twelve flexion angles (NaN → 0) and the passive pose."""
        pose = self.passive_pose.copy()
        pose[ESTIMATED_INDEX] = np.nan_to_num(np.asarray(angles_rad, dtype=np.float64).ravel())
        return pose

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

    # ------------------------------------------------------------------ 2. matching
    def _match(self, blobs: Blobs) -> tuple[list[tuple[int, ...]], list[list[str]]]:
        """The blobs of each finger's PIP, DIP and tip markers (a chain, proximal first,
        possibly empty) and why the rest are missing."""
        centroids = blobs.centroids.tolist()
        gap = blobs.centroids[:, None, :] - self._static_px[None]
        static = ((gap * gap).sum(-1) < self._static_r2).any(axis=1).tolist()
        usable: list[list[tuple[int, float, float, float, float]]] = [[], [], [], []]
        plane: list[dict[int, tuple[float, float]]] = [{}, {}, {}, {}]
        for k, (cx, cy) in enumerate(centroids):
            if static[k]:
                continue  # a static marker's blob is its own
            for f, ((a, b, c), (d, e, g), (p, q, r)) in enumerate(self._to_plane_rows):
                w = p * cx + q * cy + r
                if w > 0:  # the blob's ray meets the plane in front of the camera
                    x, y = (a * cx + b * cy + c) / w, (d * cx + e * cy + g) / w
                    usable[f].append((k, x, y, cx, cy))
                    plane[f][k] = (x, y)
        frame = _Frame(
            plane=plane,
            centroids=centroids,
            areas=blobs.areas.tolist(),
            sizes=blobs.sizes.max(-1).tolist(),
            usable=usable,
        )
        trees = [self._chains(f, frame) for f in range(4)]
        chains: list[tuple[int, ...]] = []
        reasons = []
        for f, (chain, reason) in enumerate(_resolve(trees, exclusive=self.config.exclusive)):
            if len(chain) < 2:  # a lone PIP candidate does not identify itself
                chain, reason = (), ("ambiguous" if chain else reason)
            elif self._may_be_dip(f, frame, chain[0]):
                chain, reason = (), "ambiguous"
            chains.append(chain)
            reasons.append([""] * len(chain) + [reason] * (3 - len(chain)))
        return chains, reasons

    def _may_be_dip(self, f: int, frame: _Frame, blob: int) -> bool:
        """Whether finger f's PIP candidate ``blob`` may be its DIP marker with the PIP
        marker displaced (merged): at a PIP angle near 106 deg the DIP lies at the
        proximal link's length from the knuckle too. True if a misshapen blob lies within
        two marker radii (+ ``residual_px``) of where that PIP would be."""
        l1, l2 = self._links_list[f][0], self._links_list[f][1]
        dx, dy = frame.plane[f][blob]
        rho = math.hypot(dx, dy)
        if rho <= 0.0:
            return False
        a = (rho * rho + l1 * l1 - l2 * l2) / (2.0 * rho)
        if abs(a) > l1:
            return False
        h = math.sqrt(l1 * l1 - a * a)
        ux, uy = dx / rho, dy / rho
        (lo1, lo2, _), (hi1, hi2, _) = self._lo[f], self._hi[f]
        (p, q, r), (s, t, u), (v, w, z) = self._to_image_rows[f]
        reach = self.config.residual_px + 2.0 * self._confusion_px_list[f]
        margin = self._margin
        for sign in (1.0, -1.0):
            px, py = a * ux - sign * h * uy, a * uy + sign * h * ux  # the PIP joint
            theta1 = math.atan2(py, px)
            theta2 = math.atan2(dy - py, dx - px) - theta1
            theta2 = (theta2 + math.pi) % (2 * math.pi) - math.pi
            if not (lo1 - margin <= theta1 <= hi1 + margin):
                continue
            if not (lo2 - margin <= theta2 <= hi2 + margin):
                continue
            depth = v * px + w * py + z
            ix, iy = (p * px + q * py + r) / depth, (s * px + t * py + u) / depth
            for k, (cx, cy) in enumerate(frame.centroids):
                if (
                    k != blob
                    and math.hypot(cx - ix, cy - iy) <= reach
                    and self._odd(frame, k, depth)
                ):
                    return True
        return False

    def _odd(self, frame: _Frame, k: int, depth: float) -> bool:
        """Whether blob k is not one whole marker at ``depth`` (m): merged (too large) or
        mostly hidden (too small); only such a blob can be a marker displaced."""
        cfg = self.config
        radius = self._focal * self.geometry.marker_radius_m / depth
        ratio = frame.areas[k] / (math.pi * radius * radius)
        return bool(
            ratio > cfg.area_ratio_max
            or ratio < 0.5 * cfg.area_ratio_min
            or frame.sizes[k] > cfg.size_ratio_max * 2.0 * radius
        )

    def _candidates(
        self,
        f: int,
        j: int,
        point: tuple[float, float],
        heading: float,
        frame: _Frame,
    ) -> tuple[list[tuple[int, float]], bool]:
        """Blobs that can be marker j + 1 of finger f, given the previous joint's plane
        point and the chain's heading: (blob index, flexion angle) pairs; and whether a
        misshapen blob lies close enough to be this marker displaced (then the stage is
        uncertain)."""
        length, far2, near2, wide_lo, wide_hi, lo, hi, strict_px, loose_px, rows = self._stage[f][j]
        (a, b, c), (d, e, g), (p, q, r) = rows
        px, py = point
        found: list[tuple[int, float]] = []
        uncertain = False
        for k, bx, by, cx, cy in frame.usable[f]:
            dx, dy = bx - px, by - py
            dist2 = dx * dx + dy * dy
            if dist2 > far2 or dist2 < near2:  # |distance − link length| > radial
                continue
            direction = math.atan2(dy, dx)
            theta = (direction - heading + math.pi) % (2 * math.pi) - math.pi
            if theta < wide_lo or theta > wide_hi:
                continue
            # the exact test, in the image: the marker placed on the link vs the centroid
            scale = length / math.sqrt(dist2)
            mx, my = px + scale * dx, py + scale * dy
            w = p * mx + q * my + r
            res = math.hypot((a * mx + b * my + c) / w - cx, (d * mx + e * my + g) / w - cy)
            if res <= strict_px and lo <= theta <= hi:
                found.append((k, theta))
            elif res <= loose_px and not uncertain:
                uncertain = self._odd(frame, k, w)  # w is the plane point's depth
        return found, uncertain

    def _chains(self, f: int, frame: _Frame) -> list[tuple[int, ...]]:
        """Every chain of candidate blobs for finger f's PIP, DIP and tip markers, each
        followed as far as it goes (the leaves of the search tree). An uncertain stage adds
        a chain with -1 from there on, so that no marker is accepted at that stage."""
        leaves: list[tuple[int, ...]] = []
        frontier: list[tuple[tuple[int, ...], tuple[float, float], float]] = [((), (0.0, 0.0), 0.0)]
        for j in range(3):
            grown = []
            lo, hi = self._lo[f][j], self._hi[f][j]
            length = self._links_list[f][j]
            for chain, point, heading in frontier:
                found, uncertain = self._candidates(f, j, point, heading, frame)
                if uncertain:
                    leaves.append(chain + (-1,) * (3 - len(chain)))
                elif not found:
                    leaves.append(chain)
                for b, theta in found:
                    h = heading + min(max(theta, lo), hi)
                    nxt = (point[0] + length * math.cos(h), point[1] + length * math.sin(h))
                    grown.append(((*chain, b), nxt, h))
            frontier = grown
            if not frontier:
                break
        leaves.extend(chain for chain, _, _ in frontier)
        return leaves

    # ------------------------------------------------------------------ 3. fit
    def _sequential_finger(self, f: int, target: list[list[float]]) -> list[float]:
        """Each matched marker's direction from the fitted previous joint (rad, 3 angles;
        0 after the matched ones)."""
        (a, b, c), (d, e, g), (p, q, r) = self._to_plane_rows[f]
        links, lo, hi = self._links_list[f], self._lo[f], self._hi[f]
        theta = [0.0, 0.0, 0.0]
        heading = px = py = 0.0
        for j, (x, y) in enumerate(target):
            w = p * x + q * y + r
            dx, dy = (a * x + b * y + c) / w - px, (d * x + e * y + g) / w - py
            t = (math.atan2(dy, dx) - heading + math.pi) % (2 * math.pi) - math.pi
            t = min(max(t, lo[j]), hi[j])
            theta[j] = t
            heading += t
            px += links[j] * math.cos(heading)
            py += links[j] * math.sin(heading)
        return theta

    def _gauss_newton_finger(
        self, f: int, theta: list[float], target: list[list[float]]
    ) -> list[float]:
        """One Gauss–Newton step for finger f: the angles of its m (≤ 3) matched markers
        minimising Σ |target − x(θ)|², x the projected joint centres; clipped to the
        limits. The others stay. Written out for three unknowns (normal matrix entries
        n_ih, gradient g_i), since it runs a few times per picture."""
        m = len(target)
        (a, b, c), (d, e, g), (p, q, r) = self._to_image_rows[f]
        chain = self._plane_chain(f, theta, m)
        n00 = n01 = n02 = n11 = n12 = n22 = g0 = g1 = g2 = 0.0
        for k, (x, y, px, py) in enumerate(chain):
            w = p * x + q * y + r
            u, v = (a * x + b * y + c) / w, (d * x + e * y + g) / w
            ru, rv = target[k][0] - u, target[k][1] - v
            # d image / d plane point: the homography's Jacobian
            j00, j01 = (a - u * p) / w, (b - u * q) / w
            j10, j11 = (d - v * p) / w, (e - v * q) / w
            # d plane point k / d θ_i = Σ_{m=i..k} L_m (−sin φ_m, cos φ_m): columns i ≤ k
            c0u, c0v = j00 * px + j01 * py, j10 * px + j11 * py
            n00 += c0u * c0u + c0v * c0v
            g0 += c0u * ru + c0v * rv
            if k == 0:
                continue
            dx, dy = px - chain[0][2], py - chain[0][3]
            c1u, c1v = j00 * dx + j01 * dy, j10 * dx + j11 * dy
            n01 += c0u * c1u + c0v * c1v
            n11 += c1u * c1u + c1v * c1v
            g1 += c1u * ru + c1v * rv
            if k == 1:
                continue
            dx, dy = px - chain[1][2], py - chain[1][3]
            c2u, c2v = j00 * dx + j01 * dy, j10 * dx + j11 * dy
            n02 += c0u * c2u + c0v * c2v
            n12 += c1u * c2u + c1v * c2v
            n22 += c2u * c2u + c2v * c2v
            g2 += c2u * ru + c2v * rv
        step = _solve_normal(m, n00, n01, n02, n11, n12, n22, g0, g1, g2)
        lo, hi = self._lo[f], self._hi[f]
        out = list(theta)
        for i in range(m):
            out[i] = min(max(theta[i] + step[i], lo[i]), hi[i])
        return out

    def _occlusion_finger(
        self, f: int, theta: list[float], m: int
    ) -> tuple[list[tuple[float, float]], list[float]]:
        """How far (px) each of finger f's m matched markers' blob centroid lies from its
        projected centre because the marker's own links hide part of its sphere, and the
        visible fraction of its disc (1 for the unmatched).

        A link of radius ρ leaving a sphere of radius R towards the camera, at γ out of the
        image plane, hides a sliver of the sphere's disc on its side: the centroid of the
        visible part moves away from the link by b(γ) R (``_bias_table``; an orthographic
        view of each marker, with its own line of sight)."""
        (ox, oy, oz), (ax_, ay_, az_), (bx_, by_, bz_) = self._planes_cam[f]
        pts = [(ox, oy, oz)] + [
            (ox + x * ax_ + y * bx_, oy + x * ay_ + y * by_, oz + x * az_ + y * bz_)
            for x, y, _, _ in self._plane_chain(f, theta, m)
        ]
        fx, fy = self.camera.fx, self.camera.fy
        size = self.geometry.marker_radius_m * self._focal
        shifts: list[tuple[float, float]] = []
        visible = [1.0, 1.0, 1.0]
        for j in range(m):
            x0, x1, x2 = pts[j + 1]
            norm_x = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
            v0, v1, v2 = x0 / norm_x, x1 / norm_x, x2 / norm_x
            sx = sy = 0.0
            seen = 1.0
            ends = (pts[j], pts[j + 2]) if j + 1 < m else (pts[j],)
            for e0, e1, e2 in ends:  # the link to the previous joint, then to the next
                l0, l1, l2 = e0 - x0, e1 - x1, e2 - x2
                length = max(math.sqrt(l0 * l0 + l1 * l1 + l2 * l2), 1e-12)
                a0, a1, a2 = l0 / length, l1 / length, l2 / length
                towards = -(a0 * v0 + a1 * v1 + a2 * v2)  # sin γ: the link points at the camera
                if towards <= 0.0:
                    continue
                bias, hidden = self._tilt_lookup(math.asin(min(towards, 1.0)))
                du = fx * (a0 * x2 - x0 * a2) / (x2 * x2)
                dv = fy * (a1 * x2 - x1 * a2) / (x2 * x2)
                scale = bias * size / x2 / max(math.hypot(du, dv), 1e-12)
                sx += scale * du
                sy += scale * dv
                seen -= hidden
            shifts.append((sx, sy))
            visible[j] = seen
        return shifts, visible

    def _tilt_lookup(self, gamma: float) -> tuple[float, float]:
        """The self-occlusion table at tilt γ (rad), linearly interpolated: the centroid
        offset (marker radii) and the hidden fraction of the disc."""
        tilt, bias, hidden = self._tilt_list, self._bias_list, self._hidden_list
        i = min(int(gamma / self._tilt_step), len(tilt) - 2)
        if gamma >= tilt[-1]:
            return bias[-1], hidden[-1]
        t = (gamma - tilt[i]) / (tilt[i + 1] - tilt[i])
        return bias[i] + t * (bias[i + 1] - bias[i]), hidden[i] + t * (hidden[i + 1] - hidden[i])

    def _self_occlusion(
        self, theta: FloatArray, matched: NDArray[np.bool_]
    ) -> tuple[FloatArray, FloatArray]:
        """``_occlusion_finger`` for all four fingers as arrays: offsets (4, 3, 2) px and
        visible fractions (4, 3); ``matched`` (4, 3) must be a prefix per finger."""
        shift = np.zeros((4, 3, 2))
        visible = np.ones((4, 3))
        for f in range(4):
            m = int(matched[f].sum())
            s, vis = self._occlusion_finger(f, [float(t) for t in theta[f]], m)
            if m:
                shift[f, :m] = s
            visible[f] = vis
        return shift, visible

    # ------------------------------------------------------------------ 4. checks
    def _reject(
        self,
        blobs: Blobs,
        chains: list[tuple[int, ...]],
        points: list[list[tuple[float, float, float]]],
        visible: list[list[float]],
    ) -> list[list[str]]:
        """Why each matched marker (finger, marker) is rejected (one of
        ``MISSING_REASONS``), or ``""``. ``points``: per finger, the fitted knuckle and
        matched markers as (u, v, z) (px, px, m)."""
        cfg = self.config
        why = [[""] * 3 for _ in range(4)]
        if not any(chains):
            return why
        claims: dict[int, int] = {}
        for chain in chains:
            for b in chain:
                claims[b] = claims.get(b, 0) + 1
        areas, sizes = blobs.areas.tolist(), blobs.sizes.max(-1, initial=0).tolist()
        size = self._focal * self.geometry.marker_radius_m
        rod = self._focal * self.geometry.link_radius_m
        width, height = self.camera.width - 0.5, self.camera.height - 0.5
        gap = cfg.clearance_px
        # Markers (the static 8, then the fingers' matched ones) and links (the thumb's 3,
        # then each finger's up to its last matched marker) whose position is known:
        # (u, v, z, radius px) and (ua, va, za, ub, vb, zb, radius px, finger, index,
        # u_min, u_max, v_min, v_max: the link's bounding box).
        markers = list(self._static_markers)
        links = list(self._thumb_links)
        index: dict[tuple[int, int], int] = {}
        for f, chain in enumerate(chains):
            pts = points[f]
            for j in range(len(chain)):
                (ua, va, za), (ub, vb, zb) = pts[j], pts[j + 1]
                index[f, j] = len(markers)
                markers.append((ub, vb, zb, size / zb))
                box = (min(ua, ub), max(ua, ub), min(va, vb), max(va, vb))
                links.append((ua, va, za, ub, vb, zb, rod / min(za, zb), f, j, *box))
        reach = 2.0 * max(m[3] for m in markers) + gap  # no marker or link touches beyond
        for f, chain in enumerate(chains):
            for j, blob in enumerate(chain):
                pu, pv, pz = points[f][j + 1]
                radius = size / pz
                if claims[blob] > 1:
                    why[f][j] = "shared"
                    continue
                rim = radius + 1.0
                if pu - rim < -0.5 or pv - rim < -0.5 or pu + rim > width or pv + rim > height:
                    why[f][j] = "border"
                    continue
                # area and size of the blob against the visible disc
                ratio = areas[blob] / (math.pi * radius**2 * max(visible[f][j], 1e-3))
                if ratio < cfg.area_ratio_min or ratio > cfg.area_ratio_max:
                    why[f][j] = "area"
                    continue
                if sizes[blob] > cfg.size_ratio_max * 2.0 * radius:
                    why[f][j] = "shape"
                    continue
                if self._occluded(
                    pu, pv, pz, radius, (f, j, index[f, j]), markers, links, reach, gap
                ):
                    why[f][j] = "occluded"
        return why

    def _occluded(
        self,
        pu: float,
        pv: float,
        pz: float,
        radius: float,
        own: tuple[int, int, int],
        markers: list[tuple[float, float, float, float]],
        links: list[tuple[float, ...]],
        reach: float,
        gap: float,
    ) -> bool:
        """Whether another known marker's disc comes within ``gap`` px of the marker's disc
        at (pu, pv) (unless hidden behind it), or a link in front of it does (except the
        marker's own two links). ``own``: the marker's finger, index and place in
        ``markers``."""
        f, j, me = own
        for k, (mu, mv, mz, mr) in enumerate(markers):
            du, dv = pu - mu, pv - mv
            if k == me or abs(du) > reach or abs(dv) > reach:
                continue
            dist = math.hypot(du, dv)
            if dist < radius + mr + gap and not (mz > pz and dist + mr < radius):
                return True
        for ua, va, za, ub, vb, zb, lr, g, i, u_min, u_max, v_min, v_max in links:
            if (
                pu + reach < u_min
                or pu - reach > u_max
                or pv + reach < v_min
                or pv - reach > v_max
                or (g == f and i in (j, j + 1))  # the links that meet at the marker
            ):
                continue
            abu, abv = ub - ua, vb - va
            t = ((pu - ua) * abu + (pv - va) * abv) / max(abu * abu + abv * abv, 1e-12)
            t = min(max(t, 0.0), 1.0)
            near = math.hypot(ua + t * abu - pu, va + t * abv - pv) < radius + lr + gap
            if near and za + t * (zb - za) < pz:
                return True
        return False


def _box(a: ArrayLike, b: ArrayLike) -> tuple[float, float, float, float]:
    """The bounding box (u_min, u_max, v_min, v_max) of the image segment a–b."""
    ua, va = (float(x) for x in np.ravel(a))
    ub, vb = (float(x) for x in np.ravel(b))
    return min(ua, ub), max(ua, ub), min(va, vb), max(va, vb)


def _solve_normal(
    m: int,
    n00: float,
    n01: float,
    n02: float,
    n11: float,
    n12: float,
    n22: float,
    g0: float,
    g1: float,
    g2: float,
) -> tuple[float, ...]:
    """The Gauss–Newton step: (N + 1e-9 I) s = g for the leading m × m block (m ≤ 3) of
    the symmetric normal matrix N, by Cramer's rule."""
    n00, n11, n22 = n00 + 1e-9, n11 + 1e-9, n22 + 1e-9
    if m == 1:
        return (g0 / n00,)
    if m == 2:
        det = n00 * n11 - n01 * n01
        return ((g0 * n11 - n01 * g1) / det, (n00 * g1 - n01 * g0) / det)
    a00, a01, a02 = n11 * n22 - n12 * n12, n02 * n12 - n01 * n22, n01 * n12 - n02 * n11
    det = n00 * a00 + n01 * a01 + n02 * a02
    a11, a12, a22 = n00 * n22 - n02 * n02, n01 * n02 - n00 * n12, n00 * n11 - n01 * n01
    return (
        (a00 * g0 + a01 * g1 + a02 * g2) / det,
        (a01 * g0 + a11 * g1 + a12 * g2) / det,
        (a02 * g0 + a12 * g1 + a22 * g2) / det,
    )


def _accepted(chains: list[tuple[int, ...]]) -> tuple[tuple[int, ...], str]:
    """The certain part of one finger's chains: the longest chains win, and a marker is
    accepted where all of them agree on its blob (-1: uncertain). Also why the rest is
    missing."""
    longest = max(len(c) for c in chains)
    best = [c for c in chains if len(c) == longest]
    if len(best) == 1:
        chain = best[0]
        if -1 in chain:
            return chain[: chain.index(-1)], "ambiguous"
        return chain, "not_found"
    accepted: list[int] = []
    for j in range(longest):
        options = {c[j] for c in best}
        if len(options) != 1 or -1 in options:
            return tuple(accepted), "ambiguous"
        accepted.append(options.pop())
    return tuple(accepted), "not_found"


def _resolve(
    trees: list[list[tuple[int, ...]]], *, exclusive: bool = True
) -> list[tuple[tuple[int, ...], str]]:
    """Settle the fingers' chains together: a blob that one finger takes for certain, in a
    chain of two or more markers, is cut out of every other finger's chains (they end
    before it), until nothing changes. With
    ``exclusive``, a finger's chain then ends before any blob that another finger's
    remaining chains of two or more markers could still take."""
    first: dict[int, int] = {}
    if all(
        first.setdefault(b, f) == f for f, t in enumerate(trees) for c in t for b in c if b >= 0
    ):
        return [_accepted(t) for t in trees]  # no blob is in two fingers' chains
    trees = [list(dict.fromkeys(t)) for t in trees]
    while True:
        result = [_accepted(t) for t in trees]
        owner: dict[int, int] = {}
        for f, (chain, _) in enumerate(result):
            if len(chain) < 2:
                continue  # a lone PIP candidate is not used (see _match), so takes nothing
            for b in chain:
                owner[b] = -1 if b in owner and owner[b] != f else f
        changed = False
        for f, tree in enumerate(trees):
            taken = {b for b, g in owner.items() if g not in (f, -1)}  # by another finger
            if not taken:
                continue
            cut = []
            for chain in tree:
                stop = len(chain)
                for k, b in enumerate(chain):
                    if b in taken:
                        stop = k
                        break
                cut.append(chain[:stop])
            cut = list(dict.fromkeys(cut))
            if cut != tree:
                trees[f], changed = cut, True
        if not changed:
            break
    if not exclusive:
        return result
    could = [{b for c in tree if len(c) >= 2 for b in c} for tree in trees]
    final = []
    for f, (chain, reason) in enumerate(result):
        others = set().union(*(could[g] for g in range(len(trees)) if g != f))
        stop = next((j for j, b in enumerate(chain) if b in others), len(chain))
        final.append((chain[:stop], "ambiguous" if stop < len(chain) else reason))
    return final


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


def estimator_for(
    scene: SceneConfig | None = None,
    geometry: HandGeometry | None = None,
    *,
    config: EstimatorConfig | None = None,
    segment: SegmentConfig | None = None,
) -> JointAngleEstimator:
    """An estimator calibrated from the MuJoCo camera of ``scene`` (no GL needed)."""
    world = HandScene(geometry, scene)
    camera = camera_from_mujoco(
        world.model,
        world.data,
        "hand_cam",
        width=world.scene.width_px,
        height=world.scene.height_px,
    )
    return JointAngleEstimator(camera, geometry=world.geometry, config=config, segment=segment)


@functools.cache
def default_estimator() -> JointAngleEstimator:
    """The estimator of the default scene (``SceneConfig()``), calibrated once."""
    return estimator_for()


def estimate_joint_angles(image: Image) -> dict[str, float | None]:
    """Flexion angles (rad) of the four fingers, by joint name (``ESTIMATED_JOINTS``),
    from a 160 × 120 RGB picture (uint8) of the default scene; ``None`` where a marker is
    missing, occluded or ambiguous."""
    return default_estimator().estimate(image).as_dict()
