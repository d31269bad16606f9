"""Gymnasium environment over the planar arm: ``neuromanip/ReachPlanar-v0``."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from neuromanip.envs.render import check_render_mode, planar_arm_frame, render_metadata
from neuromanip.sim.planar_arm import ArmConfig, PlanarArmBatch


def observation_space(config: ArmConfig) -> spaces.Box:
    """Eq. 1 observation box: sin/cos in [−1, 1], goal coordinates within the reach (m)."""
    n = config.n_joints
    high = np.concatenate([np.ones(2 * n), np.full(2, config.reach_m)]).astype(np.float32)
    return spaces.Box(-high, high, dtype=np.float32)


class ReachPlanarEnv(gym.Env[np.ndarray, np.ndarray]):
    """Planar n-joint arm reaching a random goal (Feldotto et al. 2022, section 3).

    ## Action space
    ``MultiDiscrete([3] * n)``; per joint:

    | value | meaning                                   |
    |-------|-------------------------------------------|
    | 0     | move the set-point by −0.05 rad (one step) |
    | 1     | hold the set-point                        |
    | 2     | move the set-point by +0.05 rad           |

    ## Observation space (Eq. 1), float32, shape (2n + 2,)
    ``[sin θ1, cos θ1, …, sin θn, cos θn, x*, y*]``: actual joint angles (rad, relative,
    measured from the vertical) and the goal position (m, base frame, y up).

    ## Reward
    ``(1 / (|p̂ − p*| + 1))²`` every step, p̂ the fingertip and p* the goal (m).

    ## Episode end
    Truncated after 60 control steps of 50 ms; never terminated early. ``info`` carries
    ``distance_m`` and, at the end, ``is_success`` (final reward ≥ 0.9).

    ## Rendering
    ``render_mode="rgb_array"``: ``render()`` returns a 480 × 480 RGB frame (uint8) drawn
    with OpenCV: links, joints, fingertip, the goal and its success radius
    (``envs.render.planar_arm_frame``), one frame per control step (20 fps).

    ## Arguments
    ``n_joints`` (2–7), ``render_mode`` (None or ``"rgb_array"``), and any field of
    ``ArmConfig`` by name.

    A vector form over the same batched simulator: ``gymnasium.make_vec(
    "neuromanip/ReachPlanar-v0", num_envs=N)`` (``envs.reach_vector.ReachPlanarVectorEnv``).
    """

    # render_fps: one frame per 50 ms control cycle; an instance's own control_dt_s sets
    # its metadata. Not a ClassVar: gymnasium.Env declares metadata per instance.
    metadata: dict[str, Any] = render_metadata(0.05)

    def __init__(self, n_joints: int = 3, render_mode: str | None = None, **arm: Any) -> None:
        self.render_mode = check_render_mode("ReachPlanar", render_mode)
        self.config = ArmConfig(n_joints=n_joints, **arm)
        self.metadata = render_metadata(self.config.control_dt_s)
        self.arm = PlanarArmBatch(self.config, batch=1)
        self.observation_space = observation_space(self.config)
        self.action_space = spaces.MultiDiscrete([3] * n_joints)

    def _obs(self) -> np.ndarray:
        return self.arm.observe()[0].astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at the noisy home pose with a new goal drawn from ``self.np_random``."""
        super().reset(seed=seed)
        self.arm.reset(self.np_random)
        return self._obs(), {"distance_m": float(self.arm.distance_m()[0])}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply one action for one 50 ms control cycle."""
        act = np.asarray(action, dtype=np.int64).reshape(1, self.config.n_joints)
        if not self.action_space.contains(act[0]):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        reward = float(self.arm.step(act)[0])
        distance = float(self.arm.distance_m()[0])
        truncated = bool(self.arm.steps[0] >= self.config.max_steps)
        info: dict[str, Any] = {"distance_m": distance}
        if truncated:
            info["is_success"] = reward >= self.config.success_reward
        return self._obs(), reward, False, truncated, info

    def render(self) -> np.ndarray | None:
        """An RGB frame (480, 480, 3), uint8, of the arm and its goal; None without a mode."""
        if self.render_mode != "rgb_array":
            return None
        step = f"step {int(self.arm.steps[0])}/{self.config.max_steps}"
        distance = f"distance {float(self.arm.distance_m()[0]):.3f} m"
        return planar_arm_frame(
            self.config, self.arm.angle_rad[0], self.arm.goal_m[0], text=[step, distance]
        )


class FlattenReachActions(gym.ActionWrapper[np.ndarray, int, np.ndarray]):
    """Flatten ``MultiDiscrete([3] * n)`` to ``Discrete(3 ** n)`` (for SB3's DQN).

    Flat index a = Σ_i a_i · 3^i, joint 1 the least significant digit.
    """

    def __init__(self, env: gym.Env[np.ndarray, np.ndarray]) -> None:
        super().__init__(env)
        space = env.action_space
        assert isinstance(space, spaces.MultiDiscrete)
        self.nvec = np.asarray(space.nvec, dtype=np.int64)
        self.action_space = spaces.Discrete(int(np.prod(self.nvec)))  # type: ignore[assignment]

    def action(self, action: int) -> np.ndarray:
        """Flat index -> one digit per joint."""
        digits = np.zeros(self.nvec.size, dtype=np.int64)
        rest = int(action)
        for i, base in enumerate(self.nvec):
            digits[i] = rest % base
            rest //= base
        return digits


def arm_config_of(env: gym.Env[Any, Any]) -> ArmConfig:
    """The ``ArmConfig`` of a (possibly wrapped) reaching environment."""
    config = getattr(env.unwrapped, "config", None)
    if not isinstance(config, ArmConfig):
        raise TypeError("not a neuromanip reaching environment")
    return dataclasses.replace(config)
