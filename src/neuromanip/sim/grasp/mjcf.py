"""The MuJoCo model (MJCF) of the tendon-driven four-finger hand of Matsuoka 1995, its
object and the object's fixture; ``load_model`` compiles it or a user's override.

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
    ``neuromanip.sim.grasp.objects``). Friction is made 1000 times stiffer than the normal
    direction (``impratio``): MuJoCo's soft friction otherwise lets a held object creep
    down at mm/s inside its friction cone; with it the creep is below 0.2 mm in the 1.43 s
    hold.
    The noslip post-solver would remove the creep too, but it changes the normal forces
    by up to 36 % at loaded frictional contacts, breaking the N/m mapping; it is off.
    Friction coefficient 0.8 (rubber pads on rubber-like objects), condim 3.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from neuromanip.errors import UserError
from neuromanip.sim import gl as _gl  # noqa: F401  (chooses EGL on headless Linux first)
from neuromanip.sim.grasp.config import GraspHandConfig
from neuromanip.sim.grasp.tactile import FINGER_NAMES, PALM_NAMES, SENSOR_NAMES

import mujoco  # isort: skip  (after the EGL choice above)

ASSET_PATH = Path(__file__).parent.parent / "assets" / "grasp_hand.xml"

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
  <!-- Matsuoka 1995 four-finger tendon hand; generated by neuromanip.sim.grasp.mjcf.hand_mjcf.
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
