"""The SMA hand's camera scene as data (light: numpy only): the hand's sizes and forward
kinematics (``HandGeometry``, ``forward_kinematics``) and what the camera sees
(``SceneConfig``); ``neuromanip.sim.sma.mjcf`` builds the MuJoCo scene from them.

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
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.config import Knobs, check_range, knob
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand_config import DIGITS

FloatArray = NDArray[np.float64]

#: The digits the camera measures: the four long fingers (the thumb is passive).
FINGERS: tuple[str, ...] = ("index", "middle", "ring", "little")
#: Marker names of one digit, proximal to distal: MCP, PIP and DIP joints, the fingertip.
MARKER_SLOTS: tuple[str, ...] = ("mcp", "pip", "dip", "tip")
#: Every marker of the hand, digit by digit, e.g. ``"index.pip"``.
MARKER_NAMES: tuple[str, ...] = tuple(f"{d}.{m}" for d in DIGITS for m in MARKER_SLOTS)
HandColour = Literal["green", "copper"]
HAND_COLOURS: tuple[str, ...] = typing.get_args(HandColour)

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
class HandGeometry(Knobs):
    """Sizes of the SMA hand (m): a human-sized hand, the 90 mm index of ``HandConfig``."""

    palm_half_m: tuple[float, float, float] = knob(
        (0.040, 0.011, 0.050),
        "palm box half-sizes x, y, z (m): 80 x 22 x 100 mm",
        range=(1e-3, 0.5),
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
        0.0015,
        "radius of every phalanx rod (m): thin rods hide little of the joint markers",
        range=(1e-4, 0.05),
    )
    marker_radius_m: float = knob(
        0.004,
        "radius of the red joint spheres (m), well over the rods': a red ball at every joint; "
        "small, so that fewer of them touch in the picture",
    )

    def check(self) -> None:
        """4 finger triples of link lengths, every link 1-500 mm, markers over the rods."""
        owner = "HandGeometry"
        if len(self.finger_links_m) != 4 or any(len(t) != 3 for t in self.finger_links_m):
            raise UserError(f"{owner}: finger_links_m must hold 4 triples of lengths")
        for links in (*self.finger_links_m, self.thumb_links_m):
            for length in links:
                check_range(owner, "link length (m)", length, 1e-3, 0.5)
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
class SceneConfig(Knobs):
    """What the camera sees: the hand's paint, green box or laboratory, red objects, view."""

    hand_colour: HandColour = knob(  # noqa: RUF009 (a Literal alias, not a call)
        "green", "hand paint: 'green' (the seed's) or bare 'copper'"
    )
    green_box: bool = knob(True, "surround the hand by a green box open towards the camera")
    red_objects: int = knob(
        0, "red distractor objects in the laboratory behind the hand", range=(0, 64)
    )
    width_px: int = knob(
        160, "image width (px): the seed's 160 x 120, the smallest size", range=(16, 4096)
    )
    height_px: int = knob(120, "image height (px)", range=(16, 4096))
    camera_target_m: tuple[float, float, float] = knob(
        (0.0041, -0.0409, 0.1149),
        "point the camera looks at (m, world): the middle of the fingers' reach",
    )
    azimuth_deg: float = knob(
        -40.0,
        "camera direction seen from the target, about +z from +x (deg): -40 is the little "
        "finger's side, towards the palm",
    )
    elevation_deg: float = knob(
        -5.0, "camera elevation above the target's level (deg)", range=(-89.0, 89.0)
    )
    roll_deg: float = knob(
        90.0,
        "camera roll about its line of sight (deg); 90 lays the fingers along the image's "
        "long side",
    )
    distance_m: float = knob(0.42, "camera distance from the target (m)", range=(0.05, 10.0))
    fovy_deg: float = knob(
        18.1,
        "vertical field of view (deg): the fingers' reach fills the 160 x 120 frame",
        range=(1.0, 150.0),
    )
    headlight: float = knob(
        0.75, "diffuse intensity of the lamp at the camera (0-1)", range=(0.0, 1.0)
    )
    ambient: float = knob(0.3, "ambient light (0-1)", range=(0.0, 1.0))
    multisample: int = knob(
        4,
        "MSAA samples of the offscreen buffer (0 = none: faster, coarser centroids)",
        choices=(0, 2, 4, 8),
    )
    sphere_slices: int = knob(
        12,
        "slices of MuJoCo's sphere and capsule meshes (its default 28 renders 5x slower)",
        range=(6, 64),
    )
    sphere_stacks: int = knob(
        8, "stacks of MuJoCo's sphere and capsule meshes (default 16)", range=(4, 64)
    )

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
