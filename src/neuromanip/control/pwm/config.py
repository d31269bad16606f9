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
#: a move or as creep/droop while holding. The onset lag is not set here: it follows from
#: the observer and the delays (``onset_delay_s``: the median's extra tick, the travel to
#: the wider threshold, and the sensor's own ``sensor_delay_s``, which a camera sets).
NOISY_SENSOR: dict[str, float | int] = {
    "reading_median_ticks": 3,
    "onset_deg": 1.0,
    "drift_deg": 1.0,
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
MoveScheme = Literal["onset", "timed"]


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
        0.5,
        "share of an edge's measured change applied to that wire's edges at every angle "
        "(an ambient change shifts all edges by dT_amb/dT_1); 0.5: after a 10-15 C step "
        "the first staircase within 1.1 deg, against 5.8 with 0 (20 -> 35 C, measured)",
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
    onset_lag: float | None = knob(
        None,
        "z change between the true onset and the tick it is seen (duty units); None: derived "
        "each onset from the observer's heating rate times onset_delay_s (sensor, filter, "
        "joint and threshold delays), a number overrides it",
        range=(0.0, 0.2),
    )
    sensor_delay_s: float = knob(
        0.0,
        "measurement delay of the angle sensor (s): 0 for exact angles; a camera sets its "
        "frame-to-angle latency (see onset_delay_s)",
        range=(0.0, 1.0),
    )
    joint_lag_s: float = knob(
        0.01,
        "mechanical lag of the joint behind the wire (s): a stiff tendon line, the first "
        "0.3 deg within one 1 kHz-model step of 10 ms (measured on the simulated hand's "
        "slow onsets)",
        range=(0.0, 1.0),
    )
    move_scheme: MoveScheme = knob(  # noqa: RUF009 (a Literal alias, not a call)
        "onset",
        "'onset': heat (cool) at the move duty until the observer is approach_margin from the "
        "learned edge, approach at approach_drive until the joint starts to move, then the "
        "network times the rest from there; 'timed': the network times the whole pulse from "
        "the start (the first design)",
    )
    approach_margin: float = knob(
        0.12,
        "onset scheme: distance from the learned edge at which the fast heating (cooling) "
        "stops (duty units): 20 K at 164 K per duty, more than a 15 C ambient step moves the "
        "edge (measured: 0.08 let 20 -> 35 C overshoot 5.8 deg, 0.12 1.1 deg)",
        range=(0.0, 1.0),
    )
    approach_drive: float = knob(
        0.15,
        "onset scheme: the approach and the rest of the move head for the edge + this "
        "(duty units; up; the edge - this down): ~40 deg/s of transformation at the edge "
        "((A_f - A_s)/164 K + latent 0.18 per 105 deg), 1 deg of travel in 25 ms",
        range=(0.01, 1.0),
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
    timing_hidden: int = knob(
        0,
        "hidden generalised neurons of the timing network: 0 = one generalised layer (3 "
        "inputs -> outputs), n = the seed's multi-layer network of Figs. 7 and 10 (3 -> n "
        "-> outputs, trained by Eq. 9-10)",
        range=(0, 256),
    )
    multilayer_learning_rate: float = knob(
        0.01,
        "p of Eq. 9-10 for the multi-layer timing network (timing_hidden > 0): on the 20 C "
        "staircase 0.2 and 0.05 diverged, 0.01 converged",
        range=(0.0, 0.33),
    )
    physical_prior: bool = knob(
        True,
        "start the networks from the physical prior (networks.prior_timing); False: the "
        "timing consequents start at zero (an ablation)",
    )
    observer: bool = knob(
        True,
        "the thermal observer; False (an ablation): z is the steady state of the duty "
        "applied, D/(1 - r xi), no thermal memory and no latent heat",
    )
    learn_edges: bool = knob(
        True, "retune the edge network; False (an ablation): the edges stay at their prior"
    )
    transformation_width: float = knob(
        0.061,
        "onset scheme prior: A_f - A_s over the hot wire's rise per duty (duty units); "
        "Dynalloy HT 98 - 88 C over 164 K",
        range=(0.0, 1.0),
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
        if self.timing_hidden and self.network != "generalised":
            raise UserError(
                f"{owner}: timing_hidden={self.timing_hidden!r} needs network='generalised' "
                f"(got {self.network!r}); the MLP sets its size by mlp_hidden"
            )


def onset_delay_s(config: PWMConfig) -> float:
    """Time from a move's true onset to the tick the controller sees it (s): the joint's
    lag behind the wire (``joint_lag_s``), the sensor's measurement delay
    (``sensor_delay_s``), the median filter's delay ((k - 1)/2 control periods of
    ``reading_median_ticks`` = k). (The travel to the onset threshold itself counts in z,
    not in time: ``observer.derived_onset_lag``.)

    A camera calls it with its own delay: ``onset_delay_s(replace(cfg, sensor_delay_s=d))``,
    or sets ``PWMConfig.sensor_delay_s`` and lets the controller derive the lag itself.
    """
    median_s = 0.5 * (config.reading_median_ticks - 1) * config.control_period_s
    return config.joint_lag_s + config.sensor_delay_s + median_s
