"""The SMA hand as a MuJoCo scene for the camera (seed 002, sections 2, 7 and 8).

The scene is built from the hand's kinematic model (``sma_hand``: 20 joints, digit by
digit ``abd``, ``mcp``, ``pip``, ``dip``) and the geometry below; it is only ever posed
kinematically (``qpos`` set, ``mj_kinematics``), never stepped: the SMA physics lives in
``sma_hand``.

Frames and kinematics (the same in ``forward_kinematics`` and in the MJCF)
    World = hand frame, metres: the wrist at the origin, the palm a box in the x–z plane,
    the fingers pointing +z at rest, the palm facing −y, the index at −x and the little
    finger at +x (the thumb on the index side). Each digit has a base frame (position
    ``p_d``, rotation ``R_d``; identity for the four fingers) whose local z is the straight
    digit, local x the flexion axis and local y the sideways (abduction) axis. Its chain is

        R_d R_y(abd) [R_x(mcp) · L1] [R_x(pip) · L2] [R_x(dip) · L3]

    so a positive flexion turns the digit from +z towards −y (the palm side), and a
    positive ``abd`` turns it towards +x (the little finger's side). Section 8's model has
    the same structure: the first joint has two degrees of freedom, the others one, links
    of length a = L and no offsets (d = 0). The markers are at the joint centres (MCP,
    PIP, DIP) and at the fingertip (the end of L3), which must be seen too: without it the
    distal knuckle's angle is not visible.

Appearance (seed section 7)
    The hand is painted green (or left ``copper``: the reason the seed repainted it, since
    copper has "a quite high red colour content"), its joints painted red (matte spheres a
    little larger than the links, so a red band shows at every joint from every side). The
    scene is either the laboratory (a table, a back wall and grey equipment, optionally
    red objects: "a lot of red objects in the laboratory") or a green box around the hand,
    open towards the camera. Colours are MuJoCo's raw rgba (MuJoCo does no gamma); copper
    is its measured normal-incidence reflectance (linear RGB 0.955, 0.638, 0.538; N.
    Hoffman, "Physics and Math of Shading", SIGGRAPH 2015 course).

Camera
    One fixed camera, ``hand_cam``, aimed at ``camera_target_m`` from ``azimuth_deg``,
    ``elevation_deg`` and ``distance_m``, with a vertical field of view ``fovy_deg``.
    Nothing downstream uses these numbers: the vision code reads the camera's intrinsics
    and extrinsics back from the compiled model (``cam_fovy``, ``cam_xpos``,
    ``cam_xmat``). The default view looks at the palm side from 40° towards the little
    finger, level with the fingers, rolled 90° so that the fingers lie along the
    picture's long side (the fingers' reach then fills 160 × 120 at ~0.9 px/mm). The
    flexion planes are seen at ~40° from face-on: a plane seen edge-on would move its
    markers along the line of sight only, a face-on view stacks the four fingers on each
    other. Of the views searched (azimuth, elevation in 15° steps) this one hides the
    fewest markers of randomly posed fingers; with four independently flexed fingers in
    one view about half of the markers still touch or hide behind another finger.
    Lighting is a headlight (a lamp at the camera) plus ambient light, no shadows: the red
    spheres are then shaded symmetrically about their centre, which keeps the centroids of
    the red blobs on the projected joint centres.

Rendering cost
    MuJoCo's default sphere and capsule meshes (28 slices, 16 stacks) make software GL
    (llvmpipe) five times slower at this size; 12 × 8 is used (``sphere_slices``,
    ``sphere_stacks``). MSAA 4 (``multisample``) smooths the blob edges.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.config import check_choice, check_range, knob
from neuromanip.errors import UserError
from neuromanip.sim import mujoco_arm as _gl  # noqa: F401  (chooses EGL on headless Linux first)
from neuromanip.sim.sma.hand import DIGITS, JOINT_NAMES, HandConfig

import mujoco  # isort: skip  (after the EGL choice above)

FloatArray = NDArray[np.float64]

#: The digits the camera measures: the four long fingers (the thumb is passive).
FINGERS: tuple[str, ...] = ("index", "middle", "ring", "little")
#: Marker names of one digit, proximal to distal: MCP, PIP and DIP joints, the fingertip.
MARKER_SLOTS: tuple[str, ...] = ("mcp", "pip", "dip", "tip")
#: Every marker of the hand, digit by digit, e.g. ``"index.pip"``.
MARKER_NAMES: tuple[str, ...] = tuple(f"{d}.{m}" for d in DIGITS for m in MARKER_SLOTS)
HAND_COLOURS: tuple[str, ...] = ("green", "copper")

GREEN_PAINT = (0.16, 0.52, 0.18)
COPPER = (0.955, 0.638, 0.538)
RED_PAINT = (0.85, 0.07, 0.06)


def rot_x(angle: ArrayLike) -> FloatArray:
    """Rotation matrices about x, shape (..., 3, 3)."""
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape((*a.shape, 3, 3))


def rot_y(angle: ArrayLike) -> FloatArray:
    """Rotation matrices about y, shape (..., 3, 3)."""
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape((*a.shape, 3, 3))


def rot_z(angle: ArrayLike) -> FloatArray:
    """Rotation matrices about z, shape (..., 3, 3)."""
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape((*a.shape, 3, 3))


@dataclasses.dataclass(frozen=True)
class HandGeometry:
    """Sizes of the SMA hand (m): a human-sized hand, the 90 mm index of ``HandConfig``."""

    palm_half_m: tuple[float, float, float] = knob(
        (0.040, 0.011, 0.050), "palm box half-sizes x, y, z (m): 80 x 22 x 100 mm"
    )
    finger_base_x_m: tuple[float, float, float, float] = knob(
        (-0.027, -0.009, 0.009, 0.027),
        "x of the index, middle, ring, little MCP joints (m); they sit at the palm's top",
    )
    finger_links_m: tuple[tuple[float, float, float], ...] = knob(
        ((0.045, 0.025, 0.020), (0.050, 0.028, 0.021), (0.046, 0.026, 0.020),
         (0.036, 0.020, 0.018)),
        "proximal, middle, distal link lengths (m) of index, middle, ring, little",
    )  # fmt: skip
    thumb_base_m: tuple[float, float, float] = knob(
        (-0.036, -0.004, 0.030), "thumb CMC joint position (m), on the palm's index side"
    )
    thumb_base_rpy_rad: tuple[float, float, float] = knob(
        (0.0, -0.75, -1.2),
        "thumb base rotation R_z(c) R_y(b) R_x(a) of (a, b, c) (rad): tilted out of the "
        "palm, its flexion plane turned towards the fingers",
    )
    thumb_links_m: tuple[float, float, float] = knob(
        (0.040, 0.032, 0.026), "thumb metacarpal, proximal, distal lengths (m)"
    )
    link_radius_m: float = knob(
        0.0015, "radius of every phalanx rod (m): thin rods hide little of the joint markers"
    )
    marker_radius_m: float = knob(
        0.004,
        "radius of the red joint spheres (m), well over the rods': a red ball at every joint; "
        "small, so that fewer of them touch in the picture",
    )

    def __post_init__(self) -> None:
        owner = "HandGeometry"
        if len(self.finger_links_m) != 4 or any(len(t) != 3 for t in self.finger_links_m):
            raise UserError(f"{owner}: finger_links_m must hold 4 triples of lengths")
        for links in (*self.finger_links_m, self.thumb_links_m):
            for length in links:
                check_range(owner, "link length (m)", length, 1e-3, 0.5)
        for half in self.palm_half_m:
            check_range(owner, "palm_half_m", half, 1e-3, 0.5)
        check_range(owner, "link_radius_m", self.link_radius_m, 1e-4, 0.05)
        check_range(owner, "marker_radius_m", self.marker_radius_m, self.link_radius_m, 0.05)

    def links_m(self) -> FloatArray:
        """Link lengths (m) of every digit, (5, 3), in ``DIGITS`` order (thumb first)."""
        return np.array([self.thumb_links_m, *self.finger_links_m], dtype=np.float64)

    def base_positions_m(self) -> FloatArray:
        """Base (first joint) position of every digit (m), (5, 3)."""
        top = 2.0 * self.palm_half_m[2]
        fingers = [(x, 0.0, top) for x in self.finger_base_x_m]
        return np.array([self.thumb_base_m, *fingers], dtype=np.float64)

    def base_rotations(self) -> FloatArray:
        """Base rotation of every digit, (5, 3, 3): the thumb's, then identities."""
        a, b, c = self.thumb_base_rpy_rad
        thumb = rot_z(c) @ rot_y(b) @ rot_x(a)
        return np.concatenate([thumb[None], np.broadcast_to(np.eye(3), (4, 3, 3))], axis=0)


def forward_kinematics(geometry: HandGeometry, angles_rad: ArrayLike) -> FloatArray:
    """Marker centres (m, world) for 20-DOF poses ``angles_rad`` (..., 20).

    Returns (..., 5, 4, 3): digits in ``DIGITS`` order, markers MCP, PIP, DIP, tip.
    """
    q = np.asarray(angles_rad, dtype=np.float64)
    if q.shape[-1:] != (20,):
        raise UserError(f"angles_rad has shape {q.shape}; the last axis must be the 20 joints")
    q = q.reshape((*q.shape[:-1], 5, 4))
    links = geometry.links_m()  # (5, 3)
    rot = geometry.base_rotations() @ rot_y(q[..., 0])  # (..., 5, 3, 3)
    point = np.broadcast_to(geometry.base_positions_m(), rot.shape[:-1]).copy()
    out = [point]
    for k in range(3):
        rot = rot @ rot_x(q[..., k + 1])
        point = point + rot[..., :, 2] * links[:, k, None]
        out.append(point)
    return np.stack(out, axis=-2)


def passive_pose_rad(
    spread_deg: tuple[float, float, float, float] = (-16.0, -5.0, 5.0, 16.0),
    thumb_deg: tuple[float, float, float, float] = (0.0, 20.0, 15.0, 10.0),
) -> FloatArray:
    """The pose the camera scene holds the undriven joints in (rad, (20,)).

    The fingers are fanned (``abd``: index, middle, ring, little; deg) so that their
    flexion planes diverge and the fingertips stay apart in the image; the thumb rests
    slightly flexed (CMC abduction, CMC flexion, MCP, IP; deg). Flexion joints are 0.
    """
    pose = np.zeros(20)
    pose[[4, 8, 12, 16]] = np.radians(spread_deg)
    pose[0:4] = np.radians(thumb_deg)
    return pose


def flexion_planes(
    geometry: HandGeometry, abd_rad: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The plane each digit flexes in, for its sideways angle ``abd_rad`` (5,).

    Returns (origin, e1, e2), each (5, 3): the base joint's centre, the straight digit's
    direction and the flexion direction, so a joint at flexion sum φ along the chain lies
    at origin + Σ L (cos φ e1 + sin φ e2).
    """
    rot = geometry.base_rotations() @ rot_y(np.asarray(abd_rad, dtype=np.float64))
    return geometry.base_positions_m(), rot[..., :, 2].copy(), -rot[..., :, 1].copy()


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    """What the camera sees: the hand's paint, green box or laboratory, red objects, view."""

    hand_colour: str = knob("green", "hand paint: 'green' (the seed's) or bare 'copper'")
    green_box: bool = knob(True, "surround the hand by a green box open towards the camera")
    red_objects: int = knob(0, "red distractor objects in the laboratory behind the hand")
    width_px: int = knob(160, "image width (px): the seed's 160 x 120, the smallest size")
    height_px: int = knob(120, "image height (px)")
    camera_target_m: tuple[float, float, float] = knob(
        (0.0041, -0.0409, 0.1149),
        "point the camera looks at (m, world): the middle of the fingers' reach",
    )
    azimuth_deg: float = knob(
        -40.0,
        "camera direction seen from the target, about +z from +x (deg): -40 is the little "
        "finger's side, towards the palm",
    )
    elevation_deg: float = knob(-5.0, "camera elevation above the target's level (deg)")
    roll_deg: float = knob(
        90.0,
        "camera roll about its line of sight (deg); 90 lays the fingers along the image's "
        "long side",
    )
    distance_m: float = knob(0.42, "camera distance from the target (m)")
    fovy_deg: float = knob(
        18.1, "vertical field of view (deg): the fingers' reach fills the 160 x 120 frame"
    )
    headlight: float = knob(0.75, "diffuse intensity of the lamp at the camera (0-1)")
    ambient: float = knob(0.3, "ambient light (0-1)")
    multisample: int = knob(
        4, "MSAA samples of the offscreen buffer (0 = none: faster, coarser centroids)"
    )
    sphere_slices: int = knob(
        12, "slices of MuJoCo's sphere and capsule meshes (its default 28 renders 5x slower)"
    )
    sphere_stacks: int = knob(8, "stacks of MuJoCo's sphere and capsule meshes (default 16)")

    def __post_init__(self) -> None:
        owner = "SceneConfig"
        check_choice(owner, "hand_colour", self.hand_colour, HAND_COLOURS)
        check_range(owner, "red_objects", self.red_objects, 0, 64)
        check_range(owner, "width_px", self.width_px, 16, 4096)
        check_range(owner, "height_px", self.height_px, 16, 4096)
        check_range(owner, "elevation_deg", self.elevation_deg, -89.0, 89.0)
        check_range(owner, "distance_m", self.distance_m, 0.05, 10.0)
        check_range(owner, "fovy_deg", self.fovy_deg, 1.0, 150.0)
        check_range(owner, "headlight", self.headlight, 0.0, 1.0)
        check_range(owner, "ambient", self.ambient, 0.0, 1.0)
        check_choice(owner, "multisample", self.multisample, (0, 2, 4, 8))
        check_range(owner, "sphere_slices", self.sphere_slices, 6, 64)
        check_range(owner, "sphere_stacks", self.sphere_stacks, 4, 64)

    def camera_pose(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Camera position (m), right and up unit vectors (world), from the view knobs."""
        az, el = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        towards = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        pos = np.asarray(self.camera_target_m) + self.distance_m * towards
        forward = -towards
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        roll = math.radians(self.roll_deg)
        right, up = (
            math.cos(roll) * right + math.sin(roll) * up,
            -math.sin(roll) * right + math.cos(roll) * up,
        )
        return pos, right, up


def _f(value: float) -> str:
    """A float written exactly for MJCF (repr round-trips float64)."""
    return repr(float(value))


def _v(values: ArrayLike) -> str:
    return " ".join(_f(v) for v in np.asarray(values, dtype=np.float64).ravel())


def _quat(rot: FloatArray) -> str:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=np.float64).ravel())
    return _v(quat)


def _digit_xml(
    digit: int, geometry: HandGeometry, limits: FloatArray, pad: str, material: str
) -> str:
    name = DIGITS[digit]
    links = geometry.links_m()[digit]
    pos = geometry.base_positions_m()[digit]
    rot = geometry.base_rotations()[digit]
    lim = limits[4 * digit : 4 * digit + 4]
    segments = ("proximal", "middle", "distal")
    flex = ("mcp", "pip", "dip")
    lines = [f'{pad}<body name="{name}.base" pos="{_v(pos)}" quat="{_quat(rot)}">']
    lines.append(
        f'{pad}  <joint name="{name}.abd" axis="0 1 0" range="{_f(lim[0, 0])} {_f(lim[0, 1])}"/>'
    )
    depth = 1
    for k in range(3):
        inner = pad + "  " * depth
        if k > 0:
            lines.append(f'{inner}<body name="{name}.{segments[k]}" pos="0 0 {_f(links[k - 1])}">')
            depth += 1
            inner = pad + "  " * depth
        lines.append(
            f'{inner}<joint name="{name}.{flex[k]}" axis="1 0 0" '
            f'range="{_f(lim[k + 1, 0])} {_f(lim[k + 1, 1])}"/>'
        )
        lines.append(
            f'{inner}<geom name="{name}.{segments[k]}" type="capsule" '
            f'fromto="0 0 0 0 0 {_f(links[k])}" material="{material}"/>'
        )
        lines.append(f'{inner}<geom name="{name}.{flex[k]}.marker" class="marker" pos="0 0 0"/>')
        if k == 2:
            lines.append(
                f'{inner}<geom name="{name}.tip.marker" class="marker" pos="0 0 {_f(links[k])}"/>'
            )
    for d in reversed(range(depth)):
        lines.append(pad + "  " * d + "</body>")
    return "\n".join(lines)


def _box_xml(scene: SceneConfig) -> str:
    """A green box (five walls) around the hand, its open side facing the camera."""
    rot = rot_z(math.radians(scene.azimuth_deg)) @ rot_y(-math.radians(scene.elevation_deg))
    centre = np.asarray(scene.camera_target_m)
    half = 0.15  # the box's half size (m); its own x axis points at the camera
    wall = 0.004
    quat = _quat(rot)
    walls = {
        "box.back": ((-half, 0.0, 0.0), (wall, half, half)),
        "box.left": ((0.0, -half, 0.0), (half, wall, half)),
        "box.right": ((0.0, half, 0.0), (half, wall, half)),
        "box.bottom": ((0.0, 0.0, -half), (half, half, wall)),
        "box.top": ((0.0, 0.0, half), (half, half, wall)),
    }
    lines = []
    for name, (offset, size) in walls.items():
        pos = centre + rot @ np.asarray(offset)
        lines.append(
            f'    <geom name="{name}" type="box" pos="{_v(pos)}" quat="{quat}" '
            f'size="{_v(size)}" material="box_paint"/>'
        )
    return "\n".join(lines)


def _lab_xml(scene: SceneConfig) -> str:
    """The laboratory without the box: table, back wall, grey equipment, red objects."""
    yaw = math.radians(scene.azimuth_deg)
    back = np.array([-math.cos(yaw), -math.sin(yaw), 0.0])  # away from the camera
    side = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    quat = _quat(rot_z(yaw))
    things = (  # name, centre (back, side, up), half sizes, material
        ("lab.wall", (0.6, 0.0, 0.3), "0.01 1.2 0.8", "wall"),
        ("lab.rack", (0.35, -0.2, 0.1), "0.05 0.08 0.11", "equipment"),
        ("lab.scope", (0.3, 0.22, 0.05), "0.08 0.06 0.05", "equipment_dark"),
        ("lab.bench", (0.45, 0.0, 0.02), "0.08 0.5 0.03", "wood"),
    )
    lines = [
        '    <geom name="lab.table" type="plane" pos="0 0 -0.01" size="1 1 0.01" material="table"/>'
    ]
    for name, (b, s, u), size, material in things:
        pos = b * back + s * side + np.array([0.0, 0.0, u])
        lines.append(
            f'    <geom name="{name}" type="box" pos="{_v(pos)}" quat="{quat}" size="{size}" '
            f'material="{material}"/>'
        )
    for i in range(scene.red_objects):
        # Placed by ``HandScene.place_red_objects``; parked out of sight until then.
        kind = ("box", "sphere", "cylinder")[i % 3]
        lines.append(
            f'    <geom name="red.{i}" type="{kind}" pos="0 0 -5" size="0.01 0.01 0.01" '
            f'material="red_object"/>'
        )
    return "\n".join(lines)


def hand_mjcf(
    geometry: HandGeometry | None = None,
    scene: SceneConfig | None = None,
    hand: HandConfig | None = None,
) -> str:
    """The MJCF (XML) of the hand in its scene; joints named as ``JOINT_NAMES``.

    Bodies ``<digit>.base`` / ``.middle`` / ``.distal``; hinge joints in ``JOINT_NAMES``
    order (so ``qpos`` is the 20-DOF pose); capsule geoms ``<digit>.proximal`` etc.;
    marker spheres ``<marker>.marker`` for every name in ``MARKER_NAMES``; camera
    ``hand_cam``; walls ``box.*`` or laboratory ``lab.*`` and red objects ``red.<i>``.
    """
    geometry = geometry or HandGeometry()
    scene = scene or SceneConfig()
    limits = (hand or HandConfig()).limits_rad()
    material = "green_paint" if scene.hand_colour == "green" else "copper"
    cam_pos, right, up = scene.camera_pose()
    palm = np.asarray(geometry.palm_half_m)
    digits = "\n".join(_digit_xml(d, geometry, limits, "    ", material) for d in range(5))
    surroundings = _box_xml(scene) if scene.green_box else _lab_xml(scene)
    light = scene.headlight
    amb = scene.ambient
    return f"""<mujoco model="sma_hand_camera">
  <compiler angle="radian" autolimits="true"/>
  <visual>
    <global offwidth="{scene.width_px}" offheight="{scene.height_px}"/>
    <quality offsamples="{scene.multisample}" shadowsize="0" numslices="{scene.sphere_slices}"
             numstacks="{scene.sphere_stacks}"/>
    <headlight ambient="{_f(amb)} {_f(amb)} {_f(amb)}" diffuse="{_f(light)} {_f(light)} {_f(light)}"
               specular="0.1 0.1 0.1"/>
    <rgba haze="0 0 0 0"/>
  </visual>
  <asset>
    <material name="green_paint" rgba="{_v(GREEN_PAINT)} 1" specular="0.05" shininess="0.1"/>
    <material name="copper" rgba="{_v(COPPER)} 1" specular="0.6" shininess="0.6"/>
    <material name="red_paint" rgba="{_v(RED_PAINT)} 1" specular="0" shininess="0"/>
    <material name="box_paint" rgba="{_v(GREEN_PAINT)} 1" specular="0" shininess="0"/>
    <material name="table" rgba="0.62 0.62 0.6 1" specular="0.1"/>
    <material name="wall" rgba="0.86 0.85 0.8 1" specular="0"/>
    <material name="equipment" rgba="0.45 0.47 0.5 1" specular="0.3"/>
    <material name="equipment_dark" rgba="0.18 0.19 0.2 1" specular="0.3"/>
    <material name="wood" rgba="0.6 0.45 0.3 1" specular="0.05"/>
    <material name="red_object" rgba="0.8 0.08 0.08 1" specular="0.2"/>
  </asset>
  <default>
    <joint type="hinge" limited="true"/>
    <geom contype="0" conaffinity="0" size="{_f(geometry.link_radius_m)}"/>
    <default class="marker">
      <geom type="sphere" size="{_f(geometry.marker_radius_m)}" material="red_paint"/>
    </default>
  </default>
  <worldbody>
    <camera name="hand_cam" pos="{_v(cam_pos)}" xyaxes="{_v(right)} {_v(up)}"
            fovy="{_f(scene.fovy_deg)}"/>
    <geom name="palm" type="box" pos="0 0 {_f(palm[2])}" size="{_v(palm)}"
          material="{material}"/>
    <geom name="wrist" type="cylinder" fromto="0 0 -0.04 0 0 0.002" size="0.018"
          material="{material}"/>
{surroundings}
{digits}
  </worldbody>
</mujoco>
"""


class HandScene:
    """The compiled scene: pose the hand, move the red objects, read marker centres."""

    def __init__(
        self,
        geometry: HandGeometry | None = None,
        scene: SceneConfig | None = None,
        hand: HandConfig | None = None,
    ) -> None:
        self.geometry = geometry or HandGeometry()
        self.scene = scene or SceneConfig()
        self.xml = hand_mjcf(self.geometry, self.scene, hand)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        names = [self.model.joint(i).name for i in range(self.model.njnt)]
        if tuple(names) != JOINT_NAMES:  # the qpos layout is the 20-DOF pose
            raise AssertionError(f"joint order {names} differs from JOINT_NAMES")
        self._marker_geoms = np.array(
            [self.model.geom(f"{name}.marker").id for name in MARKER_NAMES], dtype=np.int64
        )
        self._red_geoms = np.array(
            [self.model.geom(f"red.{i}").id for i in range(self.scene.red_objects)],
            dtype=np.int64,
        )
        self.camera_id = self.model.camera("hand_cam").id
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def set_pose(self, angles_rad: ArrayLike) -> None:
        """Pose the hand at ``angles_rad`` (20,) (rad, ``JOINT_NAMES`` order)."""
        q = np.asarray(angles_rad, dtype=np.float64)
        if q.shape != (20,) or not np.isfinite(q).all():
            raise UserError(f"a hand pose is 20 finite angles (rad); got shape {q.shape}")
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)

    def marker_positions_m(self) -> FloatArray:
        """World centres of all markers (m), (5, 4, 3), as posed by MuJoCo."""
        return np.array(self.data.geom_xpos[self._marker_geoms]).reshape(5, 4, 3)

    def place_red_objects(self, rng: np.random.Generator) -> None:
        """Scatter the red objects in the camera's view, around and behind the hand."""
        n = self._red_geoms.size
        if n == 0:
            return
        cam, right, up = self.scene.camera_pose()
        forward = np.cross(up, right)
        half_h = math.tan(math.radians(self.scene.fovy_deg) / 2)
        half_w = half_h * self.scene.width_px / self.scene.height_px
        for geom in self._red_geoms:
            depth = self.scene.distance_m + rng.uniform(0.05, 0.35)
            x, y = rng.uniform(-0.9, 0.9) * half_w, rng.uniform(-0.9, 0.9) * half_h
            self.model.geom_pos[geom] = cam + depth * (forward + x * right + y * up)
            size = rng.uniform(0.004, 0.02, size=3)
            self.model.geom_size[geom] = size
            self.model.geom_rbound[geom] = float(np.linalg.norm(size))
            self.model.geom_quat[geom] = _random_quat(rng)
        mujoco.mj_kinematics(self.model, self.data)


def _random_quat(rng: np.random.Generator) -> FloatArray:
    q = rng.normal(size=4)
    return np.asarray(q / np.linalg.norm(q), dtype=np.float64)
