"""The browser viewer (seed 002, section 8 and Fig. 19): the hand drawn from its
Denavit–Hartenberg model in a three.js scene driven from Python by viser, with the
operator's panels. ``pip install 'neuromanip[viewer]'``.

Scene (world = the hand frame of ``sim.dh``: wrist at the origin, fingers +z, z up)
    The palm (a translucent box) and every DH link as a capsule: a cylinder along each
    segment of the chain (the translation d along z_{i−1}, then a along x_i) with a sphere
    at every joint, red like the camera scene's markers. The measured hand is drawn solid,
    the reference hand as a translucent ghost; the DH frames (0 … 5 of every digit) can be
    shown. The user orbits, pans and zooms freely ("wander in full three-dimensional
    space"). The planar reaching arm (``sim.planar_arm``) can be shown beside the hand.

Panels
    Connection (server, rate, latency, clients), the camera picture and its estimated
    angles, reference vs measured angle of a chosen joint, the wire temperatures, and one
    slider per degree of freedom (deg) that sends a ``reference`` for that joint (the
    master device; ``--glove`` streams a sensor glove instead).

``HandViewer`` only draws; ``ViewerSession`` connects it to a slave server (a background
thread with its own event loop) and reconnects when the connection drops.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import io
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError
from neuromanip.sim.sma.dh import N_DH, N_DIGITS, DHHand
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.sim.planar_arm import forward_kinematics as arm_kinematics
from neuromanip.sim.sma.hand import DIGITS, JOINT_NAMES, HandConfig
from neuromanip.sim.sma.mjcf import GREEN_PAINT, RED_PAINT, passive_pose_rad
from neuromanip.tele import protocol as P
from neuromanip.tele.client import TeleClient

log = logging.getLogger(__name__)
FloatArray = NDArray[np.float64]
ReferenceCallback = Callable[[dict[str, float]], None]

HAND_RGB = tuple(int(255 * c) for c in GREEN_PAINT)
MARKER_RGB = tuple(int(255 * c) for c in RED_PAINT)
GHOST_RGB = (90, 160, 255)
ARM_RGB = (200, 200, 210)
PLOT_SECONDS = 10.0
ARM_OFFSET_M = (-0.35, 0.0, 0.0)
GRASP_OFFSET_M = (0.30, 0.0, 0.10)  # the grasp hand (seed 000) beside the SMA hand


def _require_viser() -> Any:
    try:
        import viser
    except ImportError:
        raise UserError(
            "the browser viewer needs viser: pip install 'neuromanip[viewer]'"
        ) from None
    return viser


# ---------------------------------------------------------------------------- geometry
def wxyz_from_matrix(rot: ArrayLike) -> FloatArray:
    """Unit quaternions (w, x, y, z) of rotation matrices (..., 3, 3) (Shepperd's method)."""
    m = np.asarray(rot, dtype=np.float64)
    trace = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack(
        [
            np.stack([1 + trace, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                      m[..., 1, 0] - m[..., 0, 1]], -1),
            np.stack([m[..., 2, 1] - m[..., 1, 2], 1 + 2 * m[..., 0, 0] - trace,
                      m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]], -1),
            np.stack([m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0],
                      1 + 2 * m[..., 1, 1] - trace, m[..., 1, 2] + m[..., 2, 1]], -1),
            np.stack([m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0],
                      m[..., 1, 2] + m[..., 2, 1], 1 + 2 * m[..., 2, 2] - trace], -1),
        ],
        axis=-2,
    )  # fmt: skip
    diag = np.stack([trace, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], -1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


_X_TO_Z = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # Ry(−90°): x → z


class HandSkeleton:
    """The DH hand as capsule segments and joint spheres (world frame, metres)."""

    def __init__(self, dh: DHHand | None = None) -> None:
        self.dh = dh or DHHand()
        theta, d, a, alpha = self.dh.parameters.arrays()
        del theta, alpha
        # Segments of the chain: (digit, transform k, kind 'd' or 'a'), fixed by the table.
        self.segments: list[tuple[int, int, str]] = []
        for i in range(N_DIGITS):
            for k in range(N_DH):
                if abs(d[i, k]) > 1e-9:
                    self.segments.append((i, k, "d"))
                if a[i, k] > 1e-9:
                    self.segments.append((i, k, "a"))
        self._d, self._a = d, a
        g = self.dh.geometry
        thin = 0.45 * g.link_radius_m
        #: Capsule radius of each segment (m): phalanges as the camera scene's, the rest thin.
        self.radius_m = np.array([g.link_radius_m if k >= 2 else thin for _, k, _ in self.segments])
        self.marker_radius_m = g.marker_radius_m

    def pose(
        self, angles_rad: ArrayLike, wrist_rad: float = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Segment start points (S, 3), orientations as wxyz (S, 4) (local +x along the
        segment), lengths (S,), joint-sphere centres (5·4+1, 3) and all DH frames
        (5, 6, 4, 4), for one 20-DOF pose."""
        frames = self.dh.frames(np.asarray(angles_rad, dtype=np.float64), wrist_rad, world=True)
        starts, rots, lengths = [], [], []
        for i, k, kind in self.segments:
            before, after = frames[i, k], frames[i, k + 1]
            if kind == "d":
                dk = self._d[i, k]
                start = before[:3, 3] + min(dk, 0.0) * before[:3, 2]
                starts.append(start)
                rots.append(before[:3, :3] @ _X_TO_Z)
                lengths.append(abs(dk))
            else:
                starts.append(after[:3, 3] - self._a[i, k] * after[:3, 0])
                rots.append(after[:3, :3])
                lengths.append(self._a[i, k])
        joints = np.concatenate([frames[0, 0, :3, 3][None], frames[:, 2:, :3, 3].reshape(-1, 3)])
        return (
            np.array(starts),
            wxyz_from_matrix(np.array(rots)),
            np.array(lengths),
            joints,
            frames,
        )


def _cylinder_mesh(segments: int = 16) -> tuple[FloatArray, NDArray[np.uint32]]:
    """A unit open cylinder along +x from 0 to 1, radius 1."""
    ang = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    ring = np.stack([np.zeros_like(ang), np.cos(ang), np.sin(ang)], axis=1)
    verts = np.concatenate([ring, ring + np.array([1.0, 0.0, 0.0])])
    faces = []
    for s in range(segments):
        t = (s + 1) % segments
        faces += [(s, segments + s, segments + t), (s, segments + t, t)]
    return verts, np.array(faces, dtype=np.uint32)


def _sphere_mesh(rings: int = 8, segments: int = 12) -> tuple[FloatArray, NDArray[np.uint32]]:
    """A unit UV sphere."""
    verts = [(0.0, 0.0, 1.0)]
    for r in range(1, rings):
        phi = math.pi * r / rings
        for s in range(segments):
            th = 2 * math.pi * s / segments
            verts.append(
                (math.sin(phi) * math.cos(th), math.sin(phi) * math.sin(th), math.cos(phi))
            )
    verts.append((0.0, 0.0, -1.0))
    faces = []
    for s in range(segments):
        faces.append((0, 1 + s, 1 + (s + 1) % segments))
    for r in range(rings - 2):
        base = 1 + r * segments
        for s in range(segments):
            a, b = base + s, base + (s + 1) % segments
            faces += [(a, a + segments, b), (b, a + segments, b + segments)]
    last = len(verts) - 1
    base = 1 + (rings - 2) * segments
    for s in range(segments):
        faces.append((last, base + (s + 1) % segments, base + s))
    return np.array(verts), np.array(faces, dtype=np.uint32)


# ---------------------------------------------------------------------------- the viewer
class _DrawnHand:
    """One hand in the scene: batched capsules and spheres (+ optional frames)."""

    def __init__(
        self, server: Any, name: str, skeleton: HandSkeleton, rgb: tuple[int, ...],
        opacity: float | None, pose: FloatArray,
    ) -> None:  # fmt: skip
        self.skeleton = skeleton
        starts, wxyz, lengths, joints, frames = skeleton.pose(pose)
        cyl_v, cyl_f = _cylinder_mesh()
        sph_v, sph_f = _sphere_mesh()
        r = skeleton.radius_m
        self.links = server.scene.add_batched_meshes_simple(
            f"/{name}/links", cyl_v, cyl_f, batched_wxyzs=wxyz, batched_positions=starts,
            batched_scales=np.stack([lengths, r, r], axis=1), batched_colors=rgb,
            opacity=opacity, lod="off", cast_shadow=False, receive_shadow=False,
        )  # fmt: skip
        n_joints = joints.shape[0]
        self.joints = server.scene.add_batched_meshes_simple(
            f"/{name}/joints", sph_v, sph_f, batched_wxyzs=np.tile([1.0, 0, 0, 0], (n_joints, 1)),
            batched_positions=joints,
            batched_scales=np.full(n_joints, skeleton.marker_radius_m),
            batched_colors=MARKER_RGB if opacity is None else rgb, opacity=opacity, lod="off",
            cast_shadow=False, receive_shadow=False,
        )  # fmt: skip
        flat = frames.reshape(-1, 4, 4)
        self.frames = server.scene.add_batched_axes(
            f"/{name}/frames", batched_wxyzs=wxyz_from_matrix(flat[:, :3, :3]),
            batched_positions=flat[:, :3, 3], axes_length=0.012, axes_radius=0.0008,
            visible=False,
        )  # fmt: skip
        #: Positions last drawn (segment starts, joint centres), for tests and status.
        self.drawn_joints = joints

    def update(self, pose: FloatArray) -> None:
        starts, wxyz, lengths, joints, frames = self.skeleton.pose(pose)
        del lengths
        self.links.batched_positions = starts
        self.links.batched_wxyzs = wxyz
        self.joints.batched_positions = joints
        if self.frames.visible:
            flat = frames.reshape(-1, 4, 4)
            self.frames.batched_positions = flat[:, :3, 3]
            self.frames.batched_wxyzs = wxyz_from_matrix(flat[:, :3, :3])
        self.drawn_joints = joints


class HandViewer:
    """A viser server showing the DH hand (measured and reference) and the panels.

    ``on_reference`` receives ``{joint: rad}`` whenever the user moves a slider;
    ``plain_lighting`` drops the environment map (much faster under software WebGL).
    Thread-safe: ``set_state``/``set_image``/``set_status`` may be called from any thread.
    """

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        dh: DHHand | None = None,
        on_reference: ReferenceCallback | None = None,
        show_arm: bool = False,
        show_grasp: bool = False,
        arm: ArmConfig | None = None,
        fps: float = 50.0,
        hand: HandConfig | None = None,
        plain_lighting: bool = False,
    ) -> None:
        viser = _require_viser()
        self.viser = viser
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = int(self.server.get_port())
        self.on_reference = on_reference
        self.skeleton = HandSkeleton(dh)
        self.limits_rad = (hand or HandConfig()).limits_rad()
        self.frame_s = 1.0 / fps
        self._dirty = False
        self._closed = threading.Event()
        self._lock = threading.Lock()
        self.draws = 0
        self._draw_times: deque[float] = deque(maxlen=120)
        self.measured_rad = passive_pose_rad()
        self.reference_rad = self.measured_rad.copy()
        self._history: deque[tuple[float, FloatArray, FloatArray, list[float]]] = deque(maxlen=2000)
        self._last_plot = 0.0
        self._sliders_synced = False
        self._build_scene(show_arm, arm or ArmConfig(), plain_lighting)
        self._build_grasp_hand(show_grasp)
        self._build_panels()
        self._drawer = threading.Thread(target=self._draw_loop, name="tele-draw", daemon=True)
        self._drawer.start()

    # ------------------------------------------------------------------ building
    def _build_scene(self, show_arm: bool, arm: ArmConfig, plain_lighting: bool) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.configure_default_lights(True, cast_shadow=False)
        if plain_lighting:  # no environment map: cheap for software WebGL (CI, old laptops)
            scene.configure_environment_map(None)
            scene.add_light_ambient("/light/ambient", intensity=1.6)
        self.server.initial_camera.position = (0.24, -0.30, 0.20)
        self.server.initial_camera.look_at = (0.0, 0.0, 0.11)
        scene.add_grid("/grid", width=0.6, height=0.6, cell_size=0.02, position=(0.0, 0.0, -0.04))
        g = self.skeleton.dh.geometry
        half = np.asarray(g.palm_half_m)
        scene.add_box(
            "/palm", color=HAND_RGB, dimensions=tuple(2 * half), position=(0.0, 0.0, half[2]),
            opacity=0.45,
        )  # fmt: skip
        self.hand = _DrawnHand(
            self.server, "measured", self.skeleton, HAND_RGB, None, self.measured_rad
        )
        self.ghost = _DrawnHand(
            self.server, "reference", self.skeleton, GHOST_RGB, 0.3, self.reference_rad
        )
        # The planar reaching arm (x–y plane, y up) stood up in the world's x–z plane.
        self.arm_config = arm
        self.arm_lengths = arm.link_lengths_m
        cyl_v, cyl_f = _cylinder_mesh()
        n = arm.n_joints
        self.arm_links = scene.add_batched_meshes_simple(
            "/arm/links", cyl_v, cyl_f, batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)),
            batched_positions=np.zeros((n, 3)), batched_scales=np.ones((n, 3)),
            batched_colors=ARM_RGB, lod="off", visible=show_arm,
        )  # fmt: skip
        self.arm_angles_rad = np.zeros(n)
        self.show_arm(self.arm_angles_rad)

    def _build_grasp_hand(self, visible: bool) -> None:
        """The grasp hand of seed 000 (``tele.grasp_drawing``), posed by one curl angle."""
        from neuromanip.tele.grasp_drawing import GraspHandShapes

        self.grasp = GraspHandShapes()
        pose = self.grasp.pose(0.0)
        cyl_v, cyl_f = _cylinder_mesh()
        sph_v, sph_f = _sphere_mesh()
        n = len(pose.capsule_length_m)
        scene = self.server.scene
        self.grasp_links = scene.add_batched_meshes_simple(
            "/grasp/links", cyl_v, cyl_f, batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)),
            batched_positions=np.zeros((n, 3)), batched_scales=np.ones((n, 3)),
            batched_colors=pose.capsule_rgb, lod="off", visible=visible,
        )  # fmt: skip
        self.grasp_caps = scene.add_batched_meshes_simple(
            "/grasp/caps", sph_v, sph_f, batched_wxyzs=np.tile([1.0, 0, 0, 0], (2 * n, 1)),
            batched_positions=np.zeros((2 * n, 3)),
            batched_scales=np.tile(pose.capsule_radius_m, 2),
            batched_colors=np.tile(pose.capsule_rgb, (2, 1)), lod="off", visible=visible,
        )  # fmt: skip
        self.grasp_palm = scene.add_box(
            "/grasp/palm", color=(128, 128, 140), dimensions=tuple(pose.box_size_m),
            position=tuple(pose.box_center_m + GRASP_OFFSET_M),
            wxyz=tuple(wxyz_from_matrix(pose.box_rotation)), visible=visible,
        )  # fmt: skip
        self.show_grasp(0.0)

    def show_grasp(self, curl_rad: float) -> None:
        """Pose the grasp hand: every finger hinge at ``curl_rad`` (clipped to its range)."""
        pose = self.grasp.pose(curl_rad)
        offset = np.asarray(GRASP_OFFSET_M)
        start = pose.capsule_start_m + offset
        end = start + pose.capsule_length_m[:, None] * pose.capsule_rotation[:, :, 0]
        r = pose.capsule_radius_m
        with self.server.atomic():
            self.grasp_links.batched_positions = start
            self.grasp_links.batched_wxyzs = wxyz_from_matrix(pose.capsule_rotation)
            self.grasp_links.batched_scales = np.stack([pose.capsule_length_m, r, r], axis=1)
            self.grasp_caps.batched_positions = np.concatenate([start, end])
        #: Capsule end points last drawn (world, m), for tests.
        self.grasp_drawn_ends = np.stack([start, end], axis=1)

    def _build_panels(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Connection"):
            self.status = gui.add_markdown("not connected")
        with gui.add_folder("Camera", expand_by_default=True):
            self.image = gui.add_image(
                np.zeros((120, 160, 3), dtype=np.uint8), label="slave camera"
            )
            self.estimated = gui.add_markdown("no picture yet")
        with gui.add_folder("Reference vs measured"):
            self.plot_joint = gui.add_dropdown("joint", JOINT_NAMES, initial_value="index.mcp")
            empty = (np.zeros(2), np.zeros(2), np.zeros(2))
            self.plot = gui.add_uplot(
                empty,
                series=({"label": "t (s)"}, {"label": "reference", "stroke": "#5aa0ff"},
                        {"label": "measured", "stroke": "#2a852e"}),
                title="angle (deg)", aspect=1.6, scales={"x": {"time": False}},
            )  # fmt: skip
        with gui.add_folder("Temperature"):
            self.temp_text = gui.add_markdown("–")
            self.temp_plot = gui.add_uplot(
                (np.zeros(2), np.zeros(2), np.zeros(2)),
                series=({"label": "t (s)"}, {"label": "hottest", "stroke": "#d33"},
                        {"label": "ambient", "stroke": "#888"}),
                title="wire temperature (°C)", aspect=1.6, scales={"x": {"time": False}},
            )  # fmt: skip
        with gui.add_folder("View"):
            frames = gui.add_checkbox("DH frames", initial_value=False)
            ghost = gui.add_checkbox("reference ghost", initial_value=True)
            arm = gui.add_checkbox("reaching arm", initial_value=bool(self.arm_links.visible))
            grasp = gui.add_checkbox(
                "grasp hand (seed 000)", initial_value=bool(self.grasp_links.visible)
            )
            lo, hi = (math.degrees(v) for v in self.grasp.curl_limits_rad)
            self.grasp_slider = gui.add_slider("grasp curl (deg)", lo, hi, 1.0, lo)

            @grasp.on_update
            def _(_: Any) -> None:
                for handle in (self.grasp_links, self.grasp_caps, self.grasp_palm):
                    handle.visible = grasp.value

            @self.grasp_slider.on_update
            def _(_: Any) -> None:
                self.show_grasp(math.radians(float(self.grasp_slider.value)))

            @frames.on_update
            def _(_: Any) -> None:
                for drawn in (self.hand, self.ghost):
                    drawn.frames.visible = frames.value
                self._draw()

            @ghost.on_update
            def _(_: Any) -> None:
                self.ghost.links.visible = self.ghost.joints.visible = ghost.value

            @arm.on_update
            def _(_: Any) -> None:
                self.arm_links.visible = arm.value

            self.arm_sliders = []
            for j in range(self.arm_config.n_joints):
                lim = math.degrees(float(self.arm_config.joint_limits_rad[j]))
                slider = gui.add_slider(f"arm θ{j + 1} (deg)", -lim, lim, 1.0, 0.0)
                slider.on_update(self._arm_slider_moved)
                self.arm_sliders.append(slider)
        self.sliders: dict[str, Any] = {}
        with gui.add_folder("Reference (deg)"):
            for digit in DIGITS:
                with gui.add_folder(digit, expand_by_default=digit == "index"):
                    for name in JOINT_NAMES:
                        if not name.startswith(digit + "."):
                            continue
                        j = JOINT_NAMES.index(name)
                        lo, hi = (math.degrees(v) for v in self.limits_rad[j])
                        slider = gui.add_slider(
                            name, round(lo, 3), round(hi, 3), 0.5,
                            round(math.degrees(self.reference_rad[j]), 1),
                        )  # fmt: skip
                        slider.on_update(self._slider_moved)
                        self.sliders[name] = slider

    # ------------------------------------------------------------------ input
    def _slider_moved(self, event: Any) -> None:
        if event.client is None or self.on_reference is None:  # set from Python: not a command
            return
        handle = event.target
        self.on_reference({handle.label: math.radians(float(handle.value))})

    def _arm_slider_moved(self, _: Any) -> None:
        self.show_arm(np.radians([float(s.value) for s in self.arm_sliders]))

    # ------------------------------------------------------------------ output
    def show_arm(self, angles_rad: ArrayLike) -> None:
        """Draw the planar reaching arm at relative joint angles ``angles_rad`` (n,)."""
        q = np.asarray(angles_rad, dtype=np.float64)
        points = arm_kinematics(q, self.arm_lengths)  # (n+1, 2): x right, y up
        world = np.stack([points[:, 0], np.zeros(len(points)), points[:, 1]], axis=1)
        world = world * 0.25 + np.asarray(ARM_OFFSET_M)  # a quarter scale beside the hand
        direction = np.diff(world, axis=0)
        length = np.linalg.norm(direction, axis=1)
        x = direction / length[:, None]
        y = np.tile([0.0, 1.0, 0.0], (len(x), 1))
        z = np.cross(x, y)
        rot = np.stack([x, y, z], axis=-1)
        self.arm_angles_rad = q
        with self.server.atomic():
            self.arm_links.batched_positions = world[:-1]
            self.arm_links.batched_wxyzs = wxyz_from_matrix(rot)
            self.arm_links.batched_scales = np.stack(
                [length, np.full(len(x), 0.008), np.full(len(x), 0.008)], axis=1
            )

    def set_status(self, text: str) -> None:
        """Replace the connection panel's text (markdown)."""
        self.status.content = text

    def set_image(
        self, rgb: NDArray[np.uint8], estimated: dict[str, float | None] | None = None
    ) -> None:
        """Show a camera picture (H, W, 3) and the angles estimated from it."""
        self.image.image = rgb
        if estimated is not None:
            cells = [
                f"{k}: {'–' if v is None else f'{math.degrees(v):.0f}°'}"
                for k, v in estimated.items()
            ]
            self.estimated.content = "estimated: " + ", ".join(cells)

    def set_state(self, state: dict[str, Any]) -> None:
        """Take one ``state`` message; the scene shows it at the next frame (``fps``)."""
        meas = np.asarray(state["measured_rad"], dtype=np.float64)
        ref = np.asarray(state["reference_rad"], dtype=np.float64)
        if meas.shape != (20,) or ref.shape != (20,):
            return
        with self._lock:
            self.measured_rad, self.reference_rad = meas, ref
            self._dirty = True
            self._history.append((float(state["t_s"]), ref, meas, list(state["temperature_c"])))
        if not self._sliders_synced:  # start the sliders at the server's reference
            self._sliders_synced = True
            for name, slider in self.sliders.items():
                slider.value = round(math.degrees(ref[JOINT_NAMES.index(name)]), 1)
        now = time.monotonic()
        if now - self._last_plot > 0.2:
            self._last_plot = now
            self._update_plots(float(state.get("ambient_c", math.nan)))

    def _draw_loop(self) -> None:
        """Redraw at a fixed ``fps`` whenever a new state has come in since the last frame."""
        next_frame = time.monotonic()
        while not self._closed.is_set():
            next_frame += self.frame_s
            delay = next_frame - time.monotonic()
            if delay < -self.frame_s:
                next_frame, delay = time.monotonic(), 0.0
            if self._closed.wait(max(0.0, delay)):
                return
            if self._dirty:
                try:
                    self._draw()
                except Exception:  # a client that left mid-frame; the next frame retries
                    log.debug("frame failed", exc_info=True)

    def _draw(self) -> None:
        with self._lock:
            self._dirty = False
            meas, ref = self.measured_rad.copy(), self.reference_rad.copy()
        with self.server.atomic():
            self.hand.update(meas)
            if self.ghost.links.visible:
                self.ghost.update(ref)
        self.draws += 1
        self._draw_times.append(time.monotonic())

    @property
    def draw_hz(self) -> float:
        """Redraws per second over the last ~2 s."""
        times = list(self._draw_times)
        if len(times) < 2 or times[-1] - times[0] <= 0:
            return 0.0
        return (len(times) - 1) / (times[-1] - times[0])

    def _update_plots(self, ambient_c: float) -> None:
        with self._lock:
            history = list(self._history)
        if len(history) < 2:
            return
        t = np.array([h[0] for h in history])
        keep = t >= t[-1] - PLOT_SECONDS
        j = JOINT_NAMES.index(str(self.plot_joint.value))
        ref = np.degrees(np.array([h[1][j] for h in history]))
        meas = np.degrees(np.array([h[2][j] for h in history]))
        temps = np.array([h[3] for h in history])
        self.plot.data = (t[keep], ref[keep], meas[keep])
        hottest = temps.max(axis=1)
        self.temp_plot.data = (t[keep], hottest[keep], np.full(int(keep.sum()), ambient_c))
        self.temp_text.content = "wires: " + ", ".join(f"{v:.0f}" for v in temps[-1]) + " °C"

    def close(self) -> None:
        self._closed.set()
        self._drawer.join(2.0)
        self.server.stop()


# ---------------------------------------------------------------------------- the session
class ViewerSession:
    """Connects a ``HandViewer`` to a slave server: states and pictures in, slider (and
    glove) references out. Runs in a daemon thread; reconnects every ``retry_s``."""

    def __init__(
        self,
        viewer: HandViewer,
        host: str,
        port: int,
        *,
        token: str | None = None,
        glove: str | None = None,
        retry_s: float = 1.0,
    ) -> None:
        self.viewer, self.host, self.port, self.token = viewer, host, port, token
        self.glove, self.retry_s = glove, retry_s
        self.loop = asyncio.new_event_loop()
        self.connected = threading.Event()
        self.states = 0
        self.client: TeleClient | None = None
        self.rtt_ms = math.nan
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="tele-viewer", daemon=True)
        viewer.on_reference = self.send_reference

    def start(self) -> ViewerSession:
        self._thread.start()
        return self

    def send_reference(self, angles_rad: dict[str, float]) -> None:
        """Send a reference (rad by joint name) from any thread; dropped when offline."""

        async def send() -> None:
            if self.client is not None:
                with contextlib.suppress(Exception):
                    await self.client.send_reference(angles_rad)

        if not self._stop:
            asyncio.run_coroutine_threadsafe(send(), self.loop)

    def _run(self) -> None:
        asyncio.set_event_loop(self.loop)
        with contextlib.suppress(BaseException):
            self.loop.run_until_complete(self._main())
        self.loop.close()

    async def _main(self) -> None:
        while not self._stop:
            self.viewer.set_status(f"connecting to {self.host}:{self.port} …")
            try:
                self.client = await TeleClient.connect(
                    self.host, self.port, token=self.token, subscribe=("state", "image"),
                    name="viewer", max_hz=100.0,
                )  # fmt: skip
            except (OSError, TimeoutError, P.ProtocolError) as exc:
                self.viewer.set_status(f"**not connected** to {self.host}:{self.port}: {exc}")
                await asyncio.sleep(self.retry_s)
                continue
            self.connected.set()
            tasks = [asyncio.create_task(self._receive()), asyncio.create_task(self._pinger())]
            if self.glove:
                tasks.append(asyncio.create_task(self._glove()))
            done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_EXCEPTION)
            for task in pending:
                task.cancel()
            reason = next((t.exception() for t in done if t.exception()), None)
            client, self.client = self.client, None
            self.connected.clear()
            await client.close()
            self.viewer.set_status(f"**disconnected** from {self.host}:{self.port}: {reason}")
            await asyncio.sleep(self.retry_s)

    async def _receive(self) -> None:
        assert self.client is not None
        count, since = 0, time.monotonic()
        rate = 0.0
        while True:
            msg = await self.client.recv()
            kind = msg["type"]
            if kind == "state":
                self.states += 1
                count += 1
                self.viewer.set_state(msg)
                now = time.monotonic()
                if now - since >= 1.0:
                    rate, count, since = count / (now - since), 0, now
                    self.viewer.set_status(
                        f"**connected** to `{self.host}:{self.port}` · {rate:.0f} states/s · "
                        f"drawn {self.viewer.draw_hz:.0f} Hz · ping {self.rtt_ms:.1f} ms · "
                        f"{msg.get('clients', '?')} clients · controller "
                        f"`{self.client.welcome.get('controller', '?')}` · feedback "
                        f"`{self.client.welcome.get('feedback', msg.get('feedback', '?'))}` "
                        f"({msg.get('feedback_frames', 0)} frames, "
                        f"{msg.get('feedback_missing', 0)} readings held) · lag "
                        f"{1e3 * float(msg.get('realtime_lag_s', 0.0)):.0f} ms"
                    )
            elif kind == "image":
                self._show_image(msg)
            elif kind == "pong" and isinstance(msg.get("t"), float):
                self.rtt_ms = (time.perf_counter() - msg["t"]) * 1e3
            elif kind == "error":
                log.warning("server: %s %s", msg.get("code"), msg.get("message"))

    def _show_image(self, msg: dict[str, Any]) -> None:
        from PIL import Image

        try:
            data = base64.b64decode(str(msg["data_b64"]), validate=True)
            with Image.open(io.BytesIO(data)) as img:
                rgb = np.asarray(img.convert("RGB"))
        except Exception:  # a broken picture is skipped, never fatal
            return
        est = msg.get("estimated_rad")
        self.viewer.set_image(rgb, est if isinstance(est, dict) else None)

    async def _pinger(self) -> None:
        while self.client is not None:
            await self.client.ping()
            await asyncio.sleep(1.0)

    async def _glove(self) -> None:
        from neuromanip.tele.glove import angles_by_name, glove_stream, read_glove_csv

        spec = str(self.glove)
        if spec.startswith("tcp:"):
            from neuromanip.tele.client import parse_address

            host, port = parse_address(spec[4:])
            async for sample in glove_stream(host, port, skip_bad=True):
                if self.client is not None:
                    await self.client.send_reference(angles_by_name(sample.angles_rad))
            return
        recording = read_glove_csv(spec)
        loop = asyncio.get_running_loop()
        while True:  # replay the recording in a loop
            start = loop.time()
            for i in range(recording.t_s.shape[0]):
                due = start + recording.t_s[i] - recording.t_s[0]
                await asyncio.sleep(max(0.0, due - loop.time()))
                if self.client is not None:
                    await self.client.send_reference(angles_by_name(recording.sample(i).angles_rad))
            await asyncio.sleep(0.5)

    def stop(self) -> None:
        self._stop = True

        def cancel_all() -> None:
            for task in asyncio.all_tasks(self.loop):
                task.cancel()

        if self._thread.is_alive():
            self.loop.call_soon_threadsafe(cancel_all)
            self._thread.join(5.0)
