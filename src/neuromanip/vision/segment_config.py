"""Thresholds of the red-marker segmentation (seed 002, section 7), as a light config
(no OpenCV at import; ``vision.segment`` applies them)."""

from __future__ import annotations

import dataclasses

from neuromanip.config import Knobs, check_range, knob
from neuromanip.errors import UserError


@dataclasses.dataclass(frozen=True)
class SegmentConfig(Knobs):
    """Thresholds of the red-marker segmentation (OpenCV HSV units: H 0-179, S, V 0-255)."""

    hue_low_max: int = knob(
        8, "upper end of the low red hue range [0, h] (OpenCV hue)", range=(0, 179)
    )
    hue_high_min: int = knob(
        170, "lower end of the high red hue range [h, 179] (OpenCV hue)", range=(0, 179)
    )
    saturation_min: int = knob(150, "minimum saturation of a red pixel (0-255)", range=(0, 255))
    value_min: int = knob(60, "minimum value (brightness) of a red pixel (0-255)", range=(0, 255))
    open_px: int = knob(
        0, "size of the elliptic opening element (px); 0 = no opening", range=(0, 15)
    )
    min_area_px: int = knob(6, "smallest blob kept (px)", range=(1, 10**6))
    max_area_px: int = knob(400, "largest blob kept (px)")

    def check(self) -> None:
        """The largest blob is at least the smallest; the two red hue ranges are apart."""
        owner = "SegmentConfig"
        check_range(owner, "max_area_px", self.max_area_px, self.min_area_px, 10**7)
        if self.hue_low_max >= self.hue_high_min:
            raise UserError(
                f"{owner}: hue_low_max={self.hue_low_max} must be below "
                f"hue_high_min={self.hue_high_min} (two ranges around red)"
            )
