"""The SMA hand as a MuJoCo scene for the camera (seed 002, sections 2, 7 and 8).

The scene is built from the hand's kinematic model (``neuromanip.sim.sma.hand_config``: 20
joints, digit by digit ``abd``, ``mcp``, ``pip``, ``dip``) and the geometry, appearance
and camera of ``neuromanip.sim.sma.geometry`` (whose names stay importable from here); it
is only ever posed kinematically (``qpos`` set, ``mj_kinematics``), never stepped: the SMA
physics lives in ``neuromanip.sim.sma.hand``.

Cameras
    ``hand_cam`` is the seed's single view (``SceneConfig``'s view knobs). Further views
    (``CameraView``, e.g. ``SIDE_VIEW``) are added as MJCF cameras of their own, named by
    ``CameraView.name``; each is a 160 x 120 camera of the same scene, calibrated like the
    first from the compiled model. ``SIDE_VIEW``, the second camera of the fused
    measurement: 0.42 m from the fingers' centre like the seed's, but low in front of the
    palm on the little finger's side (azimuth -60 deg, elevation -40 deg: 20 deg further
    round towards the palm and 35 deg lower than ``hand_cam``), looking up at the fingers
    as they curl towards it, with a 23.1 deg lens so that their whole reach fits the frame
    (markers ~3.5 px in radius, as in the seed's view). Where the seed's view sees adjacent
    fingers flexed alike one behind the other (their markers merge), this one sees many of
    them apart. It looks in through the green box's open
    side from below, where the bottom wall's front edge would hide the thumb and the
    knuckles: a window is cut there for it (``box_window``; modelled by not drawing the
    box's walls in its picture, whose background is then black, not dark green; neither
    is red). It was chosen among
    azimuths every 20 deg, elevations every 20 deg and distances 0.14 / 0.28 / 0.42 m by
    the measured fraction of moving joints missing in both views over closed-loop poses,
    and by its own angle accuracy (closer, wider lenses make smaller markers: at 0.14 m
    with a 67 deg lens the view's median error was 0.56 deg against 0.39 deg here).

Rendering cost
    MuJoCo's default sphere and capsule meshes (28 slices, 16 stacks) make software GL
    (llvmpipe) five times slower at this size; 12 × 8 is used (``sphere_slices``,
    ``sphere_stacks``). MSAA 4 (``multisample``) smooths the blob edges.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError
from neuromanip.sim import gl as _gl  # noqa: F401  (chooses EGL on headless Linux first)
from neuromanip.sim.sma.geometry import (
    COPPER,
    FINGERS,
    GREEN_PAINT,
    HAND_COLOURS,
    MARKER_NAMES,
    MARKER_SLOTS,
    RED_PAINT,
    FloatArray,
    HandColour,
    HandGeometry,
    SceneConfig,
    flexion_planes,
    forward_kinematics,
    passive_pose_rad,
    rot_x,
    rot_y,
    rot_z,
)
from neuromanip.sim.sma.hand_config import DIGITS, JOINT_NAMES, HandConfig

import mujoco  # isort: skip  (after the EGL choice above)

__all__ = [
    "BOX_GROUP",
    "COPPER",
    "FINGERS",
    "GREEN_PAINT",
    "HAND_COLOURS",
    "MAIN_CAMERA",
    "MARKER_NAMES",
    "MARKER_SLOTS",
    "RED_PAINT",
    "SIDE_VIEW",
    "VIEWS",
    "CameraView",
    "HandColour",
    "HandGeometry",
    "HandScene",
    "SceneConfig",
    "flexion_planes",
    "forward_kinematics",
    "hand_mjcf",
    "passive_pose_rad",
    "rot_x",
    "rot_y",
    "rot_z",
]


#: The seed's camera (``SceneConfig``'s view knobs).
MAIN_CAMERA = "hand_cam"
#: The geom group of the green box's walls (visual only: drawn unless a view hides it).
BOX_GROUP = 2


@dataclasses.dataclass(frozen=True)
class CameraView(Knobs):
    """One more fixed camera of the scene, aimed like ``SceneConfig``'s (see the module
    notes): at ``target_m`` from ``azimuth_deg`` / ``elevation_deg`` at ``distance_m``."""

    name: str = knob("side_cam", "the MJCF camera's name (not 'hand_cam': the seed's)")
    azimuth_deg: float = knob(
        -60.0, "direction from the target, about +z from +x (deg); -90 faces the palm"
    )
    elevation_deg: float = knob(
        -40.0, "elevation above the target's level (deg); negative: below", range=(-89.0, 89.0)
    )
    roll_deg: float = knob(90.0, "roll about the line of sight (deg)")
    distance_m: float = knob(0.42, "distance from the target (m)", range=(0.03, 10.0))
    fovy_deg: float = knob(23.1, "vertical field of view (deg)", range=(1.0, 150.0))
    target_m: tuple[float, float, float] | None = knob(
        None, "point looked at (m, world); None: the scene's camera_target_m"
    )
    box_window: bool = knob(
        True,
        "the green box has a window for this camera's lens: its walls are not drawn in this "
        "view (the background is then black, not dark green: neither is red)",
    )

    def check(self) -> None:
        """A name of its own."""
        if not self.name or self.name == MAIN_CAMERA or not self.name.isidentifier():
            raise UserError(
                f"CameraView: name={self.name!r} must be an identifier other than {MAIN_CAMERA!r}"
            )

    def camera_pose(self, scene: SceneConfig) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position (m), right and up unit vectors (world) in ``scene``."""
        x, y, z = scene.camera_target_m if self.target_m is None else self.target_m
        aimed = dataclasses.replace(
            scene,
            camera_target_m=(float(x), float(y), float(z)),
            azimuth_deg=self.azimuth_deg,
            elevation_deg=self.elevation_deg,
            roll_deg=self.roll_deg,
            distance_m=self.distance_m,
        )
        return aimed.camera_pose()


#: The second camera of the fused measurement (module notes).
SIDE_VIEW = CameraView()
#: Views by name, for the command line.
VIEWS: dict[str, CameraView] = {SIDE_VIEW.name: SIDE_VIEW}


def _cameras_xml(scene: SceneConfig, views: tuple[CameraView, ...]) -> str:
    """The MJCF cameras of the added views."""
    names = [v.name for v in views]
    if len(set(names)) != len(names):
        raise UserError(f"camera views must have distinct names, got {names}")
    lines = []
    for view in views:
        pos, right, up = view.camera_pose(scene)
        lines.append(
            f'    <camera name="{view.name}" pos="{_v(pos)}" xyaxes="{_v(right)} {_v(up)}" '
            f'fovy="{_f(view.fovy_deg)}"/>\n'
        )
    return "".join(lines)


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
            f'size="{_v(size)}" material="box_paint" group="{BOX_GROUP}"/>'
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
    views: tuple[CameraView, ...] = (),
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
    cameras = _cameras_xml(scene, views)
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
{cameras}    <geom name="palm" type="box" pos="0 0 {_f(palm[2])}" size="{_v(palm)}"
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
        views: tuple[CameraView, ...] = (),
    ) -> None:
        self.geometry = geometry or HandGeometry()
        self.scene = scene or SceneConfig()
        self.views = tuple(views)
        self.xml = hand_mjcf(self.geometry, self.scene, hand, self.views)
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
        self.camera_id = self.model.camera(MAIN_CAMERA).id
        #: every camera's name: the seed's first, then ``views`` in order
        self.camera_names: tuple[str, ...] = (MAIN_CAMERA, *(v.name for v in self.views))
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
