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
from neuromanip.errors import UserError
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

HAND_FIELDS = tuple(f.name for f in dataclasses.fields(GraspHandConfig))
TACTILE_FIELDS = tuple(f.name for f in dataclasses.fields(TactileConfig))
OBS_DIM = 2 + N_SENSORS

_PHYSICS: dict[tuple[Any, ...], RawTrace] = {}
"""Noise-free traces by (hand, object, protocol, action, placement): MuJoCo is
deterministic, so each is simulated once per process and re-sensed with fresh noise."""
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
    placement offsets per object; 1 = the nominal placement only), ``reward``, and any
    field of ``GraspHandConfig`` or ``TactileConfig`` by name.

    The physics of each (object, protocol, action, placement) is simulated once per
    process (MuJoCo is deterministic) and re-read through the sensor model with noise
    from ``self.np_random`` at every step.
    """

    metadata: dict[str, Any] = {"render_modes": [], "render_fps": 7}  # noqa: RUF012

    def __init__(
        self,
        objects: Literal["train", "test", "all"] = "train",
        session_grasps: int = 60,
        placements: int = 1,
        reward: Literal["paper", "success"] = "paper",
        **options: Any,
    ) -> None:
        allowed = set(HAND_FIELDS) | set(TACTILE_FIELDS)
        unknown = sorted(set(options) - allowed)
        if unknown:
            raise UserError(
                f"Grasp-v0: unknown option(s) {', '.join(unknown)}; valid options are objects, "
                f"session_grasps, placements, reward, {', '.join(sorted(allowed))}"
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

    # --- physics (cached) --------------------------------------------------------------
    def _offset(self, placement: int) -> tuple[float, float, float]:
        if placement == 0:
            return (0.0, 0.0, 0.0)
        return self.hand.draw_offset(np.random.default_rng([7, placement]))

    def _trace(self, protocol: str, obj: int, placement: int, action: int = -1) -> RawTrace:
        spec = self.objects[obj]
        key = (self._key, config_hash(spec), protocol, action, placement)
        if key not in _PHYSICS:
            offset = self._offset(placement)
            if protocol == "curl":
                _PHYSICS[key] = self.hand.curl(spec, offset_m=offset)
            else:
                _PHYSICS[key] = self.hand.grasp(spec, action, offset_m=offset)
        return _PHYSICS[key]

    def _present(self) -> np.ndarray:
        """Draw the next object and placement; its curling experiment is the observation."""
        self._object = int(self.np_random.integers(len(self.objects)))
        self._placement = int(self.np_random.integers(self.placements))
        sensed = sense(
            self._trace("curl", self._object, self._placement), self.tactile, self.np_random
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
        obs = self._present()
        info["next_object"] = self.objects[self._object].name
        return obs, reward, False, truncated, info
