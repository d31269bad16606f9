"""The hand's sensor model: 36 force sensors read as 7-bit counts at 7 Hz, and the motor
potentiometers as 8-bit counts (Matsuoka 1995, sections 1.1, 2.1 and 2.2).

Fixed by the seed
    36 sensors (8 on each of the four fingers, 4 on the palm), 7-bit readings 0–127,
    sampled at 7 Hz (one sample every 1/7 s ≈ 0.14 s, the paper's time unit); the
    potentiometer p(t) of each motor converted to 8 bits; the slip network's reduction of
    the 128 levels to 6 (0 for a reading of 0, 5 for 81–127) and then to 2.

Sensor layout (index → sensor)
    finger f ∈ (finger1, finger2, finger3, thumb): indices 8f … 8f + 7, taxels 1–4 along the
    proximal phalanx (base to tip) and 5–8 along the distal one; palm: 32–35, a 2 × 2 grid
    (upper-outer, upper-inner, lower-outer, lower-inner; "outer" is the fingers' side).
    finger1 is the top finger, finger3 the bottom one (gravity pulls from 1 towards 3).

Force sensor (one taxel: a force-sensing resistor, read through a current-to-voltage
converter, as in Interlink's FSR 400 integration guide, so the voltage is linear in force)
    1. The simulator's normal force on the taxel (MuJoCo ``touch``, N) is averaged over the
       sample period (``reads_per_sample`` evenly spaced reads): the converter's
       anti-alias filter, so a 7 Hz reading is smooth and does not alias contact chatter.
    2. Below the FSR's turn-on force ``turn_on_n`` the sensor is open and reads exactly 0.
    3. Above it: counts = round(127 (F − F_on) / (F_fs − F_on) + σ n), n ~ N(0, 1) from the
       run's seeded generator, σ = ``noise_counts`` (FSR and converter noise, half an LSB),
       clipped to 0–127 (saturation at the full-scale force ``full_scale_n``).
    The full scale, 10 N, and the turn-on, 0.1 N, are the FSR 402's rated range.

Shear rows (``sim.grasp.shear``; values the seed leaves open, sourced here, one place)
    Each of the three fingers also carries ``shear_rows`` = 3 rows of force sensors across
    the slip direction (section 2.2: "multiple rows of pressure sensors perpendicular to
    the direction of slip"; three because the slip network has six inputs, three rows ×
    two time steps), ``shear_row_pitch_m`` = 5 mm apart: the active-area diameter of
    Interlink's FSR 400 (5.08 mm), the smallest FSR of the seed's era, so the three rows
    span 15 mm of the 18 mm thick finger; under an elastomer skin of
    ``skin_thickness_m`` = 1 mm, about the epidermis of a human fingertip (0.8–1 mm).
    Each row is read like a taxel (turn-on, 7 bits, noise).

Potentiometer
    counts = round(255 · L / L_range + σ_p n), clipped to 0–255, where L is the motor's cable
    travel from the open position (m) and L_range its full travel; read at the sample
    instant (no averaging: the pot is a position, not a rate).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.config import Knobs, check_range, knob
from neuromanip.errors import UserError

N_SENSORS = 36
"""Force sensors in all (seed: "four motors and 36 sensors")."""
SENSORS_PER_FINGER = 8
N_FINGERS = 4
N_PALM = 4
COUNTS_MAX = 127
"""7-bit readings (seed: "expressed in a seven bit digital number", "128 levels")."""
POT_COUNTS_MAX = 255
"""8-bit potentiometer (seed: "converted to an eight bit digital information")."""
SAMPLE_RATE_HZ = 7.0
"""Sensor sampling rate (seed: "recorded at 7 hertz")."""
SAMPLE_PERIOD_S = 1.0 / SAMPLE_RATE_HZ
"""One sample, ≈ 0.1429 s (the paper's "one unit is 0.14 seconds")."""
SLIP_LAG_SAMPLES = 2
"""The slip network's two time steps are 2 samples (2/7 s ≈ 0.28 s) apart."""

FINGER_NAMES: tuple[str, ...] = ("finger1", "finger2", "finger3", "thumb")
PALM_NAMES: tuple[str, ...] = ("palm1", "palm2", "palm3", "palm4")
SENSOR_NAMES: tuple[str, ...] = (
    tuple(
        f"{finger}_{'prox' if k < 4 else 'dist'}{k % 4 + 1}"
        for finger in FINGER_NAMES
        for k in range(SENSORS_PER_FINGER)
    )
    + PALM_NAMES
)

MAX_PAD_SPAN_M = 0.03
"""The shear rows must fit on a finger's object-facing pad (the finger is 18 mm thick)."""

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class TactileConfig(Knobs):
    """Constants of the force-sensor and potentiometer model (values the seed leaves open)."""

    full_scale_n: float = knob(
        10.0,
        "taxel force read as 127 counts (N): the FSR 402's rated upper range",
        range=(1e-3, 1e4),
    )
    turn_on_n: float = knob(
        0.1, "FSR turn-on force (N): below it the taxel reads exactly 0 (at most full scale / 2)"
    )
    noise_counts: float = knob(
        0.5, "RMS noise of a touched taxel before rounding (counts): half an LSB", range=(0.0, 20.0)
    )
    pot_noise_counts: float = knob(
        0.5, "RMS potentiometer noise before rounding (counts)", range=(0.0, 20.0)
    )
    reads_per_sample: int = knob(
        10,
        "simulator reads averaged into one 7 Hz sample (boxcar anti-alias filter)",
        range=(1, 1000),
    )

    shear_rows: int = knob(
        3, "sensor rows per finger pad across the slip direction (section 2.2)", range=(1, 64)
    )
    shear_row_pitch_m: float = knob(
        0.005,
        "distance between adjacent shear rows (m): an FSR 400's 5 mm active diameter",
        range=(1e-4, 0.03),
    )
    skin_thickness_m: float = knob(
        0.001,
        "elastomer skin over the shear rows (m), about a human fingertip's epidermis",
        range=(1e-5, 0.02),
    )

    def check(self) -> None:
        """The turn-on force lies between 0 and half the full scale; the shear rows fit on
        a finger's pad (rows × pitch at most 30 mm)."""
        check_range("TactileConfig", "turn_on_n", self.turn_on_n, 0.0, self.full_scale_n / 2)
        span_m = self.shear_rows * self.shear_row_pitch_m
        if span_m > MAX_PAD_SPAN_M:
            raise UserError(
                f"TactileConfig: shear_rows={self.shear_rows} × shear_row_pitch_m="
                f"{self.shear_row_pitch_m!r} spans {span_m * 1000:.1f} mm; the rows must fit "
                f"on a finger pad (at most {MAX_PAD_SPAN_M * 1000:.0f} mm)"
            )


def force_counts(
    force_n: ArrayLike, config: TactileConfig, rng: np.random.Generator | None
) -> IntArray:
    """7-bit counts (0–127) of sample-averaged taxel forces ``force_n`` (N), any shape.

    ``rng=None`` gives the noise-free reading (used by tests and hand calculations).
    """
    force = np.asarray(force_n, dtype=np.float64)
    span = config.full_scale_n - config.turn_on_n
    value = COUNTS_MAX * (force - config.turn_on_n) / span
    if rng is not None and config.noise_counts > 0:
        value = value + config.noise_counts * rng.standard_normal(force.shape)
    counts = np.clip(np.rint(value), 0, COUNTS_MAX).astype(np.int64)
    return np.where(force > config.turn_on_n, counts, 0)


def potentiometer_counts(
    travel_fraction: ArrayLike, config: TactileConfig, rng: np.random.Generator | None
) -> IntArray:
    """8-bit counts (0–255) of the motor travel as a fraction of its full range."""
    value = POT_COUNTS_MAX * np.asarray(travel_fraction, dtype=np.float64)
    if rng is not None and config.pot_noise_counts > 0:
        value = value + config.pot_noise_counts * rng.standard_normal(value.shape)
    return np.clip(np.rint(value), 0, POT_COUNTS_MAX).astype(np.int64)


def six_levels(counts: ArrayLike) -> IntArray:
    """The seed's first reduction: 0 → 0, 1–20 → 1, 21–40 → 2, 41–60 → 3, 61–80 → 4, 81–127 → 5.

    The seed fixes the ends (0 for a reading of 0, 5 for 81–127); levels 1–4 split 1–80 into
    equal bands of 20 counts.
    """
    c = np.asarray(counts, dtype=np.int64)
    return np.where(c <= 0, 0, np.minimum((c - 1) // 20 + 1, 5)).astype(np.int64)


def two_levels(levels: ArrayLike) -> IntArray:
    """The seed's second reduction to two levels: 0 (level 0, untouched) or 1 (levels 1–5)."""
    return (np.asarray(levels, dtype=np.int64) > 0).astype(np.int64)


def finger_readings(counts: ArrayLike) -> IntArray:
    """Per-finger reading: the largest of each finger's 8 taxels, shape (..., 4)."""
    c = np.asarray(counts, dtype=np.int64)
    fingers = c[..., : N_FINGERS * SENSORS_PER_FINGER]
    return fingers.reshape(*c.shape[:-1], N_FINGERS, SENSORS_PER_FINGER).max(axis=-1)
