"""Gymnasium environment over the SMA hand (seed 002): ``neuromanip/SMAHand-v0``.

The seed's control problem for RL: drive the Flexinol wires of ``neuromanip.sim.sma.hand``
by PWM duty at the 50 Hz control rate so that the pulled joints follow a reference
protocol (Fig. 11's staircase by default) while the ambient temperature drifts. The same
task the seed's PWM controller solves (``control.pwm``; ``envs.sma_hand_pwm.PWMPolicy``
drives it through this env). Many hands at once: ``envs.sma_hand_batch``
(``gymnasium.make_vec("neuromanip/SMAHand-v0", num_envs=N)``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from neuromanip.envs.render import check_render_mode, render_metadata
from neuromanip.envs.sma_hand_config import SMAHandEnvConfig, env_config
from neuromanip.envs.sma_hand_kernels import FusedHand
from neuromanip.envs.sma_hand_protocol import Episode, draw_episode
from neuromanip.errors import UserError
from neuromanip.sim.sma.geometry import SceneConfig, passive_pose_rad
from neuromanip.sim.sma.hand import SMAHand

if TYPE_CHECKING:
    from neuromanip.vision.camera import HandCamera
    from neuromanip.vision.feedback import CameraAngles, CameraMeasure

FloatArray = NDArray[np.float64]
DEG = math.pi / 180.0


def observation_space(limits_rad: FloatArray, observe_duty: bool) -> spaces.Box:
    """[θ (rad) within the pulled joints' limits, θ* (rad) likewise, D (0–1) if observed]."""
    lo, hi = limits_rad[:, 0], limits_rad[:, 1]
    n = lo.size
    low = np.concatenate([lo, lo] + ([np.zeros(n)] if observe_duty else []))
    high = np.concatenate([hi, hi] + ([np.ones(n)] if observe_duty else []))
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


def as_actions(action: Any) -> NDArray[np.floating[Any]]:
    """``action`` as a flat float32 or float64 array, without a copy where it is one (the
    kernel reads either; float32 widens to float64 exactly)."""
    if type(action) is np.ndarray and action.dtype in (np.float32, np.float64):
        return action if action.ndim == 1 else action.reshape(-1)
    return np.asarray(action, dtype=np.float64).reshape(-1)


def render_camera(config: SMAHandEnvConfig) -> HandCamera:
    """The camera scene of ``sim.sma.mjcf`` at the render size (MuJoCo offscreen)."""
    from neuromanip.vision.camera import HandCamera

    scene = SceneConfig(width_px=config.render_width_px, height_px=config.render_height_px)
    return HandCamera(scene, hand=config.hand)


class SMAHandEnv(gym.Env[np.ndarray, np.ndarray]):
    """Track joint references with the SMA hand's wires (seed 002, sections 2 and 5).

    Eight driven freedoms by default (``HandConfig.actuators``: MCP and distal unit of each
    long finger); n = number of driven wires. Physics at 1 kHz (``SMAHand``: Joule heating,
    convection, Liang–Rogers phase kinetics with hysteresis, tendons and joints), one env
    step per control period (20 ms = 20 physics steps).

    ## Action space
    ``Box(0, 1, (n,), float32)``: the PWM duty of each wire for the next control period
    (values outside [0, 1] are clipped; NaN is refused).

    ## Observation space, float32, shape (2n,) or (3n,)

    | index | observation | unit | range |
    |-------|-------------|------|-------|
    | 0 … n−1 | angle of each wire's pulled joint (MCP or DIP) | rad | its limits (0–100°) |
    | n … 2n−1 | reference of each joint for the next step | rad | the same |
    | 2n … 3n−1 | last duty of each wire (only with ``observe_duty``) | – | 0 – 1 |

    The angles are the simulator's (``observation="true"``) or the camera's.
    ``observation="camera"``: the angles are read by the seed's camera
    (``vision.feedback.CameraAngles``: MuJoCo render, image model, segmentation, marker
    fit) at ``camera_rate_hz`` frames per second; a joint the picture misses keeps its last
    reading (before the first, the rest pose), as ``control.pwm.run_control`` does. Slow:
    a render per frame.

    ## Rewards

    | term | value | unit |
    |------|-------|------|
    | tracking | −(1/n) Σ_i abs(θ_i − θ*_i), at the end of the step, θ* the step's reference | rad |
    | drive (optional) | −``energy_weight`` · Σ_i D_i · Δt, Δt = 0.02 s | reward per duty·s |

    ``info``: ``abs_error_deg`` (the tracking term in deg, positive), ``ambient_c``; at the
    end of the episode also ``mean_abs_error_deg`` (over its steps), ``energy_j``
    (electrical energy the wires drew, J) and ``duty_s`` (Σ D Δt over wires and steps).

    ## Starting state
    The rest pose with cold wires (fully martensitic) at the episode's starting ambient.

    ## Episode end
    Truncated when the protocol ends (Fig. 11 default: 8 s rest + 9 × 4 s = 2200 steps);
    never terminated.

    ## Arguments
    ``render_mode`` (None or ``"rgb_array"``) and every field of ``SMAHandEnvConfig``:
    ``observation`` ("true" | "camera"), ``protocol`` ("staircase" | "random"),
    ``desired_deg``, ``step_s``, ``rest_s``, ``repeats``, ``ambient_c``, ``ambient_end_c``
    and ``drift_s`` (the SMA study's drift: ``ambient_c=15, ambient_end_c=35``),
    ``ambient_jitter_c``, ``energy_weight``, ``observe_duty``, ``hand`` (a ``HandConfig``).

    ## Rendering
    ``render_mode="rgb_array"``: the hand posed in the camera scene of ``sim.sma.mjcf``,
    rendered by MuJoCo offscreen (``render_width_px`` × ``render_height_px``, 320 × 240),
    one frame per step (50 fps).
    """

    # Not a ClassVar: gymnasium.Env declares metadata per instance (mypy would object).
    metadata: dict[str, Any] = render_metadata(0.02)

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        self.render_mode = check_render_mode("SMAHand", render_mode)
        self.config = cfg = env_config(options)
        self.metadata = render_metadata(cfg.control_period_s)
        self.hand = hand = SMAHand(cfg.hand, batch=1, ambient_c=cfg.ambient_c)
        hand.set_passive_pose(passive_pose_rad())  # the camera scene's pose; no dynamics
        self.n_actuators = n = hand.n_actuators
        self.limits_rad = hand.actuated_limits_rad
        self.action_space = spaces.Box(0.0, 1.0, (n,), dtype=np.float32)
        self.observation_space = observation_space(self.limits_rad, cfg.observe_duty)
        self._dim = int(self.observation_space.shape[0])
        self._low = self.observation_space.low[:n].astype(np.float64)
        self._high = self.observation_space.high[:n].astype(np.float64)
        self._fused = FusedHand(hand, cfg)
        self._episode: Episode | None = None
        self._k = self._ticks = 0
        self._step = np.zeros(1, dtype=np.int64)  # the kernel's copy of _k
        self._tables = (np.zeros((1, 1)), np.zeros(1, dtype=np.int64), np.zeros((1, 1, n)))
        self._error_sum = 0.0
        self._drive_s = 0.0
        self._sensor: CameraAngles | None = None
        self._measure: CameraMeasure | None = None
        self._held = np.zeros((1, n))
        self._camera: HandCamera | None = None
        draw_episode(cfg, self.limits_rad, np.random.default_rng(0))  # references in range

    # ------------------------------------------------------------------ state views
    @property
    def measured_angles_rad(self) -> FloatArray:
        """The angles the last observation shows, in float64 (rad), (n,); a copy."""
        if self._measure is not None:
            return self._held[0].copy()
        return self.hand.angle_rad[0, : self.n_actuators].copy()

    @property
    def reference_rad(self) -> FloatArray:
        """The reference of the next step (rad), (n,); a copy."""
        ep = self._need_episode()
        return ep.reference_rad[min(self._k, ep.ticks - 1)].copy()

    @property
    def segment_start(self) -> bool:
        """True when the next step is the first of a protocol segment (a new reference)."""
        ep = self._need_episode()
        return ep.segment_start(self._k)

    @property
    def episode(self) -> Episode:
        """The current episode's references and ambient per step."""
        return self._need_episode()

    def _need_episode(self) -> Episode:
        if self._episode is None:
            raise gym.error.ResetNeeded("SMAHand: call reset() before stepping")
        return self._episode

    # ------------------------------------------------------------------ camera
    def _camera_angles(self, t_s: float) -> FloatArray:
        """Camera-measured angles (rad, (1, n)), unseen joints held; also kept in _held."""
        assert self._measure is not None
        seen = self._measure(self.hand.actuated_angles_rad, t_s)
        self._held = np.where(np.isnan(seen), self._held, seen)
        return self._held

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Rest pose, cold wires; a new episode drawn from ``self.np_random``."""
        super().reset(seed=seed)
        if options:
            raise UserError(f"SMAHand: reset takes no options; got {sorted(options)}")
        ep = draw_episode(self.config, self.limits_rad, self.np_random)
        self._episode, self._k, self._error_sum, self._drive_s = ep, 0, 0.0, 0.0
        self._ticks = ep.ticks
        self._step[0] = 0
        # the kernel's per-hand tables, as views: (1, ticks), (1, segments, n)
        self._tables = (ep.ambient_c[None, :], ep.segment_of_step, ep.segment_reference_rad[None])
        self.hand.reset(ambient_c=float(ep.ambient_c[0]))
        self._fused.drive[0] = 0.0
        n = self.n_actuators
        obs = np.zeros(self._dim, dtype=np.float32)
        angles = self.hand.angle_rad[:, :n]
        if self.config.observation == "camera":
            from neuromanip.vision.feedback import CameraAngles, CameraMeasure

            if self._sensor is None:
                self._sensor = CameraAngles()
            self._sensor.rng = np.random.default_rng(int(self.np_random.integers(2**63)))
            self._measure = CameraMeasure(
                self.hand, self._sensor, rate_hz=self.config.camera_rate_hz
            )
            self._held = angles.copy()
            angles = self._camera_angles(0.0)
        obs[:n] = np.clip(angles[0], self._low, self._high)
        obs[n : 2 * n] = ep.reference_rad[0]
        return obs, {"abs_error_deg": 0.0, "ambient_c": float(ep.ambient_c[0])}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold the duties ``action`` for one control period."""
        ep = self._episode
        if ep is None:
            raise gym.error.ResetNeeded("SMAHand: call reset() before stepping")
        k = self._k
        if k >= self._ticks:
            raise gym.error.ResetNeeded("SMAHand: the episode is over; call reset()")
        act = as_actions(action)
        if act.size != self.n_actuators:
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        out = self._fused.out
        obs = np.empty(self._dim, dtype=np.float32)
        ambient, segment_of_step, segment_refs = self._tables
        done = self._fused.step(act, self._step, ambient, segment_of_step, segment_refs, obs)
        if not done:
            raise ValueError(f"action {action!r} is not in {self.action_space} (NaN)")
        self._k = k = k + 1
        error = float(out[1, 0])
        self._error_sum += error
        self._drive_s += float(out[2, 0])
        if self._measure is not None:
            t_s = float(ep.time_s[k]) if k < self._ticks else ep.end_time_s
            obs[: self.n_actuators] = np.clip(self._camera_angles(t_s)[0], self._low, self._high)
        info = {"abs_error_deg": error / DEG, "ambient_c": float(ep.ambient_c[k - 1])}
        truncated = k >= self._ticks
        if truncated:
            info["mean_abs_error_deg"] = self._error_sum / k / DEG
            info["energy_j"] = float(self.hand.wires.energy_j.sum())
            info["duty_s"] = self._drive_s
        return obs, float(out[0, 0]), False, truncated, info

    def render(self) -> np.ndarray | None:
        """An RGB frame (height, width, 3), uint8, of the posed hand; None without a mode."""
        if self.render_mode != "rgb_array":
            return None
        if self._camera is None:
            self._camera = render_camera(self.config)
        return np.asarray(self._camera.render(self.hand.joint_angles_rad[0]), dtype=np.uint8)

    def close(self) -> None:
        """Release the renderers (safe to call twice)."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None
        if self._sensor is not None:
            self._sensor.close()
            self._sensor = None
            self._measure = None
