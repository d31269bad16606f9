"""Tolerances of the marker matching and of the occlusion checks (``EstimatorConfig``): a
light config module (no OpenCV or MuJoCo at import)."""

from __future__ import annotations

import dataclasses

from neuromanip.config import Knobs, check_range, knob


@dataclasses.dataclass(frozen=True)
class EstimatorConfig(Knobs):
    """Tolerances of the marker matching and of the occlusion checks."""

    residual_px: float = knob(
        1.2,
        "largest distance (px) between a blob centroid and the fitted marker",
        range=(0.01, 50.0),
    )
    limit_margin_deg: float = knob(
        4.0,
        "a matched joint may lie this far outside its limits (deg); then clipped",
        range=(0.0, 45.0),
    )
    area_ratio_min: float = knob(
        0.70,
        "smallest blob area / visible marker disc area (-); unoccluded markers measure "
        "0.72-0.91 (1st-99th percentile): the thresholds cut the dark rim",
        range=(0.0, 1.0),
    )
    area_ratio_max: float = knob(0.95, "largest blob area / visible marker disc area (-)")
    size_ratio_max: float = knob(
        1.02,
        "largest blob bounding-box side / marker diameter (-); unoccluded markers: <= 1.03 "
        "(99th percentile); a marker partly merged with one behind it grows",
        range=(0.1, 100.0),
    )
    clearance_px: float = knob(
        1.0,
        "gap (px) required between a used marker's disc and anything that may touch it",
        range=(-10.0, 50.0),
    )
    confusion: float = knob(
        1.0,
        "a misshapen blob (merged or part hidden) within this many marker radii (plus "
        "residual_px) of where a marker should be makes its match uncertain",
        range=(0.0, 10.0),
    )
    exclusive: bool = knob(
        True, "a blob that another finger's chains of two or more markers could take is unused"
    )

    def check(self) -> None:
        """The largest blob area ratio is at least the smallest."""
        check_range(
            "EstimatorConfig", "area_ratio_max", self.area_ratio_max, self.area_ratio_min, 100.0
        )
