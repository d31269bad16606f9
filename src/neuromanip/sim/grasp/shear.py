"""Rows of pressure sensors across the slip direction on the three fingers' pads
(Matsuoka 1995, section 2.2: "Shear is locally detectable sensory information if there
exist multiple rows of pressure sensors perpendicular to the direction of slip").

Layout
    Each of the three fingers carries ``shear_rows`` rows of force sensors on the side that
    faces the object. A row runs along the finger (horizontal, perpendicular to slip,
    which is along gravity, −z); the rows are stacked along z at ``shear_row_pitch_m``, centred
    on the finger's contact line (its axis height, where the simulated contact sits while
    the object is held). Row 0 is the top row, row ``shear_rows − 1`` the bottom one. The row
    count is 3 because the seed's network has six inputs: three rows × two time steps.

Load model ("object-carried": the issue's premise, section 2.2's physics)
    A finger's normal load N (N, the sum of its taxels' sample-averaged forces from the
    simulator) is a line load on the skin surface that rides with the object: when the
    object has fallen s (m) relative to the palm since release, the load line sits s
    below the contact line. MuJoCo's rigid capsule-on-capsule contact keeps the contact
    point on the finger's axis while a smooth capsule slides (measured: its height in the
    phalanx frame moves less than 0.5 mm over falls up to 36 mm); on a real object the load rides
    with the surface it comes from, which this model makes explicit.
    The skin of thickness h spreads the line load onto the sensor plane as Flamant's
    solution for a line load on an elastic half-space (Johnson, Contact Mechanics, 1985,
    eq. 2.16): σ_zz(x) = 2 N h³ / (π (x² + h²)²) per unit length of the row, x measured
    from the load line along the slip direction. A row covering x ∈ [a, b] bears
        F_row = N [Φ(b) − Φ(a)],   Φ(x) = ½ + (atan(x / h) + x h / (x² + h²)) / π,
    Φ the cumulative fraction of the load (Φ(−∞) = 0, Φ(∞) = 1). The rows' forces then
    go through the same FSR model (``tactile.force_counts``: turn-on 0.1 N, 7 bits) and
    the seed's two reductions (128 → 6 → 2 levels) as every other taxel.

Values the seed leaves open
    The row count, pitch and skin thickness are ``TactileConfig`` knobs (``shear_rows``,
    ``shear_row_pitch_m``, ``skin_thickness_m``); their sources are stated there.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.sim.grasp.tactile import SENSORS_PER_FINGER, TactileConfig

SLIP_FINGERS = 3
"""The rows sit on the three fingers (seed: "the three fingers orthogonal to the
direction of slip"), not on the thumb."""

FloatArray = NDArray[np.float64]


def row_edges_m(config: TactileConfig) -> FloatArray:
    """Edges of the rows along z (m, up positive, 0 = the finger's contact line), from the
    top of row 0 down to the bottom of the last row: shape (rows + 1,)."""
    half = config.shear_rows * config.shear_row_pitch_m / 2.0
    return half - config.shear_row_pitch_m * np.arange(config.shear_rows + 1, dtype=np.float64)


def flamant_fraction(x_m: ArrayLike, depth_m: float) -> FloatArray:
    """Φ(x): the fraction of a surface line load borne at ``depth_m`` below the surface
    on the side x' < x of the load line (Flamant, integrated: see the module docstring)."""
    x = np.asarray(x_m, dtype=np.float64)
    h = float(depth_m)
    return 0.5 + (np.arctan(x / h) + x * h / (x * x + h * h)) / np.pi


def row_loads_n(finger_force_n: ArrayLike, fall_m: ArrayLike, config: TactileConfig) -> FloatArray:
    """Force on each row (N) of fingers pressing with ``finger_force_n`` (..., fingers)
    while the object has fallen ``fall_m`` (..., ) since release: shape (..., fingers, rows).

    The load line sits ``fall_m`` below the contact line; the row between edges z_top and
    z_bottom bears N [Φ(z_top + s) − Φ(z_bottom + s)] (z relative to the load line).
    """
    force = np.asarray(finger_force_n, dtype=np.float64)
    fall = np.asarray(fall_m, dtype=np.float64)
    edges = row_edges_m(config)
    relative = edges + fall[..., None, None]  # (..., 1, rows + 1): edges seen from the load
    cumulative = flamant_fraction(relative, config.skin_thickness_m)
    share = cumulative[..., :-1] - cumulative[..., 1:]
    return force[..., None] * share


def finger_forces_n(touch_n: ArrayLike, digits: int = SLIP_FINGERS) -> FloatArray:
    """Normal load of each of the first ``digits`` digits (N; 3: the fingers, 4: with the
    thumb): the sum of its 8 taxels, shape (..., digits)."""
    t = np.asarray(touch_n, dtype=np.float64)
    fingers = t[..., : digits * SENSORS_PER_FINGER]
    return fingers.reshape(*t.shape[:-1], digits, SENSORS_PER_FINGER).sum(axis=-1)
