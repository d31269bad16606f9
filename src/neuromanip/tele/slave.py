"""The slave device (seed 002, Fig. 2): the SMA hand simulation, its controller and the
camera, advanced in real time by the server.

Joints and references
    The reference is a full 20-DOF pose (rad, ``JOINT_NAMES`` order), clipped to the joint
    limits. The wire-pulled joints (``SMAHand.pulled_joint_index``: the knuckle and distal
    knuckle of each long finger) are driven by the controller; the middle knuckle a distal
    wire drags along follows by the hand's rubber coupling and is not separately
    controllable (its reference is kept and shown, never tracked); the passive joints (the
    sideways joints and the thumb) take their reference pose at once
    (``SMAHand.set_passive_pose``: "they hold their pose"). The initial reference is the
    camera scene's pose (``sma_hand_mjcf.passive_pose_rad``: fingers fanned, thumb a little
    flexed, flexions 0).

The controller (``--controller pwm|pi``)
    Anything with the ``DutyController`` interface: ``duty(reference_rad, measured_rad,
    ambient_c=..., dt_s=...)`` for the pulled joints (n_actuators,) → PWM duty 0–1, called
    every ``1/control_hz`` s (the seed's 50 Hz controller over the 1 kHz wire model).
    ``make_controller`` gives the seed's two-duty PWM controller with its generalised
    networks (``tele.controller.PWMDutyController`` over ``control.pwm.PWMController``;
    the default) or ``PIDutyController``, a baseline: feed-forward hold duty plus PI on the
    angle error, with anti-windup.

The measured angles (``--feedback truth|camera``)
    What the controller is given as the pulled joints' angles: the simulator's (``truth``)
    or the camera's (``camera``: rendered, segmented, read from the markers, one control
    period late, missing markers held; ``tele.feedback``). ``state`` messages carry the
    hand's true pose as ``measured_rad`` and what the controller saw as ``feedback_rad``.
    While the camera measures, the undriven joints stay in the camera scene's pose.

The camera pictures (optional)
    ``CameraFeed`` renders the posed hand with ``vision.camera.HandCamera`` (needs headless
    GL: MUJOCO_GL=egl or osmesa) and estimates the flexion angles from the red markers
    (``vision.angles.estimate_joint_angles``), in one worker thread that owns the GL context,
    for the viewers (``image`` messages at ``camera_hz``).
"""

from __future__ import annotations

import base64
import contextlib
import dataclasses
import io
import math
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from neuromanip.config import Knobs, knob
from neuromanip.control.pwm.config import MoveScheme, PWMConfig
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import JOINT_NAMES, SMAHand
from neuromanip.sim.sma.mjcf import passive_pose_rad
from neuromanip.tele.config import PWMAdapterConfig, check_controller_kind
from neuromanip.tele.config import SlaveConfig as SlaveConfig
from neuromanip.tele.controller import PWMDutyController
from neuromanip.tele.feedback import Feedback, open_feedback

FloatArray = NDArray[np.float64]


class DutyController(Protocol):
    """What the slave needs from an SMA controller."""

    name: str

    def reset(self) -> None:
        """Forget internal state (integrators, learned corrections may stay)."""

    def duty(
        self,
        reference_rad: FloatArray,
        measured_rad: FloatArray,
        *,
        ambient_c: float,
        dt_s: float,
    ) -> FloatArray:
        """PWM duty 0–1 per wire, (n_actuators,), for the pulled joints' reference and
        measured angles (rad, (n_actuators,)); called every ``dt_s`` s."""


@dataclasses.dataclass(frozen=True)
class PIConfig(Knobs):
    """Gains of the PI baseline controller: the best RMSE of a small grid (kp 0.5–4, ki
    0.3–2, hold duties 0.2–0.42 / 0.3–0.7) on steps 30/60/90/20/45/0 deg, 4 s each, of the
    default hand at 20 °C (16.5 deg RMS, mostly the wires' ~1 s heating lag)."""

    limit_rad: float = knob(
        math.radians(100.0), "upper limit of the pulled joints (rad)", range=(1e-3, math.pi)
    )
    hold_duty_zero: float = knob(
        0.35, "feed-forward duty near the rest pose (0-1)", range=(0.0, 1.0)
    )
    hold_duty_limit: float = knob(
        0.70, "feed-forward duty at the joint limit (0-1)", range=(0.0, 1.0)
    )
    kp_per_rad: float = knob(1.0, "proportional gain (duty per rad of error)", range=(0.0, 100.0))
    ki_per_rad_s: float = knob(1.0, "integral gain (duty per rad s)", range=(0.0, 100.0))
    off_below_rad: float = knob(math.radians(1.0), "reference below which the wire is off (rad)")


class PIDutyController:
    """Baseline SMA controller (``--controller pi``): u = u_ff(ref) + k_p e + k_i ∫e,
    clipped to [0, 1].

    u_ff interpolates the duty that holds a wire between the rest pose and the joint
    limit (the seed's "hold" duty ratio, Fig. 8–9); the integral is frozen while the
    output saturates in the error's direction (anti-windup); a reference at the rest pose
    switches the wire off so it cools back to the rest equilibrium.
    """

    name = "pi (baseline)"

    def __init__(self, n_actuators: int, config: PIConfig | None = None) -> None:
        self.config = config or PIConfig()
        self.integral = np.zeros(n_actuators)

    def reset(self) -> None:
        self.integral[:] = 0.0

    def duty(
        self,
        reference_rad: FloatArray,
        measured_rad: FloatArray,
        *,
        ambient_c: float,
        dt_s: float,
    ) -> FloatArray:
        cfg = self.config
        ref = np.asarray(reference_rad, dtype=np.float64)
        error = ref - np.asarray(measured_rad, dtype=np.float64)
        feed = cfg.hold_duty_zero + (cfg.hold_duty_limit - cfg.hold_duty_zero) * ref / cfg.limit_rad
        raw = feed + cfg.kp_per_rad * error + cfg.ki_per_rad_s * self.integral
        # anti-windup: integrate unless the output is saturated in the error's direction
        grow = ~(((raw >= 1.0) & (error > 0)) | ((raw <= 0.0) & (error < 0)))
        self.integral = np.where(grow, self.integral + error * dt_s, self.integral)
        out = np.clip(raw, 0.0, 1.0)
        off = ref < cfg.off_below_rad
        self.integral[off] = 0.0
        return np.where(off, 0.0, out)


def make_controller(
    hand: SMAHand,
    kind: str = "pwm",
    *,
    control_hz: float = 50.0,
    state_path: str | None = None,
    adapter: PWMAdapterConfig | None = None,
    noisy_sensor: bool = False,
    move_scheme: MoveScheme = "timed",
) -> DutyController:
    """The slave's controller: ``"pwm"``, the seed's two-duty PWM controller (its prior
    networks, or those of an SMA-study checkpoint at ``state_path``; ``noisy_sensor``: with
    ``control.pwm.NOISY_SENSOR``'s settings, for camera angles; ``move_scheme``: the
    prior's PWMConfig.move_scheme, a checkpoint keeps its own), or ``"pi"``, the
    ``PIDutyController`` baseline."""
    if check_controller_kind(kind) == "pi":
        if state_path is not None:
            raise UserError("--controller-state is only used with --controller pwm")
        return PIDutyController(
            hand.n_actuators, PIConfig(limit_rad=float(hand.actuated_limits_rad[0, 1]))
        )
    return PWMDutyController(
        hand,
        control_hz=control_hz,
        adapter=adapter,
        config=None if state_path is not None else PWMConfig(move_scheme=move_scheme),
        state_path=state_path,
        noisy_sensor=noisy_sensor,
    )


class SlaveHand:
    """One simulated SMA hand under a controller; the server advances it in real time."""

    def __init__(
        self, config: SlaveConfig | None = None, controller: DutyController | None = None
    ) -> None:
        self.config = cfg = config or SlaveConfig()
        self.hand = SMAHand(cfg.hand, batch=1, ambient_c=cfg.ambient_c)
        self.controller = (
            controller
            if controller is not None
            else make_controller(
                self.hand,
                cfg.controller,
                control_hz=cfg.control_hz,
                state_path=cfg.controller_state,
                adapter=cfg.adapter,
                noisy_sensor=cfg.feedback == "camera",
                move_scheme=cfg.move_scheme,
            )
        )
        self._warm_up()
        self.feedback: Feedback = open_feedback(
            cfg.feedback, self.hand, seed=cfg.camera_seed, wait=cfg.camera_wait
        )
        self.limits_rad = cfg.hand.limits_rad()
        undriven = np.ones(20, dtype=bool)
        undriven[self.hand.pulled_joint_index] = False
        undriven[self.hand.follower_joint_index[self.hand.follower_joint_index >= 0]] = False
        self._undriven = undriven
        self.dt_s = cfg.hand.wire.dt_s
        self.steps_per_control = max(1, round(1.0 / (cfg.control_hz * self.dt_s)))
        self.pulled = self.hand.pulled_joint_index
        self.reference_rad = np.clip(
            passive_pose_rad(), self.limits_rad[:, 0], self.limits_rad[:, 1]
        )
        self._apply_passive()
        self.duty = np.zeros(self.hand.n_actuators)
        self.ambient_c = cfg.ambient_c
        self.steps = 0

    def _warm_up(self) -> None:
        """Run the first step of a scratch hand and the controller's networks once, so that
        loading the compiled wire kernels (numba's disk cache, or compiling them after the
        source changed) and torch's first call happen here, not in the server's loop."""
        scratch = SMAHand(self.config.hand, batch=1, ambient_c=self.config.ambient_c)
        scratch.step(np.zeros((1, scratch.n_actuators)), self.config.ambient_c)
        warm = getattr(self.controller, "warm_up", None)
        if callable(warm):
            warm()

    @property
    def time_s(self) -> float:
        """Simulated time (s)."""
        return self.steps * self.dt_s

    def set_reference(self, angles_rad: Mapping[int, float]) -> None:
        """Update the reference of some joints (index → rad), clipped to the limits; the
        passive joints move there at once."""
        if not angles_rad:
            return
        idx = np.fromiter(angles_rad.keys(), dtype=np.int64, count=len(angles_rad))
        val = np.fromiter(angles_rad.values(), dtype=np.float64, count=len(angles_rad))
        val = np.clip(val, self.limits_rad[idx, 0], self.limits_rad[idx, 1])
        # the passive pose is re-set only when an undriven joint's reference changed
        passive_changed = bool(np.any(self._undriven[idx] & (self.reference_rad[idx] != val)))
        self.reference_rad[idx] = val
        if passive_changed:
            self._apply_passive()

    def _apply_passive(self) -> None:
        """The undriven joints take their reference, or the camera scene's pose while the
        camera measures (``feedback.pinned_pose_rad``)."""
        pose = self.reference_rad
        pinned = self.feedback.pinned_pose_rad
        if pinned is not None:
            pose = np.where(self._undriven, pinned, pose)
        self.hand.set_passive_pose(pose)

    def steps_until(self, time_s: float) -> int:
        """Steps from now to simulated ``time_s``, at most ``max_catch_up_s`` worth (≥ 0)."""
        target = math.floor(time_s / self.dt_s + 1e-9)
        cap = round(self.config.max_catch_up_s / self.dt_s)
        return max(0, min(target - self.steps, cap))

    def advance_to(self, time_s: float) -> int:
        """Step the hand up to simulated ``time_s`` (at most ``max_catch_up_s`` at once);
        returns the steps run."""
        n = self.steps_until(time_s)
        self.advance_steps(n)
        return n

    def advance_steps(self, n: int) -> None:
        """Step the hand ``n`` times (``dt_s`` each); the controller runs every
        ``steps_per_control`` steps."""
        for _ in range(n):
            if self.steps % self.steps_per_control == 0:
                self.duty = np.asarray(
                    self.controller.duty(
                        self.reference_rad[self.pulled],
                        self.feedback.measure(self.hand),
                        ambient_c=self.ambient_c,
                        dt_s=self.steps_per_control * self.dt_s,
                    ),
                    dtype=np.float64,
                )
            self.hand.step(self.duty[None, :], self.ambient_c)
            self.steps += 1

    def skip_to(self, time_s: float) -> None:
        """Move the clock to ``time_s`` without simulating (after a stall)."""
        self.steps = max(self.steps, math.floor(time_s / self.dt_s + 1e-9))

    def measured_rad(self) -> FloatArray:
        """All 20 joint angles of the simulated hand (rad)."""
        return self.hand.joint_angles_rad[0]

    def snapshot(self) -> dict[str, Any]:
        """The state fields of a ``state`` message (plain lists and floats)."""
        return {
            "t_s": round(self.time_s, 6),
            "reference_rad": [round(float(v), 7) for v in self.reference_rad],
            "measured_rad": [round(float(v), 7) for v in self.measured_rad()],
            "duty": [round(float(v), 5) for v in self.duty],
            "temperature_c": [round(float(v), 4) for v in self.hand.wires.temperature_c[0]],
            "ambient_c": self.ambient_c,
            "feedback": self.feedback.mode,
            "feedback_rad": (
                None
                if self.feedback.last_rad is None
                else [round(float(v), 7) for v in self.feedback.last_rad]
            ),
            "feedback_frames": self.feedback.frames,
            "feedback_missing": self.feedback.missing,
            "feedback_late": self.feedback.late,
        }

    def describe(self) -> dict[str, Any]:
        """The hand's layout for the ``welcome`` message."""
        return {
            "joint_names": list(JOINT_NAMES),
            "actuators": list(self.hand.actuator_names),
            "pulled_joints": [JOINT_NAMES[i] for i in self.pulled],
            "limits_rad": self.limits_rad.tolist(),
            "control_hz": self.config.control_hz,
            "controller": getattr(self.controller, "name", type(self.controller).__name__),
            "feedback": self.feedback.status,
        }

    def close(self) -> None:
        """Free the feedback camera (if any)."""
        self.feedback.close()


class CameraFeed:
    """Renders the slave hand and estimates its angles, in one worker thread (the GL
    context must stay on the thread that made it). ``UserError`` if GL is unavailable."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="tele-camera")
        try:
            self._camera = self._pool.submit(self._open).result()
        except BaseException:
            self._pool.shutdown(wait=False)
            raise

    @staticmethod
    def _open() -> Any:
        from neuromanip.vision.camera import HandCamera

        return HandCamera()

    def _capture(self, angles_rad: FloatArray, t_s: float) -> dict[str, Any]:
        from PIL import Image

        from neuromanip.vision.angles.estimator import estimate_joint_angles

        image = self._camera.capture(np.asarray(angles_rad, dtype=np.float64))
        buf = io.BytesIO()
        Image.fromarray(image).save(buf, format="PNG")
        estimated = estimate_joint_angles(image)
        return {
            "type": "image",
            "t_s": round(t_s, 6),
            "format": "png",
            "width": int(image.shape[1]),
            "height": int(image.shape[0]),
            "data_b64": base64.b64encode(buf.getvalue()).decode("ascii"),
            "estimated_rad": {
                k: (None if v is None else round(float(v), 6)) for k, v in estimated.items()
            },
        }

    def submit(self, angles_rad: FloatArray, t_s: float) -> Any:
        """A future for the ``image`` message of the hand at ``angles_rad``."""
        return self._pool.submit(self._capture, np.array(angles_rad), t_s)

    def close(self) -> None:
        def _close() -> None:
            self._camera.close()

        with contextlib.suppress(Exception):  # a GL context that may already be gone
            self._pool.submit(_close).result(timeout=5)
        self._pool.shutdown(wait=False)


def open_camera() -> tuple[CameraFeed | None, str]:
    """A ``CameraFeed`` and "ok", or None and why not."""
    try:
        return CameraFeed(), "ok"
    except (UserError, ImportError, RuntimeError) as exc:
        return None, f"camera unavailable: {exc}"
