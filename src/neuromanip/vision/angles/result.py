"""What the camera measures: the twelve flexion joints, in their order everywhere, why an
angle can be missing, and one picture's result (``AngleEstimate``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.sma.hand import JOINT_NAMES
from neuromanip.sim.sma.mjcf import FINGERS

FloatArray = NDArray[np.float64]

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
