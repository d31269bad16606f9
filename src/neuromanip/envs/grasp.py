"""Gymnasium environment over the grasp hand: ``neuromanip/Grasp-v0``.

The grasping task of Matsuoka 1995 (section 2.3) for standard RL libraries: the agent
sees an object's hardness features from a curling experiment and the hand's readings,
chooses one of the 8 grasp actions, and is rewarded by whether the object slips.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from neuromanip.config import config_hash
from neuromanip.envs.render import FRAME_PX, caption, check_render_mode
from neuromanip.errors import UserError
from neuromanip.sim.gl import check_gl_backend
from neuromanip.sim.grasp.hand import (
    CURL_SAMPLES,
    HOLD_SAMPLES,
    N_ACTIONS,
    GraspHand,
    GraspHandConfig,
    RawTrace,
    check_action,
    curl_features,
    sense,
    trial_slipped,
)
from neuromanip.sim.grasp.objects import TEST_OBJECTS, TRAINING_OBJECTS, ObjectSpec
from neuromanip.sim.grasp.tactile import COUNTS_MAX, N_SENSORS, TactileConfig

import mujoco  # isort: skip  (after the EGL choice made by neuromanip.sim.gl)

HAND_FIELDS = tuple(f.name for f in dataclasses.fields(GraspHandConfig))
TACTILE_FIELDS = tuple(f.name for f in dataclasses.fields(TactileConfig))
OBS_DIM = 2 + N_SENSORS

_PHYSICS: dict[tuple[Any, ...], RawTrace] = {}
"""Noise-free traces by (hand, object, protocol, action, placement): MuJoCo is
deterministic, so each is simulated once per process and re-sensed with fresh noise."""
_POSES: dict[tuple[Any, ...], tuple[np.ndarray, np.ndarray]] = {}
"""The hand's ``qpos`` and the fixture's ``mocap_pos`` at the end of each trace in
``_PHYSICS``, by the same key: what ``render`` shows."""
_HANDS: dict[str, GraspHand] = {}


def _hand(config: GraspHandConfig, tactile: TactileConfig) -> GraspHand:
    key = config_hash(config) + config_hash(tactile)
    if key not in _HANDS:
        _HANDS[key] = GraspHand(config, tactile)
    return _HANDS[key]


class GraspEnv(gym.Env[np.ndarray, np.int64]):
    """Choose a grasp for an object of unknown compliance (Matsuoka 1995, section 2.3).

    Each step is one grasp of one object; a session (episode) is ``session_grasps``
    grasps of objects drawn at random, as in the paper's training sessions.

    ## Action space
    ``Discrete(8)``: grasp action j drives all four motors to the cable travel at which
    the finger first touches the object plus ``SQUEEZE_M[j]`` (0.1, 0.15, 0.2, 0.3, 0.5,
    1, 2, 4 mm of cable), from a light touch to a crushing squeeze.

    ## Observation space, float32, shape (38,), every entry in [0, 1]
    | index | meaning |
    |-------|---------|
    | 0     | Δt of the object's curling experiment / 35 (samples of 1/7 s: finger slowed) |
    | 1     | maximum force reading of that experiment / 127 |
    | 2–37  | the 36 force sensors (7-bit counts / 127) at the end of its hold phase (t = 5 s) |

    ## Reward
    ``reward="paper"`` (default): r = −2 S + 1 with S = 1 if the object slipped (fell more
    than 5 mm in the 1.43 s after release) else 0 — the paper's r with a perfect slip
    detector. ``reward="success"``: +1 if the object neither slipped nor was crushed
    (compressed beyond its crush strain), −1 otherwise.

    ## Episode end
    Truncated after ``session_grasps`` (60) grasps; never terminated. ``info`` carries
    ``object``, ``stiffness_n_per_m``, and after a grasp ``slipped``, ``crushed``,
    ``grip_n`` (N) and ``fall_m`` (m).

    ## Arguments
    ``objects`` ("train", "test" or "all"), ``session_grasps``, ``placements`` (number of
    placement offsets per object; 1 = the nominal placement only), ``reward``,
    ``render_mode`` (None or ``"rgb_array"``), and any field of ``GraspHandConfig`` or
    ``TactileConfig`` by name.

    ## Rendering
    ``render_mode="rgb_array"``: ``render()`` returns a 480 × 480 RGB frame (uint8) from
    the hand model's front camera (MuJoCo's offscreen renderer): after ``reset`` the hand
    at the end of the presented object's curling experiment, after ``step`` the hand and
    object at the end of that grasp (a slipped object has fallen out of view), captioned
    with the object, the action and the outcome. ``render_fps`` is 2: two grasps a second
    of video.

    The physics of each (object, protocol, action, placement) is simulated once per
    process (MuJoCo is deterministic) and re-read through the sensor model with noise
    from ``self.np_random`` at every step.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 2}  # noqa: RUF012

    def __init__(
        self,
        objects: Literal["train", "test", "all"] = "train",
        session_grasps: int = 60,
        placements: int = 1,
        reward: Literal["paper", "success"] = "paper",
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        self.render_mode = check_render_mode("Grasp-v0", render_mode)
        allowed = set(HAND_FIELDS) | set(TACTILE_FIELDS)
        unknown = sorted(set(options) - allowed)
        if unknown:
            raise UserError(
                f"Grasp-v0: unknown option(s) {', '.join(unknown)}; valid options are objects, "
                f"session_grasps, placements, reward, render_mode, {', '.join(sorted(allowed))}"
            )
        choices = {
            "train": TRAINING_OBJECTS,
            "test": TEST_OBJECTS,
            "all": TRAINING_OBJECTS + TEST_OBJECTS,
        }
        if objects not in choices:
            raise UserError(
                f"Grasp-v0: objects={objects!r} is not allowed; choose 'train', 'test' or 'all'"
            )
        if reward not in ("paper", "success"):
            raise UserError(
                f"Grasp-v0: reward={reward!r} is not allowed; choose 'paper' or 'success'"
            )
        if not isinstance(session_grasps, int) or session_grasps < 1:
            raise UserError(f"Grasp-v0: session_grasps={session_grasps!r} must be an integer >= 1")
        if not isinstance(placements, int) or not 1 <= placements <= 100:
            raise UserError(f"Grasp-v0: placements={placements!r} must be an integer 1–100")
        self.objects: tuple[ObjectSpec, ...] = choices[objects]
        self.session_grasps = session_grasps
        self.placements = placements
        self.reward_mode = reward
        self.hand_config = GraspHandConfig(**{k: v for k, v in options.items() if k in HAND_FIELDS})
        self.tactile = TactileConfig(**{k: v for k, v in options.items() if k in TACTILE_FIELDS})
        self.hand = _hand(self.hand_config, self.tactile)
        self._key = config_hash(self.hand_config) + config_hash(self.tactile)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(OBS_DIM,), dtype=np.float32)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._object = 0
        self._placement = 0
        self._grasps = 0
        self._shown: tuple[tuple[Any, ...], list[str]] | None = None
        self._renderer: Any = None
        self._render_data: Any = None

    # --- physics (cached) --------------------------------------------------------------
    def _offset(self, placement: int) -> tuple[float, float, float]:
        if placement == 0:
            return (0.0, 0.0, 0.0)
        return self.hand.draw_offset(np.random.default_rng([7, placement]))

    def _trace_key(self, protocol: str, obj: int, placement: int, action: int) -> tuple[Any, ...]:
        return (self._key, config_hash(self.objects[obj]), protocol, action, placement)

    def _trace(self, protocol: str, obj: int, placement: int, action: int = -1) -> RawTrace:
        spec = self.objects[obj]
        key = self._trace_key(protocol, obj, placement, action)
        if key not in _PHYSICS:
            offset = self._offset(placement)
            if protocol == "curl":
                _PHYSICS[key] = self.hand.curl(spec, offset_m=offset)
            else:
                _PHYSICS[key] = self.hand.grasp(spec, action, offset_m=offset)
            _POSES[key] = (self.hand.data.qpos.copy(), self.hand.data.mocap_pos.copy())
        return _PHYSICS[key]

    def _present(self) -> np.ndarray:
        """Draw the next object and placement; its curling experiment is the observation."""
        self._object = int(self.np_random.integers(len(self.objects)))
        self._placement = int(self.np_random.integers(self.placements))
        sensed = sense(
            self._trace("curl", self._object, self._placement), self.tactile, self.np_random
        )
        name = self.objects[self._object].name
        self._shown = (
            self._trace_key("curl", self._object, self._placement, -1),
            [f"{name}: curling experiment"],
        )
        features = curl_features(sensed)
        end_of_hold = CURL_SAMPLES + HOLD_SAMPLES
        obs = np.concatenate(
            [
                [features.delta_t_units / end_of_hold, features.max_force_counts / COUNTS_MAX],
                sensed.counts[end_of_hold] / COUNTS_MAX,
            ]
        )
        return np.clip(obs, 0.0, 1.0).astype(np.float32)

    def _info(self) -> dict[str, Any]:
        spec = self.objects[self._object]
        return {"object": spec.name, "stiffness_n_per_m": spec.stiffness_n_per_m}

    # --- gymnasium API -----------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a session: the first object, observed through its curling experiment."""
        super().reset(seed=seed)
        self._grasps = 0
        obs = self._present()
        return obs, self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Grasp the presented object with ``action``; then present the next object."""
        a = check_action(
            int(action) if isinstance(action, np.ndarray) and action.ndim == 0 else action
        )
        trace = self._trace("grasp", self._object, self._placement, a)
        spec = self.objects[self._object]
        release = int(trace.release_sample or 0)
        slipped = trial_slipped(trace, self.hand_config)
        crushed = bool(
            trace.compression_m.max() > spec.crush_strain * self.hand_config.object_radius_m
        )
        if self.reward_mode == "paper":
            reward = -2.0 * float(slipped) + 1.0
        else:
            reward = 1.0 if not (slipped or crushed) else -1.0
        info = {
            **self._info(),
            "slipped": slipped,
            "crushed": crushed,
            "grip_n": float(trace.grip_n[release - 1]),
            "fall_m": float(trace.object_m[release, 2] - trace.object_m[-1, 2]),
        }
        self._grasps += 1
        truncated = self._grasps >= self.session_grasps
        grasped = self._trace_key("grasp", self._object, self._placement, a)
        obs = self._present()
        outcome = "slipped" if slipped else "held"
        self._shown = (
            grasped,
            [f"{spec.name}: grasp {a}", f"{outcome}{', crushed' if crushed else ''}"],
        )
        info["next_object"] = self.objects[self._object].name
        return obs, reward, False, truncated, info

    def render(self) -> np.ndarray | None:
        """An RGB frame (480, 480, 3), uint8, of the last grasp (or, after ``reset``, of the
        presented object's curling experiment) from the front camera; None without a mode."""
        if self.render_mode != "rgb_array":
            return None
        model = self.hand.model
        if self._renderer is None:
            check_gl_backend()
            self._renderer = mujoco.Renderer(model, height=FRAME_PX, width=FRAME_PX)
            self._render_data = mujoco.MjData(model)
        data = self._render_data
        lines: list[str] = []
        if self._shown is not None:
            key, lines = self._shown
            data.qpos[:], data.mocap_pos[:] = _POSES[key]
        mujoco.mj_forward(model, data)
        self._renderer.update_scene(data, camera="front")
        frame = np.asarray(self._renderer.render(), dtype=np.uint8)
        return caption(frame, lines, color=(255, 255, 255))

    def close(self) -> None:
        """Release the renderer (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
            self._render_data = None
