"""The first joint-angle estimator (``neuromanip.vision.angles`` before commit 732e047: numpy
on small arrays per picture) with the first segmenter (32-bit component labels), kept as
the peer of ``camera_speed.py``'s side-by-side figure. Not used by the package.

Joint angles from the red markers (seed 002, section 7): blob centroids → marker image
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

import cv2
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

    plane: list[list[list[float]]]  # per finger, per blob: (e1, e2) plane point (m)
    valid: list[list[bool]]  # per finger, per blob: usable for this finger
    centroids: list[list[float]]
    areas: list[int]
    sizes: list[int]  # larger bounding-box side (px)


class _SegmenterV0(MarkerSegmenter):
    """The first segmenter: ``connectedComponentsWithStats`` with 32-bit labels."""

    def blobs(self, image: Image) -> Blobs:
        mask = self.mask(image)
        n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        areas = stats[1:n, cv2.CC_STAT_AREA].astype(np.int64)
        keep = (areas >= self.config.min_area_px) & (areas <= self.config.max_area_px)
        sizes = stats[1:n, cv2.CC_STAT_WIDTH : cv2.CC_STAT_HEIGHT + 1].astype(np.int64)
        return Blobs(
            centroids=np.ascontiguousarray(centroids[1:n][keep], dtype=np.float64),
            areas=areas[keep],
            sizes=sizes[keep],
        )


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
        self.segmenter = _SegmenterV0(segment)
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
        thumb_px, thumb_z = cam.project(rest[0])
        self._thumb_a, self._thumb_b = thumb_px[:3], thumb_px[1:]
        self._thumb_za, self._thumb_zb = thumb_z[:3], thumb_z[1:]
        self._thumb_r = self._focal * geo.link_radius_m / np.maximum(thumb_z[:3], thumb_z[1:])

        # Which of the 15 links (thumb 3, then 3 per finger) meet each finger marker.
        own = np.zeros((4, 3, 15), dtype=bool)
        for f in range(4):
            for j in range(3):
                own[f, j, 3 + 3 * f + j] = True  # the link ending at the marker
                if j < 2:
                    own[f, j, 3 + 3 * f + j + 1] = True  # the link leaving it
        self._own_links = own.reshape(12, 15)
        self._tilt, self._bias, self._visible = _bias_table(geo.link_radius_m / geo.marker_radius_m)

    # ------------------------------------------------------------------ public API
    def estimate(self, image: Image) -> AngleEstimate:
        """Angles from an RGB picture of the calibrated size."""
        check_image(image, width=self.camera.width, height=self.camera.height)
        return self.estimate_from_blobs(self.segmenter.blobs(image))

    def estimate_from_blobs(self, blobs: Blobs) -> AngleEstimate:
        """Angles from already segmented blobs."""
        n = len(blobs)
        used = np.full((4, 3), -1, dtype=np.int64)
        reasons = [["not_found"] * 3 for _ in range(4)]
        angles = np.full((4, 3), np.nan)
        visible = np.ones((4, 3))
        if n:
            used, reasons = self._match(blobs)
        matched = used >= 0
        if matched.any():
            # 3. Fit, with each marker's centroid less its self-occlusion offset.
            target = blobs.centroids[np.maximum(used, 0)]
            theta = self._sequential(target, matched)
            shift, visible = self._self_occlusion(theta, matched)
            theta = self._refine(theta, matched, target - shift, iterations=2)
            angles = np.where(matched, theta, np.nan)
        # 4. Checks.
        why = self._reject(blobs, angles, used, visible)
        out: list[str] = []
        for f in range(4):
            for j in range(3):
                if not reasons[f][j]:
                    bad = [why[f][k] for k in range(j + 1) if why[f][k]]
                    reasons[f][j] = bad[0] if bad else ""
            if not reasons[f][0] and reasons[f][1]:
                reasons[f][0] = reasons[f][1]  # the PIP marker needs the DIP's confirmation
            out.extend(reasons[f])
        measured = np.array([r == "" for r in out]).reshape(4, 3)
        angles = np.where(measured, angles, np.nan)
        markers = np.full((4, 3, 2), np.nan)
        if measured.any():
            uv, _ = self._project_fingers(np.nan_to_num(angles))
            markers[measured] = uv[:, 1:][measured]
        return AngleEstimate(angles_rad=angles.reshape(12), markers_px=markers, reasons=tuple(out))

    def pose_from_angles(self, angles_rad: ArrayLike) -> FloatArray:
        """The 20-DOF pose (rad) of twelve flexion angles (NaN → 0) and the passive pose."""
        pose = self.passive_pose.copy()
        pose[ESTIMATED_INDEX] = np.nan_to_num(np.asarray(angles_rad, dtype=np.float64).ravel())
        return pose

    # ------------------------------------------------------------------ geometry
    def _finger_points(self, theta: FloatArray) -> FloatArray:
        """Camera-frame positions (m) of each finger's knuckle, PIP, DIP and tip, (4, 4, 3)."""
        phi = np.cumsum(theta, axis=1)
        steps = self._links[..., None] * np.stack([np.cos(phi), np.sin(phi)], -1)
        plane = np.concatenate([np.zeros((4, 1, 2)), np.cumsum(steps, axis=1)], axis=1)
        return (
            self._o_cam[:, None]
            + plane[..., :1] * self._e1_cam[:, None]
            + plane[..., 1:] * self._e2_cam[:, None]
        )

    def _project_fingers(self, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Image positions (4, 4, 2) and depths (4, 4) of the fingers' markers."""
        p = self._finger_points(theta)
        z = p[..., 2]
        cam = self.camera
        return np.stack([cam.cx + cam.fx * p[..., 0] / z, cam.cy + cam.fy * p[..., 1] / z], -1), z

    # ------------------------------------------------------------------ 2. matching
    def _match(self, blobs: Blobs) -> tuple[NDArray[np.int64], list[list[str]]]:
        """Blob of each finger's PIP, DIP and tip marker (-1: none) and why not."""
        n = len(blobs)
        mapped = self.image_to_plane @ np.vstack([blobs.centroids.T, np.ones(n)])
        valid = mapped[:, 2] > 0  # the blob's ray meets the plane in front of the camera
        c = blobs.centroids
        dist = np.hypot(
            c[:, None, 0] - self._static_px[None, :, 0], c[:, None, 1] - self._static_px[None, :, 1]
        )
        valid &= ~(dist < self._static_r).any(axis=1)  # a static marker's blob is its own
        plane = mapped[:, :2] / np.where(valid, mapped[:, 2], 1.0)[:, None]  # (4, 2, N)
        frame = _Frame(
            plane=plane.transpose(0, 2, 1).tolist(),
            valid=valid.tolist(),
            centroids=c.tolist(),
            areas=blobs.areas.tolist(),
            sizes=blobs.sizes.max(-1).tolist(),
        )
        trees = [self._chains(f, frame) for f in range(4)]
        used = np.full((4, 3), -1, dtype=np.int64)
        reasons = [["not_found"] * 3 for _ in range(4)]
        for f, (chain, reason) in enumerate(_resolve(trees, exclusive=self.config.exclusive)):
            if len(chain) < 2:  # a lone PIP candidate does not identify itself
                chain, reason = (), ("ambiguous" if chain else reason)
            elif self._may_be_dip(f, frame, chain[0]):
                chain, reason = (), "ambiguous"
            used[f, : len(chain)] = chain
            reasons[f] = [""] * len(chain) + [reason] * (3 - len(chain))
        return used, reasons

    def _may_be_dip(self, f: int, frame: _Frame, blob: int) -> bool:
        """Whether finger f's PIP candidate ``blob`` may be its DIP marker with the PIP
        marker displaced (merged): at a PIP angle near 106 deg the DIP lies at the
        proximal link's length from the knuckle too. True if a misshapen blob lies within
        two marker radii (+ ``residual_px``) of where that PIP would be."""
        l1, l2 = float(self._links[f, 0]), float(self._links[f, 1])
        dx, dy = frame.plane[f][blob]
        rho = math.hypot(dx, dy)
        a = (rho * rho + l1 * l1 - l2 * l2) / (2.0 * rho)
        if rho <= 0.0 or abs(a) > l1:
            return False
        h = math.sqrt(l1 * l1 - a * a)
        ux, uy = dx / rho, dy / rho
        (lo1, hi1), (lo2, hi2) = self._limits[f, 0], self._limits[f, 1]
        (p, q, r), (s, t, u), (v, w, z) = self._to_image_rows[f]
        reach = self.config.residual_px + 2.0 * float(self._confusion_px[f])
        for sign in (1.0, -1.0):
            px, py = a * ux - sign * h * uy, a * uy + sign * h * ux  # the PIP joint
            theta1 = math.atan2(py, px)
            theta2 = math.atan2(dy - py, dx - px) - theta1
            theta2 = (theta2 + math.pi) % (2 * math.pi) - math.pi
            if not (lo1 - self._margin <= theta1 <= hi1 + self._margin):
                continue
            if not (lo2 - self._margin <= theta2 <= hi2 + self._margin):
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
        uncertain). Plain Python: a frame has a dozen blobs."""
        cfg = self.config
        length = float(self._links[f, j])
        lo, hi = (float(v) for v in self._limits[f, j])
        margin = self._margin
        wide = margin + float(self._confusion_rad[f, j])
        radial = float(self._radial_loose_m[f])
        strict_px = cfg.residual_px
        loose_px = strict_px + float(self._confusion_px[f])
        (a, b, c), (d, e, g), (p, q, r) = self._to_image_rows[f]
        px, py = point
        found: list[tuple[int, float]] = []
        uncertain = False
        for k, (bx, by) in enumerate(frame.plane[f]):
            if not frame.valid[f][k]:
                continue
            dx, dy = bx - px, by - py
            if abs(math.hypot(dx, dy) - length) > radial:
                continue
            direction = math.atan2(dy, dx)
            theta = (direction - heading + math.pi) % (2 * math.pi) - math.pi
            if theta < lo - wide or theta > hi + wide:
                continue
            # the exact test, in the image: the marker placed on the link vs the centroid
            mx, my = px + length * math.cos(direction), py + length * math.sin(direction)
            w = p * mx + q * my + r
            cx, cy = frame.centroids[k]
            res = math.hypot((a * mx + b * my + c) / w - cx, (d * mx + e * my + g) / w - cy)
            if res <= strict_px and lo - margin <= theta <= hi + margin:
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
            lo, hi = self._limits[f, j]
            length = self._links[f, j]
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
        leaves.extend(chain for chain, _, _ in frontier)
        return leaves

    # ------------------------------------------------------------------ 3. fit
    def _sequential(self, target: FloatArray, matched: NDArray[np.bool_]) -> FloatArray:
        """Each matched marker's direction from the fitted previous joint (rad, (4, 3);
        0 where unmatched)."""
        theta = np.zeros((4, 3))
        pts = target.tolist()
        for f in range(4):
            (a, b, c), (d, e, g), (p, q, r) = self._to_plane_rows[f]
            heading, px, py = 0.0, 0.0, 0.0
            for j in range(3):
                if not matched[f, j]:
                    break
                x, y = pts[f][j]
                w = p * x + q * y + r
                dx, dy = (a * x + b * y + c) / w - px, (d * x + e * y + g) / w - py
                t = (math.atan2(dy, dx) - heading + math.pi) % (2 * math.pi) - math.pi
                lo, hi = self._limits[f, j]
                t = min(max(t, lo), hi)
                theta[f, j] = t
                heading += t
                px += self._links[f, j] * math.cos(heading)
                py += self._links[f, j] * math.sin(heading)
        return theta

    def _refine(
        self, theta: FloatArray, matched: NDArray[np.bool_], target: FloatArray, iterations: int
    ) -> FloatArray:
        """Gauss–Newton steps for all fingers at once: θ (4, 3) minimising
        Σ |target − x(θ)|² over the matched markers, x the projected joint centres."""
        h_mat = self.plane_to_image
        links = self._links
        weight = matched.astype(np.float64)
        lower = _LOWER  # marker k moves with angles i <= k
        reg = 1e-9 * _EYE + (1.0 - weight)[:, :, None] * _EYE  # pins unmatched angles
        for _ in range(iterations):
            phi = np.cumsum(theta, axis=1)
            cos, sin = np.cos(phi), np.sin(phi)
            plane = np.cumsum(links[..., None] * np.stack([cos, sin], -1), axis=1)  # (4, 3, 2)
            hp = np.einsum("fij,fkj->fki", h_mat[:, :, :2], plane) + h_mat[:, None, :, 2]
            w = hp[..., 2]
            x = hp[..., :2] / w[..., None]
            residual = (target - x) * weight[..., None]
            # d x / d plane point (the homography's Jacobian), (4, 3, 2, 2)
            jac_h = (h_mat[:, None, :2, :2] - x[..., :, None] * h_mat[:, None, None, 2, :2]) / w[
                ..., None, None
            ]
            # d plane point k / d θ_i = Σ_{m=i..k} L_m (−sin φ_m, cos φ_m), (4, 3, 3, 2)
            perp = np.cumsum(links[..., None] * np.stack([-sin, cos], -1), axis=1)
            before = np.concatenate([np.zeros((4, 1, 2)), perp[:, :-1]], axis=1)
            d_plane = (perp[:, :, None, :] - before[:, None, :, :]) * lower[None, :, :, None]
            jac = np.einsum("fkab,fkib->fkai", jac_h, d_plane) * weight[..., None, None]
            normal = np.einsum("fkai,fkaj->fij", jac, jac) + reg
            grad = np.einsum("fkai,fka->fi", jac, residual)
            step = np.linalg.solve(normal, grad[..., None])[..., 0]
            theta = np.clip(theta + step * weight, self._limits[..., 0], self._limits[..., 1])
        return theta

    def _self_occlusion(
        self, theta: FloatArray, matched: NDArray[np.bool_]
    ) -> tuple[FloatArray, FloatArray]:
        """How far (px, (4, 3, 2)) each matched marker's blob centroid lies from its
        projected centre because the marker's own links hide part of its sphere, and the
        visible fraction of its disc (4, 3).

        A link of radius ρ leaving a sphere of radius R towards the camera, at γ out of the
        image plane, hides a sliver of the sphere's disc on its side: the centroid of the
        visible part moves away from the link by b(γ) R (``_bias_table``; an orthographic
        view of each marker, with its own line of sight)."""
        p = self._finger_points(theta)  # (4, 4, 3)
        x = p[:, 1:]  # the markers
        links = np.stack([p[:, :3] - x, np.zeros_like(x)], axis=2)  # (4, 3, 2, 3)
        links[:, :2, 1] = p[:, 2:] - x[:, :2]  # the link towards the next joint
        has = np.stack([matched, np.zeros_like(matched)], axis=2)
        has[:, :2, 1] = matched[:, 1:]
        length = np.linalg.norm(links, axis=-1)
        a = links / np.maximum(length, 1e-12)[..., None]
        view = x / np.linalg.norm(x, axis=-1, keepdims=True)
        towards = -(a * view[:, :, None]).sum(-1)  # sin γ: the link points at the camera
        on = has & (towards > 0.0)
        gamma = np.arcsin(np.clip(towards, 0.0, 1.0))
        bias = np.interp(gamma, self._tilt, self._bias)
        hidden = 1.0 - np.interp(gamma, self._tilt, self._visible)
        z = x[..., 2][:, :, None]
        du = self.camera.fx * (a[..., 0] * z - x[..., 0][:, :, None] * a[..., 2]) / z**2
        dv = self.camera.fy * (a[..., 1] * z - x[..., 1][:, :, None] * a[..., 2]) / z**2
        norm = np.maximum(np.hypot(du, dv), 1e-12)
        scale = np.where(on, bias * self.geometry.marker_radius_m * self._focal / z / norm, 0.0)
        shift = np.stack([(scale * du).sum(-1), (scale * dv).sum(-1)], axis=-1)
        visible = 1.0 - np.where(on, hidden, 0.0).sum(-1)
        return shift, visible

    # ------------------------------------------------------------------ 4. checks
    def _reject(
        self, blobs: Blobs, angles: FloatArray, used: NDArray[np.int64], visible: FloatArray
    ) -> list[list[str]]:
        """Why each matched marker (4, 3) is rejected (one of ``MISSING_REASONS``), or
        ``""``."""
        cfg = self.config
        why = [[""] * 3 for _ in range(4)]
        found = (used >= 0) & ~np.isnan(angles)
        if not found.any():
            return why
        counts = np.bincount(used[found], minlength=len(blobs))
        shared = found & (counts[np.maximum(used, 0)] > 1)
        uv_all, z_all = self._project_fingers(np.nan_to_num(angles))
        uv, z = uv_all[:, 1:], z_all[:, 1:]  # (4, 3, 2), (4, 3)
        radius = self._focal * self.geometry.marker_radius_m / z
        # the whole disc inside the picture
        rim = radius + 1.0
        cut = (
            (uv[..., 0] - rim < -0.5)
            | (uv[..., 1] - rim < -0.5)
            | (uv[..., 0] + rim > self.camera.width - 0.5)
            | (uv[..., 1] + rim > self.camera.height - 0.5)
        )
        # area and size of the blob against the visible disc
        b = np.maximum(used, 0)
        ratio = blobs.areas[b] / (math.pi * radius**2 * np.maximum(visible, 1e-3))
        wrong_area = (ratio < cfg.area_ratio_min) | (ratio > cfg.area_ratio_max)
        wrong_shape = blobs.sizes[b].max(-1) > cfg.size_ratio_max * 2.0 * radius
        # Markers (static 8, then the fingers' 12) and links (thumb 3, then fingers' 12)
        # whose position is known; a finger's chain is known up to its first gap.
        known = np.cumprod(found, axis=1).astype(bool).reshape(12)
        m_uv = np.concatenate([self._static_px, uv.reshape(12, 2)])
        m_z = np.concatenate([self._static_z, z.reshape(12)])
        m_r = np.concatenate([self._static_r, radius.reshape(12)])
        m_known = np.concatenate([np.ones(8, dtype=bool), known])
        link_r = self._focal * self.geometry.link_radius_m / z_all
        s_a = np.concatenate([self._thumb_a, uv_all[:, :3].reshape(12, 2)])
        s_b = np.concatenate([self._thumb_b, uv_all[:, 1:].reshape(12, 2)])
        s_za = np.concatenate([self._thumb_za, z_all[:, :3].reshape(12)])
        s_zb = np.concatenate([self._thumb_zb, z_all[:, 1:].reshape(12)])
        s_r = np.concatenate([self._thumb_r, np.maximum(link_r[:, :3], link_r[:, 1:]).reshape(12)])
        s_known = np.concatenate([np.ones(3, dtype=bool), known])
        p, pz, pr = uv.reshape(12, 2), z.reshape(12), radius.reshape(12)
        gap = cfg.clearance_px
        # other markers: their blobs touch ours unless hidden behind ours
        dist = np.hypot(p[:, None, 0] - m_uv[None, :, 0], p[:, None, 1] - m_uv[None, :, 1])
        hidden = (m_z[None] > pz[:, None]) & (dist + m_r[None] < pr[:, None])
        touch = m_known[None] & (dist < pr[:, None] + m_r[None] + gap) & ~hidden
        touch[np.arange(12), 8 + np.arange(12)] = False
        # links in front, except the ones that meet at the marker
        ab = s_b - s_a
        ab2 = np.maximum((ab * ab).sum(-1), 1e-12)
        t = np.clip(((p[:, None] - s_a[None]) * ab[None]).sum(-1) / ab2[None], 0.0, 1.0)
        closest = s_a[None] + t[..., None] * ab[None]
        near = np.hypot(*(closest - p[:, None]).transpose(2, 0, 1)) < (
            pr[:, None] + s_r[None] + gap
        )
        in_front = s_za[None] + t * (s_zb - s_za)[None] < pz[:, None]
        cover = s_known[None] & near & in_front & ~self._own_links
        occluded = (touch.any(1) | cover.any(1)).reshape(4, 3)
        for f in range(4):
            for j in range(3):
                if not found[f, j]:
                    continue
                if shared[f, j]:
                    why[f][j] = "shared"
                elif cut[f, j]:
                    why[f][j] = "border"
                elif wrong_area[f, j]:
                    why[f][j] = "area"
                elif wrong_shape[f, j]:
                    why[f][j] = "shape"
                elif occluded[f, j]:
                    why[f][j] = "occluded"
        return why


def _accepted(chains: list[tuple[int, ...]]) -> tuple[tuple[int, ...], str]:
    """The certain part of one finger's chains: the longest chains win, and a marker is
    accepted where all of them agree on its blob (-1: uncertain). Also why the rest is
    missing."""
    longest = max(len(c) for c in chains)
    best = [c for c in chains if len(c) == longest]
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
    """Settle the fingers' chains together: a blob that one finger takes for certain is cut
    out of every other finger's chains (they end before it), until nothing changes. With
    ``exclusive``, a finger's chain then ends before any blob that another finger's
    remaining chains of two or more markers could still take."""
    trees = [list(dict.fromkeys(t)) for t in trees]
    while True:
        result = [_accepted(t) for t in trees]
        owner: dict[int, int] = {}
        for f, (chain, _) in enumerate(result):
            for b in chain:
                owner[b] = -1 if b in owner and owner[b] != f else f
        changed = False
        for f, tree in enumerate(trees):
            cut = []
            for chain in tree:
                stop = next(
                    (j for j, b in enumerate(chain) if owner.get(b, f) not in (f, -1)),
                    len(chain),
                )
                cut.append(chain[:stop])
            cut = list(dict.fromkeys(cut))
            if cut != tree:
                trees[f], changed = cut, True
        if not changed:
            break
    if not exclusive:
        return result
    final = []
    for f, (chain, reason) in enumerate(result):
        others = {
            b for g, tree in enumerate(trees) if g != f for c in tree if len(c) >= 2 for b in c
        }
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
