"""Fusing the readings of several calibrated views (issue 17): each view's
``JointAngleEstimator`` reads its own picture ("missing, never wrong" per view), then per
joint:

``any``      the mean of the views that read the joint; missing only if every view
             misses it.
``agree``    as ``any``, but where two views read a joint and differ by more than
             ``agree_deg`` it is missing (``"disagree"``): a view misled by a merged blob
             does not pass unnoticed when another view sees the finger.
``checked``  as ``agree``, and a joint read by one view only must not be contradicted by
             another: each marker it depends on, placed by that view's angles and
             projected into the other view, must have a blob within ``residual_px`` + one
             marker radius + ``check_px`` there whenever it falls inside that picture
             (``"contradicted"`` otherwise).

A view's angles are exactly its estimator's, so a joint that one view alone reads is that
view's reading, bit for bit. ``alone`` limits, per view, the joints (``mcp``, ``pip``,
``dip``) it may give by itself: any other reading of that view counts only beside another
view's (averaged, or ``"disagree"``) and is otherwise missing (``"unconfirmed"``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.vision.angles.estimator import JointAngleEstimator
from neuromanip.vision.angles.result import AngleEstimate
from neuromanip.vision.image import Image, check_image
from neuromanip.vision.segment import Blobs

FloatArray = NDArray[np.float64]
FusionRule = Literal["any", "agree", "checked"]
FUSION_RULES: tuple[str, ...] = ("any", "agree", "checked")
#: The markers (0 PIP, 1 DIP, 2 tip) each flexion joint's angle depends on (package notes).
NEEDED_MARKERS: tuple[tuple[int, ...], ...] = ((0, 1), (0, 1), (0, 1, 2))


@dataclasses.dataclass(frozen=True)
class FusedEstimate:
    """One moment seen by every view.

    ``angles_rad`` (12,) fused, NaN where missing; ``views`` each view's own estimate;
    ``used`` (12,) how many views' readings were averaged (0: missing); ``reasons`` per
    joint ``""``, ``"unseen"`` (no view reads it), ``"disagree"``, ``"contradicted"`` or
    ``"unconfirmed"``.
    """

    angles_rad: FloatArray
    views: tuple[AngleEstimate, ...]
    used: NDArray[np.int64]
    reasons: tuple[str, ...]

    @property
    def missing(self) -> NDArray[np.bool_]:
        """True where the fused angle is missing, (12,)."""
        return np.isnan(self.angles_rad)


class FusedEstimator:
    """The views' estimators (the seed's camera first) and the fusion rule."""

    def __init__(
        self,
        estimators: Sequence[JointAngleEstimator],
        *,
        rule: str = "agree",
        agree_deg: float = 2.0,
        check_px: float = 1.0,
        alone: Sequence[tuple[str, ...] | None] | None = None,
    ) -> None:
        if not estimators:
            raise UserError("FusedEstimator needs at least one view's estimator")
        if rule not in FUSION_RULES:
            raise UserError(f"fusion rule {rule!r} unknown; valid: {', '.join(FUSION_RULES)}")
        if not (math.isfinite(agree_deg) and agree_deg >= 0.0):
            raise UserError(f"agree_deg={agree_deg!r} must be a finite angle >= 0 (deg)")
        self.estimators = list(estimators)
        kinds = ("mcp", "pip", "dip")
        alone = list(alone) if alone is not None else [None] * len(self.estimators)
        if len(alone) != len(self.estimators) or any(
            a is not None and not set(a) <= set(kinds) for a in alone
        ):
            raise UserError(
                f"alone must give, per view ({len(self.estimators)}), None or joints of "
                f"{', '.join(kinds)}; got {alone!r}"
            )
        #: per view and joint (12,): whether the view's reading may stand by itself
        self._alone = [[a is None or kinds[k % 3] in a for k in range(12)] for a in alone]
        self.rule = rule
        self.agree_rad = math.radians(agree_deg)
        self.check_px = float(check_px)

    @property
    def passive_pose(self) -> FloatArray:
        """The undriven joints' pose (rad, (20,)) every view assumes."""
        return self.estimators[0].passive_pose

    def blobs(self, images: Sequence[Image]) -> list[Blobs]:
        """Each view's segmented blobs."""
        if len(images) != len(self.estimators):
            raise UserError(
                f"{len(images)} picture(s) for {len(self.estimators)} calibrated view(s)"
            )
        return [e.segmenter.blobs(image) for e, image in zip(self.estimators, images, strict=True)]

    def estimate(self, images: Sequence[Image]) -> FusedEstimate:
        """Fused angles from one picture per view (the views' order)."""
        for e, image in zip(self.estimators, images, strict=False):
            check_image(image, width=e.camera.width, height=e.camera.height)
        return self.estimate_from_blobs(self.blobs(images))

    def estimate_from_blobs(self, blobs: Sequence[Blobs]) -> FusedEstimate:
        """Fused angles from each view's blobs."""
        views = tuple(e.estimate_from_blobs(b) for e, b in zip(self.estimators, blobs, strict=True))
        return self.fuse(views, blobs)

    def fuse(self, views: Sequence[AngleEstimate], blobs: Sequence[Blobs]) -> FusedEstimate:
        """The rule applied to the views' estimates (module notes)."""
        readings = [v.angles_rad.tolist() for v in views]
        angles = [math.nan] * 12
        used = [0] * 12
        reasons = ["unseen"] * 12
        for k in range(12):
            views_k = [v for v, r in enumerate(readings) if not math.isnan(r[k])]
            seen = [readings[v][k] for v in views_k]
            if not seen:
                continue
            if len(seen) == 1 and not self._alone[views_k[0]][k]:
                reasons[k] = "unconfirmed"
                continue
            if self.rule != "any" and len(seen) > 1 and max(seen) - min(seen) > self.agree_rad:
                reasons[k] = "disagree"
                continue
            if self.rule == "checked" and len(seen) == 1:
                v = next(i for i, r in enumerate(readings) if not math.isnan(r[k]))
                if self._contradicted(v, k, readings[v], blobs):
                    reasons[k] = "contradicted"
                    continue
            angles[k] = math.fsum(seen) / len(seen) if len(seen) > 1 else seen[0]
            used[k] = len(seen)
            reasons[k] = ""
        return FusedEstimate(
            angles_rad=np.array(angles),
            views=tuple(views),
            used=np.array(used, dtype=np.int64),
            reasons=tuple(reasons),
        )

    def _contradicted(self, v: int, k: int, reading: list[float], blobs: Sequence[Blobs]) -> bool:
        """Whether joint k, read by view v alone, has a needed marker that another view
        shows inside its picture with no blob near it."""
        f, j = divmod(k, 3)
        needed = NEEDED_MARKERS[j]
        theta = [0.0 if math.isnan(t) else t for t in reading[3 * f : 3 * f + 3]]
        for w, est in enumerate(self.estimators):
            if w == v:
                continue
            points = est._image_points(f, theta, max(needed) + 1)[1:]
            centroids = blobs[w].centroids
            for i in needed:
                u, y, z = points[i]
                if not (0.0 <= u <= est.camera.width - 1 and 0.0 <= y <= est.camera.height - 1):
                    continue
                reach = (
                    est.config.residual_px
                    + est._focal * est.geometry.marker_radius_m / max(z, 1e-9)
                    + self.check_px
                )
                if (
                    not len(centroids)
                    or float(np.min(np.hypot(centroids[:, 0] - u, centroids[:, 1] - y))) > reach
                ):
                    return True
        return False
