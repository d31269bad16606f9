"""What hides a marker. Its own links hide part of its sphere and pull its blob's centroid
off the joint centre (the offset removed before the fit, step 3, from the table of
``calibration._bias_table``); and the checks of step 4, which make a marker that is shared,
cut by the border, misshapen or touched by another marker or a link missing, never wrong.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from neuromanip.vision.angles.calibration import Calibration
from neuromanip.vision.segment import Blobs

FloatArray = NDArray[np.float64]


class Occlusion(Calibration):
    """Self-occlusion offsets (step 3) and the rejection checks (step 4)."""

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
