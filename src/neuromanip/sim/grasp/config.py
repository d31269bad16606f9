"""The grasp hand's configuration and protocol constants (light: no MuJoCo import).

``GraspHandConfig`` holds the physical constants of the hand, its motors, the shared object
geometry and the timing; the model they describe (frames, cables, motors, contacts) is
explained in ``neuromanip.sim.grasp.mjcf``, the protocols in ``neuromanip.sim.grasp.hand``.
"""

from __future__ import annotations

import dataclasses
import math

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError
from neuromanip.sim.grasp.tactile import SAMPLE_PERIOD_S

CURL_SAMPLES = 21
"""3 s of curling at 7 Hz."""
HOLD_SAMPLES = 14
"""2 s of holding."""
STRAIGHTEN_SAMPLES = 21
"""3 s of straightening."""
N_ACTIONS = 8
"""Candidate grasp actions (seed: "eight cases of grasping potential positions")."""

SQUEEZE_M: tuple[float, ...] = (0.0001, 0.00015, 0.0002, 0.0003, 0.0005, 0.001, 0.002, 0.004)
"""Cable travel beyond first contact of the 8 grasp actions (m), the same for all motors.

Roughly log-spaced from 0.1 mm (one potentiometer count is 0.098 mm) to 4 mm of cable:
the lightest grasp drops even the hardest object now and then, the firmest holds every
training object and crushes the softest (compression above 30 % of the radius), and the
lightest grasp that holds moves from index 1–2 (hard) to 5 (100–200 N/m) with compliance.

Physical sense: all objects share mass (0.1 kg) and friction (0.8), so what decides slip
is the normal force the squeeze builds, K × compression: on a soft object the same cable
travel mostly compresses the surface and builds little force, so weak grasps (indices
0–3, up to 4 on the softest) drop the 100–400 N/m objects, while the firmest (index 7)
compresses them past 30 % of the radius (crushed). On the hardest objects only index 0
slips, now and then. There are no heavy or slippery objects in the catalogue, so the
ranking of the actions is by compliance alone (ground truth per object and action:
``ground_truth_per_object`` in the grasp study's results.json)."""

_SIZE_M = (1e-4, 1.0)  # the allowed range of every length of the hand (m)


@dataclasses.dataclass(frozen=True)
class GraspHandConfig(Knobs):
    """Physical constants of the hand, its motors, the shared object geometry and timing."""

    timestep_s: float = knob(
        1.0 / 350.0, "physics step (s): 50 steps per 1/7 s sample", range=(1e-5, 0.01)
    )
    gravity_m_s2: float = knob(
        9.81, "gravitational acceleration along -z (m/s^2)", range=(0.0, 100.0)
    )
    palm_half_width_m: float = knob(0.05, "half width of the palm plate along x (m)", range=_SIZE_M)
    palm_half_height_m: float = knob(
        0.05, "half height of the palm plate along z (m)", range=_SIZE_M
    )
    palm_thickness_m: float = knob(0.012, "palm plate thickness (m)", range=_SIZE_M)
    finger_radius_m: float = knob(0.009, "phalanx radius (m): an 18 mm thick finger", range=_SIZE_M)
    proximal_length_m: float = knob(
        0.045, "proximal phalanx length (m), adult-hand scale", range=_SIZE_M
    )
    distal_length_m: float = knob(0.035, "distal phalanx length (m)", range=_SIZE_M)
    phalanx_mass_kg: float = knob(
        0.012, "mass of one phalanx (kg): plastic shell and sensors", range=(1e-4, 10.0)
    )
    finger_base_x_m: float = knob(0.04, "|x| of the finger and thumb bases (m)", range=_SIZE_M)
    finger_spacing_m: float = knob(
        0.025, "vertical distance between adjacent fingers (m)", range=_SIZE_M
    )
    rest_flexion_rad: float = knob(
        0.5236, "pre-flexion of the open finger (rad), 30 degrees", range=(0.0, math.pi / 2)
    )
    joint_range_rad: float = knob(
        math.pi / 2, "range of each finger joint (rad)", range=(0.1, math.pi)
    )
    pulley_radius_m: float = knob(0.008, "cable moment arm at each joint (m)", range=_SIZE_M)
    object_radius_m: float = knob(
        0.03, "object radius (m): all objects are this size", range=_SIZE_M
    )
    object_half_length_m: float = knob(
        0.035,
        "half length of the object's straight part (m): all three fingers on it",
        range=(0.0, 1.0),
    )
    object_mass_kg: float = knob(0.1, "object mass (kg)", range=(1e-4, 10.0))
    object_palm_gap_m: float = knob(
        0.0, "gap between the held object and the palm (m): touching, no force", range=(0.0, 0.1)
    )
    stall_tension_n: float = knob(30.0, "motor stall force on the cable T_s (N)", range=(1e-3, 1e4))
    fold_time_s: float = knob(
        3.0, "time for the free finger to fold fully (s) (seed: 3 s)", range=(0.1, 60.0)
    )
    motor_time_constant_s: float = knob(
        0.01,
        "motor mechanical time constant (s): sets the reflected rotor inertia",
        range=(1e-4, 1.0),
    )
    saturation_fraction: float = knob(
        0.1, "driver saturation band e_sat as a fraction of the cable travel", range=(1e-4, 0.5)
    )
    contact_impedance: float = knob(
        0.9, "MuJoCo contact impedance d (solimp d0 = dwidth)", range=(0.01, 0.99)
    )
    impratio: float = knob(
        1000.0,
        "friction-to-normal impedance ratio (elliptic cones): stiff, creep-free friction",
        range=(1.0, 1000.0),
    )
    noslip_iterations: int = knob(
        0,
        "noslip post-solver iterations (off: it perturbs normal forces, see Contacts)",
        range=(0, 1000),
    )
    placement_jitter_m: float = knob(
        0.001, "std of the object's placement offset along x and z per trial (m)", range=(0.0, 0.01)
    )
    hold_samples: int = knob(
        10, "samples the hand holds after releasing the object", range=(3, 200)
    )
    slip_threshold_m: float = knob(
        0.005,
        "fall of the object relative to the palm that counts as a slipped trial (m)",
        range=(1e-4, 0.1),
    )
    window_slip_threshold_m: float = knob(
        0.001,
        "fall within one 2-sample window that labels the window as slipping (m)",
        range=(1e-4, 0.1),
    )

    def check(self) -> None:
        """The physics step must divide the 1/7 s sample period."""
        steps = SAMPLE_PERIOD_S / self.timestep_s
        if abs(steps - round(steps)) > 1e-6:
            raise UserError(
                f"GraspHandConfig: timestep_s={self.timestep_s!r} must divide the 1/7 s sample "
                "period into a whole number of steps (e.g. 1/700 or 1/1400)"
            )

    # --- derived motor constants ------------------------------------------------------
    @property
    def cable_travel_m(self) -> float:
        """Full cable travel L_range = r (range1 + range2) (m)."""
        return 2.0 * self.pulley_radius_m * self.joint_range_rad

    @property
    def no_load_speed_m_s(self) -> float:
        """v_0: the free finger folds fully in ``fold_time_s`` (m/s of cable)."""
        return self.cable_travel_m / self.fold_time_s

    @property
    def back_emf_damping_n_s_per_m(self) -> float:
        """b = T_s / v_0, the slope of the torque–speed line (N s/m of cable)."""
        return self.stall_tension_n / self.no_load_speed_m_s

    @property
    def reflected_mass_kg(self) -> float:
        """Rotor inertia reflected to the cable, m = τ_m b (kg)."""
        return self.motor_time_constant_s * self.back_emf_damping_n_s_per_m

    @property
    def servo_kp_n_per_m(self) -> float:
        """Driver gain times stall force, kp = T_s / e_sat (N/m of cable)."""
        return self.stall_tension_n / (self.saturation_fraction * self.cable_travel_m)

    @property
    def steps_per_sample(self) -> int:
        """Physics steps in one 1/7 s sample."""
        return round(SAMPLE_PERIOD_S / self.timestep_s)
