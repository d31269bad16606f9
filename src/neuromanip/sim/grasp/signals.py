"""Records of the grasp hand's protocols and the signal processing of its readings (no
learning): the 7 Hz trace, the sensor model applied to it, curling features and slip.

``RawTrace`` is the noise-free physics of one protocol; ``sense`` turns it into the 7-bit
force counts and 8-bit potentiometer counts of ``neuromanip.sim.grasp.tactile``.
``curl_features`` are the hardness features of section 2.1.1; the slip ground truth
("visual feedback") is the object's fall relative to the palm.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.grasp.config import CURL_SAMPLES, HOLD_SAMPLES, GraspHandConfig
from neuromanip.sim.grasp.tactile import (
    TactileConfig,
    finger_readings,
    force_counts,
    potentiometer_counts,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclasses.dataclass
class RawTrace:
    """Noise-free physics of one protocol, sampled at 7 Hz (index 0 is t = 0).

    ``touch_n`` (n+1, 36): sample-averaged taxel forces (N); ``travel`` (n+1, 4): cable
    travel of each motor as a fraction of its range, at the sample instant;
    ``object_m`` (n+1, 3): object position (m, world = palm frame); ``compression_m``
    (n+1,): deepest object compression within each sample (m); ``grip_n`` (n+1,): largest
    total normal force of the fingers on the object within each sample (N).
    """

    touch_n: FloatArray
    travel: FloatArray
    object_m: FloatArray
    compression_m: FloatArray
    grip_n: FloatArray
    release_sample: int | None = None

    @property
    def n_samples(self) -> int:
        """Samples after t = 0."""
        return self.touch_n.shape[0] - 1

    def arrays(self) -> dict[str, FloatArray]:
        """The trace as named arrays (for checkpoints)."""
        return {
            "touch_n": self.touch_n,
            "travel": self.travel,
            "object_m": self.object_m,
            "compression_m": self.compression_m,
            "grip_n": self.grip_n,
        }


@dataclasses.dataclass(frozen=True)
class Sensed:
    """A trace as the hand reads it: 7-bit force counts (n+1, 36), 8-bit pots (n+1, 4)."""

    counts: IntArray
    pots: IntArray


def sense(trace: RawTrace, tactile: TactileConfig, rng: np.random.Generator | None) -> Sensed:
    """Apply the sensor model (noise from ``rng``; ``None`` for noise-free readings)."""
    return Sensed(
        counts=force_counts(trace.touch_n, tactile, rng),
        pots=potentiometer_counts(trace.travel, tactile, rng),
    )


# --- signal processing of the readings ---------------------------------------------


@dataclasses.dataclass(frozen=True)
class CurlFeatures:
    """Hardness features of one curling experiment (section 2.1.1)."""

    delta_t_units: int
    """Δt: samples (units of 1/7 s ≈ 0.14 s) in which dp/dt is neither the free rate nor 0."""
    max_force_counts: int
    """The curled finger's largest 7-bit reading."""


def curl_features(sensed: Sensed, *, finger: int = 1) -> CurlFeatures:
    """Δt and the maximum force reading from a curling experiment's readings.

    1. dp_k = p_k − p_{k−1} (8-bit counts per sample) over the curl and hold phases.
    2. The free rate v is the median of dp_1 … dp_3 (the finger has not reached the object).
    3. A sample is "dp/dt not constant" if 2 < dp_k < v − max(2, 0.15 v) counts: the finger
       still moves (above the potentiometer noise) but slower than free.
    4. Δt counts those samples; the force feature is the finger's largest reading (max over
       its 8 taxels) in the curl and hold phases.
    """
    span = CURL_SAMPLES + HOLD_SAMPLES
    p = sensed.pots[: span + 1, finger].astype(np.float64)
    dp = np.diff(p)
    free = float(np.median(dp[:3]))
    slow = free - max(2.0, 0.15 * free)
    moving = (dp > 2.0) & (dp < slow)
    readings = finger_readings(sensed.counts[: span + 1])[:, finger]
    return CurlFeatures(int(moving.sum()), int(readings.max()))


def slip_displacement_m(trace: RawTrace) -> FloatArray:
    """Downward displacement of the object since release, per sample (m, ≥ 0 downwards).

    Slip is motion along gravity (−z), across the fingers. The object also settles a few
    mm towards the palm when the fixture lets go (the fingers press it into the palm's
    soft contact); that horizontal shift is not slip.
    """
    start = trace.release_sample if trace.release_sample is not None else 0
    return np.maximum(trace.object_m[start, 2] - trace.object_m[:, 2], 0.0)


def trial_slipped(trace: RawTrace, config: GraspHandConfig) -> bool:
    """Ground truth ("visual feedback"): the object fell more than ``slip_threshold_m``
    relative to the palm between release and the end of the trial."""
    if trace.release_sample is None:
        return False
    fall = trace.object_m[trace.release_sample, 2] - trace.object_m[-1, 2]
    return bool(fall > config.slip_threshold_m)


def window_slip_labels(trace: RawTrace, config: GraspHandConfig, lag: int) -> IntArray:
    """Per window (k, k + lag): 1 if the object fell more than ``window_slip_threshold_m``."""
    fall = trace.object_m[:-lag, 2] - trace.object_m[lag:, 2]
    return (fall > config.window_slip_threshold_m).astype(np.int64)
