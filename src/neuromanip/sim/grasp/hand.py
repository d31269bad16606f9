"""The tendon-driven four-finger hand of Matsuoka 1995 in MuJoCo: curling experiments and
grasp trials with 36 force sensors at 7 Hz.

Frame and geometry (``GraspHandConfig``; the default model is ``assets/grasp_hand.xml``)
    World z is up and gravity pulls along −z. The palm is a vertical plate whose face is
    the plane y = 0 (normal +y): "the palm is perpendicular to the ground and fingers are
    horizontal". Three fingers stack vertically on the +x edge of the palm (finger1 at
    z = +25 mm, finger2 at 0, finger3 at −25 mm) and the thumb opposes them on the −x edge
    (z = 0). Every finger curls in a horizontal plane (hinge axes along z), so the three
    fingers are rows orthogonal to the direction in which gravity makes an object slip.
    At rest each finger is pre-flexed by ``rest_flexion_rad`` (30°, a relaxed hand).
    The object, a vertical capsule (radius 30 mm, 70 mm straight part so that all three
    fingers press its cylinder, 0.1 kg), sits in front of the palm, touching it without
    force, held by a fixture (a weld to a mocap body) until a grasp trial releases it.
    When it slips, the top finger runs off its upper end first: the pressure rows see it.

Fingers and cables
    Each finger has a proximal (45 mm) and a distal (35 mm) phalanx of 9 mm radius on two
    hinges of range 0–90°. "Two coupled joints that are controlled by a cable": one cable
    runs over a pulley of radius r = 8 mm at both joints (a MuJoCo fixed tendon,
    L = r q1 + r q2) and a coupling linkage keeps q2 = q1 (a joint equality), so the finger
    closes as one degree of freedom and the cable travel spans 0 … r π = 25.1 mm.
    Phalanges collide only with the object (explicit contact pairs), not with each other.

Motors (one per finger, on its cable)
    A geared DC motor with a saturating proportional driver on the potentiometer:
    V/V_max = clip(e / e_sat, −1, 1), e = set-point − L. Its cable tension is the motor's
    torque–speed line T = T_s V/V_max − (T_s / v_0) L'. In MuJoCo this is exactly a
    ``position`` actuator on the tendon (kp = T_s / e_sat, force clamped to ±T_s) plus the
    back-EMF as tendon damping b = T_s / v_0. The saturation band e_sat is 10 % of the
    travel (2.5 mm of cable), so a held grasp's force grows with the squeeze of its
    set-point past contact (a compliant servo, about 380 N/m at a finger's contact).
    v_0 makes the free finger fold fully in ``fold_time_s`` = 3 s (seed: "precisely
    taking three seconds to fold fingers fully"): the motor moves at a constant rate
    while the finger is free and slows along its torque–speed line when the object
    pushes back. The rotor's reflected inertia is m = τ_m b (mechanical time constant
    τ_m = 10 ms, typical of 10–16 mm gear motors), added to each joint as armature
    2 m r² (the kinetic energy ½ m L'² of the coupled finger). T_s = 30 N (a 0.15 N m
    gear motor on a 5 mm output pulley) gives ≈ 5 N at the finger tip, a light
    anthropomorphic hand's force. The potentiometer reads the cable travel L (8 bits).

Contacts
    Elliptic friction cones, constant impedance d = ``contact_impedance`` and the object's
    stiffness and damping mapped to MuJoCo's direct solref form per contact pair (see
    ``grasp_objects``). Friction is made 1000 times stiffer than the normal direction
    (``impratio``): MuJoCo's soft friction otherwise lets a held object creep down at
    mm/s inside its friction cone; with it the creep is below 0.2 mm in the 1.43 s hold.
    The noslip post-solver would remove the creep too, but it changes the normal forces
    by up to 36 % at loaded frictional contacts, breaking the N/m mapping; it is off.
    Friction coefficient 0.8 (rubber pads on rubber-like objects), condim 3.

Time
    Physics steps of 1/350 s (implicit-fast integrator): 50 steps per 1/7 s sample, read
    every ``50 / reads_per_sample`` steps and averaged into one sample (``tactile``).
    1/700 s gives the same features and outcomes (checked while choosing) at half speed.
    MuJoCo is deterministic, so a seed fixes a run: the seeded generator draws the
    object's placement offset and the sensor noise.

Protocols
    ``curl``: section 2.1 exactly: one finger (finger2 by default) curls around the held
    object at constant motor speed for 3 s (21 samples), holds 2 s (14), straightens over
    3 s (21). ``grasp``: all four motors go to the set-points of one of the 8 actions
    (``GraspHand.actions``: the cable travel at first contact plus ``SQUEEZE_M[j]``) for
    3 s with the object held, then the fixture releases it and the hand holds for
    ``hold_samples`` (10 samples, 1.43 s); the ground-truth slip ("visual feedback") is
    the object's fall relative to the palm (> 5 mm for a slipped trial, > 1 mm within a
    2-sample window for a slipping window).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import sys
from pathlib import Path

from neuromanip.config import check_range, knob
from neuromanip.errors import UserError
from neuromanip.sim.grasp.objects import ObjectSpec, direct_solref
from neuromanip.sim.grasp.tactile import (
    FINGER_NAMES,
    N_FINGERS,
    N_SENSORS,
    PALM_NAMES,
    SAMPLE_PERIOD_S,
    SENSOR_NAMES,
    SENSORS_PER_FINGER,
    TactileConfig,
    finger_readings,
    force_counts,
    potentiometer_counts,
)

if (
    sys.platform.startswith("linux")
    and not os.environ.get("DISPLAY")
    and not os.environ.get("WAYLAND_DISPLAY")
):  # headless: EGL, as in mujoco_arm (must precede the first mujoco import)
    os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

ASSET_PATH = Path(__file__).parent.parent / "assets" / "grasp_hand.xml"
CURL_SAMPLES = 21
"""3 s of curling at 7 Hz."""
HOLD_SAMPLES = 14
"""2 s of holding."""
STRAIGHTEN_SAMPLES = 21
"""3 s of straightening."""
N_ACTIONS = 8
"""Candidate grasp actions (seed: "eight cases of grasping potential positions")."""

PHALANX_NAMES: tuple[str, ...] = tuple(
    f"{finger}_{part}" for finger in FINGER_NAMES for part in ("prox", "dist")
)
MOTOR_NAMES: tuple[str, ...] = tuple(f"{finger}_motor" for finger in FINGER_NAMES)
REQUIRED_NAMES: dict[str, tuple[str, ...]] = {
    "body": ("palm", "object", "fixture", *PHALANX_NAMES),
    "geom": ("palm", "object", *PHALANX_NAMES),
    "actuator": MOTOR_NAMES,
    "tendon": tuple(f"{finger}_cable" for finger in FINGER_NAMES),
    "sensor": SENSOR_NAMES,
    "equality": ("fixture",),
}
"""Elements an MJCF override must name (the simulator finds them by name)."""


@dataclasses.dataclass(frozen=True)
class GraspHandConfig:
    """Physical constants of the hand, its motors, the shared object geometry and timing."""

    timestep_s: float = knob(1.0 / 350.0, "physics step (s): 50 steps per 1/7 s sample")
    gravity_m_s2: float = knob(9.81, "gravitational acceleration along -z (m/s^2)")
    palm_half_width_m: float = knob(0.05, "half width of the palm plate along x (m)")
    palm_half_height_m: float = knob(0.05, "half height of the palm plate along z (m)")
    palm_thickness_m: float = knob(0.012, "palm plate thickness (m)")
    finger_radius_m: float = knob(0.009, "phalanx radius (m): an 18 mm thick finger")
    proximal_length_m: float = knob(0.045, "proximal phalanx length (m), adult-hand scale")
    distal_length_m: float = knob(0.035, "distal phalanx length (m)")
    phalanx_mass_kg: float = knob(0.012, "mass of one phalanx (kg): plastic shell and sensors")
    finger_base_x_m: float = knob(0.04, "|x| of the finger and thumb bases (m)")
    finger_spacing_m: float = knob(0.025, "vertical distance between adjacent fingers (m)")
    rest_flexion_rad: float = knob(0.5236, "pre-flexion of the open finger (rad), 30 degrees")
    joint_range_rad: float = knob(math.pi / 2, "range of each finger joint (rad)")
    pulley_radius_m: float = knob(0.008, "cable moment arm at each joint (m)")
    object_radius_m: float = knob(0.03, "object radius (m): all objects are this size")
    object_half_length_m: float = knob(
        0.035, "half length of the object's straight part (m): all three fingers on it"
    )
    object_mass_kg: float = knob(0.1, "object mass (kg)")
    object_palm_gap_m: float = knob(
        0.0, "gap between the held object and the palm (m): touching, no force"
    )
    stall_tension_n: float = knob(30.0, "motor stall force on the cable T_s (N)")
    fold_time_s: float = knob(3.0, "time for the free finger to fold fully (s) (seed: 3 s)")
    motor_time_constant_s: float = knob(
        0.01, "motor mechanical time constant (s): sets the reflected rotor inertia"
    )
    saturation_fraction: float = knob(
        0.1, "driver saturation band e_sat as a fraction of the cable travel"
    )
    contact_impedance: float = knob(0.9, "MuJoCo contact impedance d (solimp d0 = dwidth)")
    impratio: float = knob(
        1000.0, "friction-to-normal impedance ratio (elliptic cones): stiff, creep-free friction"
    )
    noslip_iterations: int = knob(
        0, "noslip post-solver iterations (off: it perturbs normal forces, see Contacts)"
    )
    placement_jitter_m: float = knob(
        0.001, "std of the object's placement offset along x and z per trial (m)"
    )
    hold_samples: int = knob(10, "samples the hand holds after releasing the object")
    slip_threshold_m: float = knob(
        0.005, "fall of the object relative to the palm that counts as a slipped trial (m)"
    )
    window_slip_threshold_m: float = knob(
        0.001, "fall within one 2-sample window that labels the window as slipping (m)"
    )

    def __post_init__(self) -> None:
        owner = "GraspHandConfig"
        check_range(owner, "timestep_s", self.timestep_s, 1e-5, 0.01)
        steps = SAMPLE_PERIOD_S / self.timestep_s
        if abs(steps - round(steps)) > 1e-6:
            raise UserError(
                f"{owner}: timestep_s={self.timestep_s!r} must divide the 1/7 s sample "
                "period into a whole number of steps (e.g. 1/700 or 1/1400)"
            )
        check_range(owner, "gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)
        for name in (
            "palm_half_width_m",
            "palm_half_height_m",
            "palm_thickness_m",
            "finger_radius_m",
            "proximal_length_m",
            "distal_length_m",
            "finger_base_x_m",
            "finger_spacing_m",
            "pulley_radius_m",
            "object_radius_m",
        ):
            check_range(owner, name, getattr(self, name), 1e-4, 1.0)
        check_range(owner, "object_half_length_m", self.object_half_length_m, 0.0, 1.0)
        check_range(owner, "object_palm_gap_m", self.object_palm_gap_m, 0.0, 0.1)
        check_range(owner, "phalanx_mass_kg", self.phalanx_mass_kg, 1e-4, 10.0)
        check_range(owner, "object_mass_kg", self.object_mass_kg, 1e-4, 10.0)
        check_range(owner, "rest_flexion_rad", self.rest_flexion_rad, 0.0, math.pi / 2)
        check_range(owner, "joint_range_rad", self.joint_range_rad, 0.1, math.pi)
        check_range(owner, "stall_tension_n", self.stall_tension_n, 1e-3, 1e4)
        check_range(owner, "fold_time_s", self.fold_time_s, 0.1, 60.0)
        check_range(owner, "motor_time_constant_s", self.motor_time_constant_s, 1e-4, 1.0)
        check_range(owner, "saturation_fraction", self.saturation_fraction, 1e-4, 0.5)
        check_range(owner, "contact_impedance", self.contact_impedance, 0.01, 0.99)
        check_range(owner, "impratio", self.impratio, 1.0, 1000.0)
        check_range(owner, "noslip_iterations", self.noslip_iterations, 0, 1000)
        check_range(owner, "placement_jitter_m", self.placement_jitter_m, 0.0, 0.01)
        check_range(owner, "hold_samples", self.hold_samples, 3, 200)
        check_range(owner, "slip_threshold_m", self.slip_threshold_m, 1e-4, 0.1)
        check_range(owner, "window_slip_threshold_m", self.window_slip_threshold_m, 1e-4, 0.1)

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


# --- MJCF ------------------------------------------------------------------------------


def _f(value: float) -> str:
    return repr(float(value))


def _finger_xml(
    cfg: GraspHandConfig, finger: str, pos: tuple[float, float, float], yaw: float, axis: str
) -> str:
    """One finger: proximal and distal bodies, hinges, capsules and 8 taxel sites."""
    rf = cfg.finger_radius_m
    parts = []
    lengths = (cfg.proximal_length_m, cfg.distal_length_m)
    for i, (part, length) in enumerate(zip(("prox", "dist"), lengths, strict=True)):
        span = length + 2 * rf
        sites = "\n".join(
            f'{"  " * (i + 4)}  <site name="{finger}_{part}{k + 1}" '
            f'pos="{_f(-rf + (k + 0.5) * span / 4)} 0 0" '
            f'size="{_f(span / 8)} {_f(1.5 * rf)} {_f(1.5 * rf)}"/>'
            for k in range(4)
        )
        pad = "  " * (i + 4)
        body_pos = f"{_f(pos[0])} {_f(pos[1])} {_f(pos[2])}" if i == 0 else f"{_f(lengths[0])} 0 0"
        euler = f' euler="0 0 {_f(yaw)}"' if i == 0 else ""
        parts.append(
            f'{pad}<body name="{finger}_{part}" pos="{body_pos}"{euler}>\n'
            f'{pad}  <joint name="{finger}_j{i + 1}" axis="{axis}" '
            f'range="0 {_f(cfg.joint_range_rad)}"/>\n'
            f'{pad}  <geom name="{finger}_{part}" fromto="0 0 0 {_f(length)} 0 0" '
            f'mass="{_f(cfg.phalanx_mass_kg)}"/>\n'
            f"{sites}"
        )
    return "\n".join(parts) + "\n" + "  " * 5 + "</body>\n" + "  " * 4 + "</body>"


def hand_mjcf(cfg: GraspHandConfig | None = None) -> str:
    """The MJCF (XML) of the hand, the object and its fixture for ``cfg``.

    ``assets/grasp_hand.xml`` is this function's output for the default config.
    Contact parameters of the object pairs are placeholders: ``GraspHand.set_object``
    writes each object's solref into the compiled model.
    """
    cfg = cfg or GraspHandConfig()
    rf = cfg.finger_radius_m
    m_ref = cfg.reflected_mass_kg
    armature = 2.0 * m_ref * cfg.pulley_radius_m**2
    xb = cfg.finger_base_x_m
    s = cfg.finger_spacing_m
    yaw = cfg.rest_flexion_rad
    fingers = [
        _finger_xml(cfg, "finger1", (xb, 0.0, s), yaw, "0 0 1"),
        _finger_xml(cfg, "finger2", (xb, 0.0, 0.0), yaw, "0 0 1"),
        _finger_xml(cfg, "finger3", (xb, 0.0, -s), yaw, "0 0 1"),
        _finger_xml(cfg, "thumb", (-xb, 0.0, 0.0), math.pi - yaw, "0 0 -1"),
    ]
    hw, hh, th = cfg.palm_half_width_m, cfg.palm_half_height_m, cfg.palm_thickness_m
    palm_sites = []
    for k, (sx, sz) in enumerate(((1, 1), (-1, 1), (1, -1), (-1, -1))):
        palm_sites.append(
            f'      <site name="{PALM_NAMES[k]}" pos="{_f(sx * hw / 2)} {_f(-th / 2)} '
            f'{_f(sz * hh / 2)}" size="{_f(hw / 2)} {_f(th)} {_f(hh / 2)}"/>'
        )
    yo = cfg.object_palm_gap_m + cfg.object_radius_m
    ho = cfg.object_half_length_m
    travel = cfg.cable_travel_m
    r = cfg.pulley_radius_m
    tendons = "\n".join(
        f'    <fixed name="{f}_cable" damping="{_f(cfg.back_emf_damping_n_s_per_m)}">\n'
        f'      <joint joint="{f}_j1" coef="{_f(r)}"/>\n'
        f'      <joint joint="{f}_j2" coef="{_f(r)}"/>\n'
        "    </fixed>"
        for f in FINGER_NAMES
    )
    couplings = "\n".join(
        f'    <joint name="{f}_coupling" joint1="{f}_j2" joint2="{f}_j1" polycoef="0 1 0 0 0"/>'
        for f in FINGER_NAMES
    )
    actuators = "\n".join(
        f'    <position name="{f}_motor" tendon="{f}_cable" kp="{_f(cfg.servo_kp_n_per_m)}" '
        f'forcerange="{_f(-cfg.stall_tension_n)} {_f(cfg.stall_tension_n)}"/>'
        for f in FINGER_NAMES
    )
    pairs = "\n".join(
        f'    <pair name="object_{g}" geom1="object" geom2="{g}"/>'
        for g in (*PHALANX_NAMES, "palm")
    )
    sensors = "\n".join(f'    <touch name="{n}" site="{n}"/>' for n in SENSOR_NAMES)
    pots = "\n".join(f'    <tendonpos name="{f}_pot" tendon="{f}_cable"/>' for f in FINGER_NAMES)
    return f"""<mujoco model="grasp_hand">
  <!-- Matsuoka 1995 four-finger tendon hand; generated by neuromanip.sim.grasp.hand.hand_mjcf.
       Units: m, kg, s, rad. Travel of each cable: {_f(travel)} m. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(cfg.timestep_s)}" gravity="0 0 {_f(-cfg.gravity_m_s2)}"
          integrator="implicitfast" cone="elliptic" impratio="{_f(cfg.impratio)}"
          noslip_iterations="{cfg.noslip_iterations}"/>
  <default>
    <joint type="hinge" limited="true" armature="{_f(armature)}" damping="0"/>
    <geom type="capsule" size="{_f(rf)}" contype="0" conaffinity="0" rgba="0.8 0.7 0.6 1"/>
    <site type="box" group="3" rgba="0.2 0.6 0.9 0.3"/>
    <position ctrllimited="false" forcelimited="true"/>
    <equality solref="{_f(max(0.005, 2 * cfg.timestep_s))} 1" solimp="0.99 0.99 0.001"/>
  </default>
  <worldbody>
    <light name="key" pos="0 0.5 0.5" dir="0 -1 -1" directional="true"/>
    <camera name="front" pos="0 0.35 0.05" xyaxes="-1 0 0 0 -0.15 1"/>
    <body name="palm">
      <geom name="palm" type="box" pos="0 {_f(-th / 2)} 0" size="{_f(hw)} {_f(th / 2)} {_f(hh)}"
            rgba="0.5 0.5 0.55 1"/>
{chr(10).join(palm_sites)}
{chr(10).join(fingers)}
    </body>
    <body name="fixture" mocap="true" pos="0 {_f(yo)} 0"/>
    <body name="object" pos="0 {_f(yo)} 0">
      <freejoint name="object_free"/>
      <geom name="object" fromto="0 0 {_f(-ho)} 0 0 {_f(ho)}" size="{_f(cfg.object_radius_m)}"
            mass="{_f(cfg.object_mass_kg)}" rgba="0.9 0.4 0.3 1"/>
    </body>
  </worldbody>
  <equality>
    <weld name="fixture" body1="object" body2="fixture"/>
{couplings}
  </equality>
  <tendon>
{tendons}
  </tendon>
  <actuator>
{actuators}
  </actuator>
  <contact>
{pairs}
  </contact>
  <sensor>
{sensors}
{pots}
  </sensor>
</mujoco>
"""


def load_model(cfg: GraspHandConfig, mjcf_path: str | os.PathLike[str] | None) -> mujoco.MjModel:
    """Compile the generated MJCF, or a user's MJCF override, with clear errors."""
    if mjcf_path is None:
        xml = hand_mjcf(cfg)
        source = "generated MJCF"
    else:
        path = Path(mjcf_path)
        if not path.is_file():
            raise UserError(f"mjcf: {str(path)!r} does not exist or is not a file")
        xml = path.read_text(encoding="utf-8", errors="replace")
        source = f"mjcf {str(path)!r}"
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        message = " ".join(str(exc).split())
        raise UserError(f"{source} is not valid MJCF: {message}") from None
    missing = []
    for kind, names in REQUIRED_NAMES.items():
        obj = getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}")
        missing += [f"{kind} {n!r}" for n in names if mujoco.mj_name2id(model, obj, n) < 0]
    if missing:
        shown = ", ".join(missing[:6]) + (" …" if len(missing) > 6 else "")
        raise UserError(
            f"{source} lacks {len(missing)} required element(s): {shown}; an override must "
            "keep the names of assets/grasp_hand.xml"
        )
    return model


# --- records ---------------------------------------------------------------------------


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


@dataclasses.dataclass(frozen=True)
class GraspAction:
    """A grasp action: the four motors' set-points as fractions of their cable travel."""

    index: int
    squeeze_m: float
    setpoints: tuple[float, float, float, float]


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


# --- the simulator ---------------------------------------------------------------------


class GraspHand:
    """The hand, one object and its fixture in MuJoCo; runs curling and grasp protocols."""

    def __init__(
        self,
        config: GraspHandConfig | None = None,
        tactile: TactileConfig | None = None,
        *,
        mjcf_path: str | os.PathLike[str] | None = None,
    ) -> None:
        self.config = config or GraspHandConfig()
        self.tactile = tactile or TactileConfig()
        steps = self.config.steps_per_sample
        if steps % self.tactile.reads_per_sample:
            raise UserError(
                f"TactileConfig: reads_per_sample={self.tactile.reads_per_sample} must divide "
                f"the {steps} physics steps of one sample"
            )
        self.model = load_model(self.config, mjcf_path)
        self.data = mujoco.MjData(self.model)
        m = self.model
        name = functools.partial(mujoco.mj_name2id, m)
        self._object_body = name(mujoco.mjtObj.mjOBJ_BODY, "object")
        self._object_geom = name(mujoco.mjtObj.mjOBJ_GEOM, "object")
        self._fixture = m.body_mocapid[name(mujoco.mjtObj.mjOBJ_BODY, "fixture")]
        self._weld = name(mujoco.mjtObj.mjOBJ_EQUALITY, "fixture")
        self._motors = np.array([name(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in MOTOR_NAMES])
        self._tendons = np.array(
            [name(mujoco.mjtObj.mjOBJ_TENDON, f"{f}_cable") for f in FINGER_NAMES]
        )
        sensor_ids = [name(mujoco.mjtObj.mjOBJ_SENSOR, n) for n in SENSOR_NAMES]
        self._touch_adr = np.array([m.sensor_adr[i] for i in sensor_ids])
        finger_geoms = [name(mujoco.mjtObj.mjOBJ_GEOM, g) for g in PHALANX_NAMES]
        self._finger_geoms = np.array(finger_geoms)
        self._pairs = {
            g: name(mujoco.mjtObj.mjOBJ_PAIR, f"object_{g}") for g in (*PHALANX_NAMES, "palm")
        }
        self._qpos_adr = m.jnt_qposadr[m.body_jntadr[self._object_body]]
        self.home_m = np.array(m.body_pos[self._object_body], dtype=np.float64)
        self._travel_m = float(self.config.cable_travel_m)
        self.object: ObjectSpec | None = None
        self._contact_travel: FloatArray | None = None

    # --- objects ---------------------------------------------------------------------
    def set_object(self, spec: ObjectSpec) -> None:
        """Give the object ``spec``'s compliance and friction (per contact pair)."""
        if not isinstance(spec, ObjectSpec):
            raise UserError(f"object: {spec!r} is not an ObjectSpec")
        m = self.model
        d = self.config.contact_impedance
        mass = float(m.body_mass[self._object_body])
        damping = spec.damping_n_s_per_m(mass)
        w_object = float(m.body_invweight0[self._object_body, 0])
        for geom, pair in self._pairs.items():
            body = m.geom_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, geom)]
            inv_weight = w_object + float(m.body_invweight0[body, 0])
            m.pair_solref[pair] = direct_solref(
                spec.stiffness_n_per_m, damping, inv_weight=inv_weight, impedance=d
            )
            m.pair_solimp[pair] = (d, d, 0.001, 0.5, 2.0)
            m.pair_friction[pair] = (spec.friction, spec.friction, 0.005, 0.0001, 0.0001)
            m.pair_margin[pair] = 0.0
            m.pair_gap[pair] = 0.0
        self.object = spec

    def _require_object(self) -> ObjectSpec:
        if self.object is None:
            raise UserError("GraspHand: call set_object(spec) before running a protocol")
        return self.object

    # --- state -----------------------------------------------------------------------
    def reset(self, offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Fingers open and at rest; the object held by its fixture at home + ``offset_m``."""
        mujoco.mj_resetData(self.model, self.data)
        pos = self.home_m + np.asarray(offset_m, dtype=np.float64)
        self.data.qpos[self._qpos_adr : self._qpos_adr + 3] = pos
        self.data.mocap_pos[self._fixture] = pos
        self.data.eq_active[self._weld] = 1
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def draw_offset(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """A placement offset (m) along x and z with std ``placement_jitter_m``."""
        jitter = self.config.placement_jitter_m
        dx, dz = rng.normal(0.0, jitter, size=2) if jitter > 0 else (0.0, 0.0)
        return (float(dx), 0.0, float(dz))

    def travel(self) -> FloatArray:
        """Cable travel of the four motors as fractions of the full travel."""
        return np.array(self.data.ten_length[self._tendons]) / self._travel_m

    def _compression_m(self) -> float:
        """Deepest compression (penetration) of the object by any contact now (m)."""
        d = self.data
        n = d.ncon
        if n == 0:
            return 0.0
        contact = d.contact
        mine = (contact.geom1[:n] == self._object_geom) | (contact.geom2[:n] == self._object_geom)
        if not mine.any():
            return 0.0
        return float(max(0.0, -np.min(contact.dist[:n][mine])))

    def run(
        self,
        phases: list[tuple[int, FloatArray, bool]],
    ) -> RawTrace:
        """Run phases of (samples, motor set-points as travel fractions (4,), fixture on).

        Returns the 7 Hz trace; ``release_sample`` is the first sample of the first phase
        with the fixture off.
        """
        cfg = self.config
        reads = self.tactile.reads_per_sample
        chunk = cfg.steps_per_sample // reads
        total = sum(p[0] for p in phases)
        touch = np.zeros((total + 1, N_SENSORS))
        travel = np.zeros((total + 1, N_FINGERS))
        obj = np.zeros((total + 1, 3))
        compression = np.zeros(total + 1)
        grip = np.zeros(total + 1)
        d = self.data
        n_finger = N_FINGERS * SENSORS_PER_FINGER
        travel[0] = self.travel()
        obj[0] = d.xpos[self._object_body]
        touch[0] = d.sensordata[self._touch_adr]
        compression[0] = self._compression_m()
        grip[0] = touch[0, :n_finger].sum()
        k = 0
        release: int | None = None
        for samples, setpoints, fixture in phases:
            d.ctrl[self._motors] = np.asarray(setpoints, dtype=np.float64) * self._travel_m
            if not fixture and release is None:
                release = k
            d.eq_active[self._weld] = 1 if fixture else 0
            for _ in range(samples):
                k += 1
                acc = np.zeros(N_SENSORS)
                for _ in range(reads):
                    mujoco.mj_step(self.model, d, nstep=chunk)
                    now = d.sensordata[self._touch_adr]
                    acc += now
                    compression[k] = max(compression[k], self._compression_m())
                    grip[k] = max(grip[k], float(now[:n_finger].sum()))
                touch[k] = acc / reads
                travel[k] = self.travel()
                obj[k] = d.xpos[self._object_body]
        return RawTrace(touch, travel, obj, compression, grip, release)

    # --- protocols -------------------------------------------------------------------
    def curl(
        self,
        spec: ObjectSpec,
        *,
        finger: int = 1,
        offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> RawTrace:
        """Section 2.1's curling experiment: curl 3 s, hold 2 s, straighten 3 s.

        ``finger`` indexes ``FINGER_NAMES`` (default 1, the middle finger). The motor is
        driven saturated (constant no-load speed) towards a set-point past full flexion;
        the joint limit ends the free fold at 3 s. To straighten, the set-point goes past
        the open end. The other motors stay open.
        """
        if not 0 <= finger < N_FINGERS:
            raise UserError(f"curl: finger={finger!r} must be 0–{N_FINGERS - 1}")
        self.set_object(spec)
        self.reset(offset_m)
        band = 2 * self.config.saturation_fraction
        close = np.zeros(N_FINGERS)
        close[finger] = 1.0 + band
        opened = np.zeros(N_FINGERS)
        opened[finger] = -band
        return self.run(
            [
                (CURL_SAMPLES, close, True),
                (HOLD_SAMPLES, close, True),
                (STRAIGHTEN_SAMPLES, opened, True),
            ]
        )

    def contact_travel(self) -> FloatArray:
        """Cable travel (fraction) at which each finger first touches a stiff object.

        Found once per hand by closing all fingers on a stiff reference object (K = 1e5
        N/m) and interpolating the travel at the first nonzero touch.
        """
        if self._contact_travel is not None:
            return self._contact_travel
        previous = self.object
        self.set_object(ObjectSpec(name="reference", stiffness_n_per_m=1e5))
        self.reset()
        d = self.data
        d.ctrl[self._motors] = (1.0 + 2 * self.config.saturation_fraction) * self._travel_m
        found = np.full(N_FINGERS, np.nan)
        last = self.travel()
        for _ in range(round(2 * self.config.fold_time_s / self.model.opt.timestep)):
            mujoco.mj_step(self.model, d)
            forces = d.sensordata[self._touch_adr][: N_FINGERS * SENSORS_PER_FINGER]
            touched = forces.reshape(N_FINGERS, SENSORS_PER_FINGER).sum(axis=1) > 0
            now = self.travel()
            new = touched & np.isnan(found)
            found[new] = 0.5 * (now[new] + last[new])
            last = now
            if not np.isnan(found).any():
                break
        if np.isnan(found).any():
            raise UserError("GraspHand: a finger never touches the object; check the geometry")
        self._contact_travel = found
        if previous is not None:
            self.set_object(previous)
        return found

    def actions(self) -> tuple[GraspAction, ...]:
        """The 8 grasp actions: set-points = contact travel + ``SQUEEZE_M[j]`` per motor."""
        contact = self.contact_travel()
        out = []
        for j, squeeze in enumerate(SQUEEZE_M):
            points = np.minimum(contact + squeeze / self._travel_m, 1.0)
            out.append(GraspAction(j, squeeze, tuple(float(p) for p in points)))  # type: ignore[arg-type]
        return tuple(out)

    def grasp(
        self,
        spec: ObjectSpec,
        action: int,
        *,
        offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> RawTrace:
        """A grasp trial: close on the held object with ``action`` for 3 s, release, hold."""
        check_action(action)
        points = np.array(self.actions()[action].setpoints)
        self.set_object(spec)
        self.reset(offset_m)
        return self.run([(CURL_SAMPLES, points, True), (self.config.hold_samples, points, False)])


def check_action(action: object) -> int:
    """The action index as an int; ``UserError`` unless it is 0–7."""
    if isinstance(action, bool) or not isinstance(action, int | np.integer):
        raise UserError(f"grasp action {action!r} must be an integer 0–{N_ACTIONS - 1}")
    if not 0 <= int(action) < N_ACTIONS:
        raise UserError(
            f"grasp action {int(action)} is out of range; allowed are 0–{N_ACTIONS - 1}"
        )
    return int(action)


# --- signal processing of the readings (no learning) -----------------------------------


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
