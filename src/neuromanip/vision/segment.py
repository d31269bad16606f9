"""Red-marker segmentation (seed 002, section 7): HSV thresholds, clean-up, blobs.

Steps (OpenCV, uint8 RGB in; OpenCV's hue is 0–179, i.e. degrees / 2):
    1. RGB → HSV.
    2. Red is two hue ranges, because hue wraps around at red: [0, ``hue_low_max``] and
       [``hue_high_min``, 179], each with saturation ≥ ``saturation_min`` and value ≥
       ``value_min`` (the floor that keeps dark, shaded or noisy pixels out).
    3. Morphological opening with a ``open_px`` × ``open_px`` ellipse removes specks of
       noise narrower than the element (0 disables it); a closing is not used because it
       would join markers that nearly touch.
    4. 8-connected components (Bolelli's Spaghetti labelling); those with an area outside
       [``min_area_px``, ``max_area_px``] are dropped (specks, large red objects).
    5. Each blob's centroid (the mean pixel index, x column and y row) and area.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from numpy.typing import NDArray

from neuromanip.vision.image import Image, check_image
from neuromanip.vision.segment_config import SegmentConfig as SegmentConfig

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Blobs:
    """Red blobs of one picture: centroids (N, 2) px (x column, y row), areas (N,) px and
    bounding-box sizes (N, 2) px (width, height)."""

    centroids: FloatArray
    areas: NDArray[np.int64]
    sizes: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.areas.size)


class MarkerSegmenter:
    """Reusable segmenter (keeps its thresholds and structuring element)."""

    def __init__(self, config: SegmentConfig | None = None) -> None:
        self.config = cfg = config or SegmentConfig()
        s, v = cfg.saturation_min, cfg.value_min
        self._low = (np.array([0, s, v], np.uint8), np.array([cfg.hue_low_max, 255, 255], np.uint8))
        self._high = (
            np.array([cfg.hue_high_min, s, v], np.uint8),
            np.array([179, 255, 255], np.uint8),
        )
        self._kernel = (
            cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (cfg.open_px, cfg.open_px))
            if cfg.open_px > 0
            else None
        )

    def mask(self, image: Image) -> NDArray[np.uint8]:
        """The cleaned red mask (uint8, 255 = red) of an RGB picture."""
        check_image(image)
        hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
        mask = cv2.bitwise_or(cv2.inRange(hsv, *self._low), cv2.inRange(hsv, *self._high))
        if self._kernel is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._kernel)
        return np.asarray(mask, dtype=np.uint8)

    def blobs(self, image: Image) -> Blobs:
        """Red blobs of an RGB picture, filtered by area."""
        mask = self.mask(image)
        # 16-bit labels where they suffice (8-connected: at most one component per 2 × 2
        # block): the same components, about 1.5 times faster than 32-bit ones here.
        small = ((mask.shape[0] + 1) // 2) * ((mask.shape[1] + 1) // 2) < 65535
        n, _, stats, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(
            mask, 8, cv2.CV_16U if small else cv2.CV_32S, cv2.CCL_SPAGHETTI
        )
        areas = stats[1:n, cv2.CC_STAT_AREA].astype(np.int64)
        keep = (areas >= self.config.min_area_px) & (areas <= self.config.max_area_px)
        sizes = stats[1:n, cv2.CC_STAT_WIDTH : cv2.CC_STAT_HEIGHT + 1].astype(np.int64)
        return Blobs(
            centroids=np.ascontiguousarray(centroids[1:n][keep], dtype=np.float64),
            areas=areas[keep],
            sizes=sizes[keep],
        )


def segment_markers(image: Image, config: SegmentConfig | None = None) -> Blobs:
    """Red blobs of ``image`` (uint8 RGB, (H, W, 3)) with the given thresholds."""
    return MarkerSegmenter(config).blobs(image)
