"""Step 2 of the package notes: which blob is which finger's PIP, DIP and tip marker.

Per finger, proximal to distal, every branch of candidate blobs is followed
(``Matching._chains``); the fingers' chains are then settled together (``_resolve``) and
only the part all the longest chains agree on is accepted (``_accepted``).
"""

from __future__ import annotations

import dataclasses
import math

from neuromanip.vision.angles.calibration import Calibration
from neuromanip.vision.segment import Blobs


@dataclasses.dataclass(frozen=True)
class _Frame:
    """One picture's blobs as plain lists (fast scalar access in the matching loops)."""

    plane: list[dict[int, tuple[float, float]]]  # per finger, usable blob: (e1, e2) point (m)
    centroids: list[list[float]]
    areas: list[int]
    sizes: list[int]  # larger bounding-box side (px)
    usable: list[list[tuple[int, float, float, float, float]]]  # per finger, valid blobs:
    # (index, plane x, plane y, centroid x, centroid y)


class Matching(Calibration):
    """Step 2: blobs → each finger's chain of matched markers."""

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
