"""Configuration of the two-duty PWM controller (``PWMConfig``), the ``NOISY_SENSOR``
overrides, and the indices of the networks' outputs (kinds of move, hysteresis edges).

Light: numpy only (the CLI reads these knobs for ``--help``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from neuromanip.config import Knobs, check_range, knob
from neuromanip.errors import UserError

FloatArray = NDArray[np.float64]
DEG = math.pi / 180.0

#: PWMConfig overrides for a controller that reads noisy angles (a camera): the median of
#: the last 3 readings, and 1 deg (instead of 0.3) before a change counts as the onset of
#: a move or as creep/droop while holding. Seen later, the onset finds the wire further
#: past its edge: one more tick of filter delay and 0.7 deg more travel double the time
#: from the true onset (~50 -> ~100 ms), so onset_lag doubles too (0.015 -> 0.03; of
#: 0.015, 0.025, 0.03, 0.035, 0.05 the best on seed 0 at 20 C, and better than 0.015 on
#: seeds 1-2 and at 15 and 25 C). Measured in ``studies.camera_loop`` (README, camera):
#: with 0.2 deg noise per reading the seed's settings reach 57 deg worst, these 2.2; on
#: exact angles 0.83 instead of 0.74.
NOISY_SENSOR: dict[str, float | int] = {
    "reading_median_ticks": 3,
    "onset_deg": 1.0,
    "drift_deg": 1.0,
    "onset_lag": 0.03,
}

#: The seven kinds of move, one output of the timing network each (per actuator).
MOVE_KINDS: tuple[str, ...] = (
    "up_after_up",
    "up_after_down",
    "down_after_up",
    "down_after_down",
    "up_from_cold",
    "correction_up",
    "correction_down",
)
UU, UD, DU, DD, COLD, CU, CD = range(7)
N_KINDS = len(MOVE_KINDS)
#: The four edges of the hysteresis window, one output of the edge network each.
EDGE_KINDS: tuple[str, ...] = (
    "heat_after_up",
    "heat_after_down",
    "cool_after_up",
    "cool_after_down",
)
HEAT_UP, HEAT_DOWN, COOL_UP, COOL_DOWN = range(4)
N_EDGES = len(EDGE_KINDS)

NetworkKind = Literal["generalised", "mlp"]


@dataclasses.dataclass(frozen=True)
class PWMConfig(Knobs):
    """The two-duty PWM controller: its networks, its retuning and its thermal observer."""

    control_period_s: float = knob(
        0.02, "control period (s): 50 Hz, the camera's rate", range=(1e-3, 1.0)
    )
    move_duty: float = knob(
        1.0,
        "duty while moving up (0-1): 1 = Fig. 8's maximum speed, less = Fig. 9",
        range=(0.05, 1.0),
    )
    settle_s: float = knob(
        0.4,
        "wait after a pulse before the achieved angle is read (s): the joint lags the wire "
        "by ~50 ms and rings once",
        range=(0.0, 10.0),
    )
    max_angle_deg: float = knob(
        100.0, "upper end of the networks' angle range (deg): the limit", range=(1.0, 180.0)
    )
    angle_knots: int = knob(
        11, "antecedent triangles per input of the timing network (10 deg apart over 0-100)"
    )
    drive_range: float = knob(
        0.4,
        "the timing network's u input spans [-drive_range, drive_range] (duty units)",
        range=(1e-3, 1.0),
    )
    learning_rate: float = knob(
        0.2, "p of Eq. 10 for the timing network (per sample)", range=(0.0, 0.33)
    )
    edge_knots: int = knob(6, "antecedent triangles over the angle in the edge network")
    edge_learning_rate: float = knob(
        0.15, "p of Eq. 10 for the edge network (per sample)", range=(0.0, 0.33)
    )
    edge_common_mode: float = knob(
        1.0,
        "share of an edge's measured change applied to the other three edges at that angle "
        "(an ambient change moves all four)",
        range=(0.0, 1.0),
    )
    heat_edge_init: float = knob(
        0.42,
        "initial heating edge (duty units): (A_s - 20 C)/164 K at the datasheet's A_s = 88 C, "
        "rounded up for the lower stress of the rest pose",
        range=(0.0, 1.0),
    )
    cool_edge_init: float = knob(
        0.28,
        "initial cooling edge (duty units): (M_s - 20 C)/164 K at M_s = 72 C, less stress "
        "(0 to heat_edge_init)",
    )
    edge_global_share: float = knob(
        0.0,
        "share of an edge's measured change applied to that wire's edges at every angle "
        "(an ambient change shifts all edges by dT_amb/dT_1)",
        range=(0.0, 1.0),
    )
    hold_fraction: float = knob(
        0.5,
        "where in the hysteresis window the hold duty puts the wire (0 cool edge, 1 heat)",
        range=(0.0, 1.0),
    )
    onset_deg: float = knob(
        0.3, "angle change that marks the onset of a move (deg)", range=(1e-3, 10.0)
    )
    onset_lag: float = knob(
        0.015,
        "z change between the true onset and the tick it is seen (duty units): ~50 ms of "
        "joint lag at full heating",
        range=(0.0, 0.2),
    )
    normalise_by_drive: bool = knob(
        True,
        "the network gives the pulse's heat above the losses (duty s): the pulse length is "
        "that over the net drive, move duty/(1 - r xi) - heating edge up, the cooling edge "
        "down (the losses there); follows the ambient through the learned edges",
    )
    min_net_drive: float = knob(0.05, "floor of the net drive (duty units)", range=(1e-3, 1.0))
    replan_at_onset: bool = knob(
        False,
        "when a move sets the joint in motion the wire is at its edge: ask the network again "
        "for the rest of the pulse (u measured there) and learn from both points",
    )
    drift_deg: float = knob(
        0.3,
        "creep or droop while holding that counts as an edge crossing (deg)",
        range=(1e-3, 10.0),
    )
    reading_median_ticks: int = knob(
        1,
        "the controller uses the median of the last k angle readings (1: each reading as it "
        "is, the seed's exact angles); NOISY_SENSOR sets 3, with wider thresholds",
        range=(1, 50),
    )
    max_corrections: int = knob(
        0, "corrective moves per reference change (0: the seed's scheme, none)", range=(0, 10)
    )
    correction_tolerance_deg: float = knob(
        1.0, "error that triggers a correction (deg)", range=(0.01, 90)
    )
    correction_delay_s: float = knob(
        1.0, "wait after settling before correcting (s)", range=(0.0, 60.0)
    )
    cold_threshold: float = knob(
        0.03,
        "z below which a wire counts as cold (a start from rest, duty units)",
        range=(0.0, 1.0),
    )
    max_move_s: float = knob(4.0, "longest pulse the network may ask for (s)", range=(0.01, 60.0))
    time_constant_s: float = knob(
        1.74,
        "observer: wire thermal time constant m c_p/(h A_s) (s); Dynalloy F1140 data, "
        "see observer_constants()",
        range=(0.01, 100.0),
    )
    resistance_drop: float = knob(
        0.2,
        "observer: 1 - R_martensite/R_austenite (-); Dynalloy F1140: 80/100",
        range=(0.0, 0.9),
    )
    latent_duty: float = knob(
        0.177,
        "observer: latent heat of a full transformation in duty units (-); Dynalloy F1140 "
        "5.78 cal/g over 0.2 cal/(g C) x 164 K per unit duty",
        range=(0.0, 1.0),
    )
    transformation_span_deg: float = knob(
        105.0,
        "observer: joint angle of a full transformation (deg); 4 % of 0.2 m over a 4 mm "
        "moment arm is 115 deg, less the tendon and wire stretch (measured 105)",
        range=(1.0, 360.0),
    )
    network: NetworkKind = knob(  # noqa: RUF009 (a Literal alias, not a call)
        "generalised", "'generalised' (Eq. 1-10) or 'mlp' (the plain-MLP baseline)"
    )
    mlp_hidden: int = knob(30, "hidden tanh units of the timing MLP (mlp only)", range=(1, 4096))
    mlp_edge_hidden: int = knob(8, "hidden tanh units of the edge MLP (mlp only)", range=(1, 4096))
    mlp_learning_rate: float = knob(0.05, "SGD step size of the MLPs (mlp only)", range=(0.0, 10.0))
    seed: int = knob(0, "seed of the networks' initialisation")

    def check(self) -> None:
        """Knot counts are integers of at least 2; the cooling edge starts below the
        heating edge."""
        owner = "PWMConfig"
        for name in ("angle_knots", "edge_knots"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 2):
                raise UserError(f"{owner}: {name}={value!r} must be an integer of at least 2")
        check_range(owner, "cool_edge_init", self.cool_edge_init, 0.0, self.heat_edge_init)
