"""The simulation harness of the SMA controllers: ``run_control`` drives a hand with a
``Controller`` through reference ``Segment``s (Fig. 11's ``staircase``) and reports each
segment's error, settling time and energy (``SegmentResult``, ``ControlTrace``).

``run_control(..., measure=f)``: the controller sees ``f(true angles, t)`` instead of the
true angles (e.g. a camera); NaN = missing, the last valid measurement is held.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike

from neuromanip.control.pwm.config import DEG, FloatArray
from neuromanip.errors import UserError
from neuromanip.sim.sma.wire import check_temperature

if TYPE_CHECKING:
    from neuromanip.sim.sma.hand import SMAHand


class Controller(Protocol):
    """What ``run_control`` drives: a reference setter and a 50 Hz duty law."""

    batch: int
    n_actuators: int

    def set_reference(self, reference_rad: ArrayLike, angles_rad: FloatArray) -> None:
        """New references (rad, broadcast to (batch, n_actuators))."""

    def step(self, angles_rad: FloatArray) -> FloatArray:
        """Duty (0–1) for the next control period from the measured angles (rad)."""


@dataclasses.dataclass(frozen=True)
class Segment:
    """Hold one reference (rad, broadcast to (batch, n_actuators)) for ``duration_s``."""

    duration_s: float
    reference_rad: float | FloatArray


@dataclasses.dataclass
class SegmentResult:
    """What happened during one segment (angles in rad, energy in J)."""

    reference_rad: FloatArray  # (batch, n_actuators)
    final_angle_rad: FloatArray  # (batch, n_actuators), at the end of the segment
    # (batch, n_actuators): when the angle last entered the band; NaN if outside at the end
    settling_s: FloatArray
    energy_j: FloatArray  # (batch,): electrical energy of all the hand's wires
    moves: FloatArray  # (batch, n_actuators): moves started (PWM controllers; else 0)
    ambient_c: float  # mean ambient during the segment (C)

    @property
    def error_deg(self) -> FloatArray:
        """Final angle − reference (deg)."""
        return np.degrees(self.final_angle_rad - self.reference_rad)


@dataclasses.dataclass
class ControlTrace:
    """Per-segment results and, when recorded, the 50 Hz series of hand 0."""

    segments: list[SegmentResult]
    time_s: FloatArray
    angle_rad: FloatArray  # (ticks, n_actuators)
    duty: FloatArray  # (ticks, n_actuators)
    reference_rad: FloatArray  # (ticks, n_actuators)
    ambient_c: FloatArray  # (ticks,)
    end_time_s: float
    # (ticks, n_actuators): what the controller saw (hand 0) at the start of each tick
    # (time_s - period), NaN readings replaced by the held last valid measurement
    measured_rad: FloatArray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))
    # (batch, n_actuators): ticks at which the measurement was missing (NaN) and held
    missing_ticks: FloatArray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))


#: ``measure(angles_true_rad (batch, n_actuators), t_s) -> angles seen (rad, NaN = missing)``
MeasureFn = Callable[[FloatArray, float], FloatArray]


def staircase(
    desired_deg: Sequence[float] = tuple(range(10, 100, 10)),
    *,
    step_s: float = 4.0,
    rest_s: float = 8.0,
) -> list[Segment]:
    """Fig. 11's protocol: rest (wires off), then each desired angle for ``step_s``."""
    if step_s <= 0 or rest_s < 0:
        raise UserError(f"step_s={step_s!r} must be > 0 and rest_s={rest_s!r} >= 0")
    out = [Segment(rest_s, 0.0)] if rest_s > 0 else []
    out.extend(Segment(step_s, math.radians(d)) for d in desired_deg)
    return out


def run_control(
    controller: Controller,
    hand: SMAHand,
    segments: Sequence[Segment],
    ambient_c: float | Callable[[float], float],
    *,
    start_time_s: float = 0.0,
    band_deg: float = 1.0,
    record: bool = False,
    measure: MeasureFn | None = None,
) -> ControlTrace:
    """Drive ``hand`` with ``controller`` through ``segments`` (thermal model at the hand's
    ``dt_s``, control at the controller's period).

    ``ambient_c``: a temperature (C) or a function of the scenario time (s, counted from
    ``start_time_s``), read once per control period. ``band_deg``: the settling band.

    ``measure(angles_true_rad, t_s)``: what the controller sees, called once per control
    period (and at each reference change) with the hand's true actuated angles (batch,
    n_actuators) and the scenario time t_s of that reading; it returns an array of the same
    shape (rad). A NaN entry means "no measurement" (e.g. a marker the camera lost): the
    controller is then given that actuator's last valid measurement (held; before any
    valid one, the true angle at the start of the run: the hand starts from a known pose).
    ``None`` (the default) is the ground truth. Errors, settling and energy in the result
    are always of the true angles.
    """
    period = float(getattr(getattr(controller, "config", None), "control_period_s", 0.02))
    dt = hand.config.wire.dt_s
    n_sub = round(period / dt)
    if n_sub < 1 or abs(n_sub * dt - period) > 1e-9:
        raise UserError(f"control period {period!r} s is not a whole number of {dt!r} s steps")
    if hand.batch != controller.batch or hand.n_actuators != controller.n_actuators:
        raise UserError("controller and hand differ in batch or number of actuators")
    ambient = ambient_c if callable(ambient_c) else (lambda _t, c=float(ambient_c): c)
    band = band_deg * DEG
    t = start_time_s
    results: list[SegmentResult] = []
    series: dict[str, list[object]] = {
        "t": [],
        "angle": [],
        "seen": [],
        "duty": [],
        "ref": [],
        "amb": [],
    }
    angles = hand.actuated_angles_rad
    held = angles.copy()  # the last valid measurement per actuator
    missing = np.zeros(angles.shape)

    def observe(true_rad: FloatArray, t_s: float) -> FloatArray:
        """The measured angles, NaN entries replaced by the held last valid ones."""
        nonlocal held
        if measure is None:
            return true_rad
        seen = np.asarray(measure(true_rad.copy(), t_s), dtype=np.float64)
        if seen.shape != true_rad.shape:
            raise UserError(
                f"measure returned shape {seen.shape}, expected {true_rad.shape} (batch, "
                "n_actuators)"
            )
        if bool(np.isinf(seen).any()):
            raise UserError("measure returned an infinite angle (use NaN for a missing one)")
        gone = np.isnan(seen)
        missing[gone] += 1
        held = np.where(gone, held, seen)
        return held.copy()

    for seg in segments:
        n_ticks = round(seg.duration_s / period)
        controller.set_reference(seg.reference_rad, observe(angles, t))
        ref = np.broadcast_to(np.asarray(seg.reference_rad, dtype=np.float64), angles.shape)
        energy0 = hand.wires.energy_j.sum(axis=1)
        moves0 = np.array(getattr(controller, "moves", np.zeros(angles.shape)), dtype=np.float64)
        last_out = np.zeros(angles.shape)  # time (from the segment start) of the last tick outside
        amb_sum = 0.0
        for k in range(n_ticks):
            amb = check_temperature("ambient_c", ambient(t))
            seen = observe(angles, t)
            duty = controller.step(seen)
            angles = hand.advance(duty, amb, n_sub)
            t += period
            amb_sum += amb if isinstance(amb, float) else float(np.mean(amb))
            outside = np.abs(angles - ref) > band
            last_out = np.where(outside, (k + 1) * period, last_out)
            if record:
                series["t"].append(t)
                series["angle"].append(angles[0].copy())
                series["seen"].append(seen[0].copy())
                series["duty"].append(np.asarray(duty)[0].copy())
                series["ref"].append(ref[0].copy())
                series["amb"].append(float(np.mean(amb)))
        settled = np.abs(angles - ref) <= band
        moves1 = np.array(getattr(controller, "moves", np.zeros(angles.shape)), dtype=np.float64)
        results.append(
            SegmentResult(
                reference_rad=np.array(ref),
                final_angle_rad=angles.copy(),
                settling_s=np.where(settled, last_out, np.nan),
                energy_j=hand.wires.energy_j.sum(axis=1) - energy0,
                moves=moves1 - moves0,
                ambient_c=amb_sum / max(n_ticks, 1),
            )
        )
    n_act = angles.shape[1]

    def stack(key: str, width: int) -> FloatArray:
        return np.array(series[key]) if series[key] else np.zeros((0, width))

    return ControlTrace(
        segments=results,
        time_s=np.array(series["t"]),
        angle_rad=stack("angle", n_act),
        duty=stack("duty", n_act),
        reference_rad=stack("ref", n_act),
        ambient_c=np.array(series["amb"]),
        end_time_s=t,
        measured_rad=stack("seen", n_act),
        missing_ticks=missing,
    )
