"""Gymnasium environment over the MuJoCo arm: ``neuromanip/ReachPlanarMuJoCo-v0``.

The same task as ``neuromanip/ReachPlanar-v0`` (spaces, reward, episode length, info
keys, and, for a given seed, the same start poses and goals) on the dynamic arm of
``neuromanip.sim.mujoco_arm``, so that a policy trained on the fast simulator can be
evaluated on this one (the paper's transfer to a realistic simulation).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from neuromanip.envs.reach import observation_space
from neuromanip.envs.render import check_render_mode, render_metadata
from neuromanip.errors import UserError
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.sim.mujoco_arm import MuJoCoArm, MuJoCoArmConfig

ARM_FIELDS = tuple(f.name for f in dataclasses.fields(ArmConfig))
MUJOCO_FIELDS = tuple(f.name for f in dataclasses.fields(MuJoCoArmConfig))


def split_options(n_joints: int, options: dict[str, Any]) -> tuple[ArmConfig, MuJoCoArmConfig]:
    """Route keyword options to ``ArmConfig`` or ``MuJoCoArmConfig`` by field name.

    An unknown name raises ``UserError`` listing the valid ones.
    """
    allowed = (set(ARM_FIELDS) | set(MUJOCO_FIELDS)) - {"n_joints"}
    unknown = sorted(set(options) - allowed)
    if unknown:
        valid = ", ".join(sorted(allowed))
        raise UserError(
            f"ReachPlanarMuJoCo: unknown option(s) {', '.join(unknown)}; valid options are "
            f"n_joints, render_mode, {valid}"
        )
    arm = ArmConfig(n_joints=n_joints, **{k: v for k, v in options.items() if k in ARM_FIELDS})
    mj = MuJoCoArmConfig(**{k: v for k, v in options.items() if k in MUJOCO_FIELDS})
    return arm, mj


class ReachPlanarMuJoCoEnv(gym.Env[np.ndarray, np.ndarray]):
    """Planar n-joint arm in MuJoCo reaching a random goal (Feldotto et al. 2022, sec. 3).

    The arm moves in MuJoCo's vertical x–z plane under gravity (9.81 m/s² along −z),
    driven by position servos with PID gains (see ``neuromanip.sim.mujoco_arm``); 25
    physics steps of 2 ms make one 50 ms control cycle.

    ## Action space
    ``MultiDiscrete([3] * n)``; per joint:

    | value | meaning                                         |
    |-------|-------------------------------------------------|
    | 0     | move the servo set-point by −0.05 rad (one step) |
    | 1     | hold the set-point                              |
    | 2     | move the set-point by +0.05 rad                 |

    ## Observation space (Eq. 1), float32, shape (2n + 2,)
    ``[sin θ1, cos θ1, …, sin θn, cos θn, x*, y*]``: actual joint angles from ``qpos``
    (rad, relative, measured from the vertical) and the goal (m; the planar y is
    MuJoCo's z). The same box as ``ReachPlanar-v0``.

    ## Reward
    ``(1 / (|p̂ − p*| + 1))²`` every step, p̂ the fingertip site and p* the goal (m).

    ## Episode end
    Truncated after 60 control steps of 50 ms; never terminated early. ``info`` carries
    ``distance_m`` and, at the end, ``is_success`` (final reward ≥ 0.9).

    ## Arguments
    ``n_joints`` (2–7), ``render_mode`` (None or ``"rgb_array"``), and any field of
    ``ArmConfig`` or ``MuJoCoArmConfig`` by name.
    """

    # render_fps: one frame per 50 ms control cycle (the default control_dt_s; an instance's
    # own control_dt_s sets its metadata). Not a ClassVar: gymnasium.Env declares metadata
    # as an instance attribute (mypy would object).
    metadata: dict[str, Any] = render_metadata(0.05)

    def __init__(self, n_joints: int = 3, render_mode: str | None = None, **options: Any) -> None:
        self.render_mode = check_render_mode("ReachPlanarMuJoCo", render_mode)
        self.config, self.mj_config = split_options(n_joints, options)
        self.metadata = render_metadata(self.config.control_dt_s)
        self.arm = MuJoCoArm(self.config, self.mj_config)
        self.observation_space = observation_space(self.config)
        self.action_space = spaces.MultiDiscrete([3] * n_joints)
        self._renderer: Any = None

    def _obs(self) -> np.ndarray:
        return self.arm.observe().astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at the noisy home pose with a new goal drawn from ``self.np_random``.

        The draws are those of ``ReachPlanarEnv.reset``: the same seed, the same goals.
        """
        super().reset(seed=seed)
        self.arm.reset(self.np_random)
        return self._obs(), {"distance_m": self.arm.distance_m()}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply one action for one 50 ms control cycle (25 MuJoCo steps)."""
        act = np.asarray(action, dtype=np.int64).reshape(self.config.n_joints)
        if not self.action_space.contains(act):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        reward = self.arm.step(act)
        truncated = self.arm.steps >= self.config.max_steps
        info: dict[str, Any] = {"distance_m": self.arm.distance_m()}
        if truncated:
            info["is_success"] = reward >= self.config.success_reward
        return self._obs(), reward, False, truncated, info

    def render(self) -> np.ndarray | None:
        """An RGB frame (height, width, 3), uint8, from the side camera; None otherwise."""
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = self.arm.renderer()
        self._renderer.update_scene(self.arm.data, camera="side")
        return np.asarray(self._renderer.render(), dtype=np.uint8)

    def close(self) -> None:
        """Release the renderer (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


Policy = Callable[[np.ndarray], np.ndarray]


def evaluate_on_mujoco(
    policy: Policy,
    n_joints: int = 3,
    episodes: int = 300,
    seed: int = 0,
    *,
    env_factory: Callable[..., gym.Env[Any, Any]] | None = None,
    **options: Any,
) -> dict[str, float]:
    """Run ``policy`` (observation -> ``MultiDiscrete`` action) on the MuJoCo arm.

    ``episodes`` full episodes of ``ReachPlanarMuJoCoEnv(n_joints, **options)``; the first
    reset is seeded with ``seed`` and later ones continue its generator, as the
    validation test does. Returns ``success_rate`` (fraction of episodes whose final
    reward ≥ 0.9), ``mean_final_distance_m`` (m) and ``episodes``. ``env_factory``
    (default ``ReachPlanarMuJoCoEnv``) runs the same episodes on another reaching env,
    e.g. ``ReachPlanarEnv`` for the fast simulator's figure on the same goals.
    """
    if not (isinstance(episodes, int) and episodes >= 1):
        raise UserError(f"episodes: {episodes!r} is not allowed; use an integer >= 1")
    env = (env_factory or ReachPlanarMuJoCoEnv)(n_joints=n_joints, **options)
    successes = 0
    distances: list[float] = []
    try:
        for episode in range(episodes):
            obs, info = env.reset(seed=seed if episode == 0 else None)
            truncated = terminated = False
            while not (truncated or terminated):
                action = np.asarray(policy(obs), dtype=np.int64)
                obs, _, terminated, truncated, info = env.step(action)
            successes += bool(info.get("is_success", False))
            distances.append(float(info["distance_m"]))
    finally:
        env.close()
    return {
        "success_rate": successes / episodes,
        "mean_final_distance_m": float(np.mean(distances)),
        "episodes": float(episodes),
    }
