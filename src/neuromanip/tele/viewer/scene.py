"""The browser viewer's scene and panels (seed 002, section 8 and Fig. 19): the hand drawn
from its Denavit–Hartenberg model in a three.js scene driven from Python by viser.
``pip install 'neuromanip[viewer]'``; viser is imported only when a ``HandViewer`` opens.

Scene (``tele.viewer.geometry``)
    The palm (a translucent box) and every DH link as a capsule, with a sphere at every
    joint, red like the camera scene's markers. The measured hand is drawn solid, the
    reference hand as a translucent ghost; the DH frames (0 … 5 of every digit) can be
    shown. The user orbits, pans and zooms freely ("wander in full three-dimensional
    space"). The planar reaching arm (``sim.planar_arm``) and the grasp hand of seed 000
    can be shown beside the hand.

Panels
    Connection (server, rate, latency, clients), the camera picture and its estimated
    angles, reference vs measured angle of a chosen joint, the wire temperatures, and one
    slider per degree of freedom (deg) that sends a ``reference`` for that joint (the
    master device; ``--glove`` streams a sensor glove instead).
"""

from __future__ import annotations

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
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.sim.planar_arm import forward_kinematics as arm_kinematics
from neuromanip.sim.sma.dh import DHHand
from neuromanip.sim.sma.hand import DIGITS, JOINT_NAMES, HandConfig
from neuromanip.sim.sma.mjcf import GREEN_PAINT, passive_pose_rad
from neuromanip.tele.viewer.drawn import MARKER_RGB as MARKER_RGB
from neuromanip.tele.viewer.drawn import DrawnHand
from neuromanip.tele.viewer.geometry import (
    HandSkeleton,
    cylinder_mesh,
    sphere_mesh,
    wxyz_from_matrix,
)

log = logging.getLogger(__name__)
FloatArray = NDArray[np.float64]
ReferenceCallback = Callable[[dict[str, float]], None]

HAND_RGB = tuple(int(255 * c) for c in GREEN_PAINT)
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
        self.hand = DrawnHand(
            self.server, "measured", self.skeleton, HAND_RGB, None, self.measured_rad
        )
        self.ghost = DrawnHand(
            self.server, "reference", self.skeleton, GHOST_RGB, 0.3, self.reference_rad
        )
        # The planar reaching arm (x–y plane, y up) stood up in the world's x–z plane.
        self.arm_config = arm
        self.arm_lengths = arm.link_lengths_m
        cyl_v, cyl_f = cylinder_mesh()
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
        cyl_v, cyl_f = cylinder_mesh()
        sph_v, sph_f = sphere_mesh()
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
