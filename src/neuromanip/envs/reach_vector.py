"""``neuromanip/ReachPlanar-v0`` as a native Gymnasium vector env over ``PlanarArmBatch``.

``gymnasium.make_vec("neuromanip/ReachPlanar-v0", num_envs=N)`` (or with
``vectorization_mode="vector_entry_point"``) builds ``ReachPlanarVectorEnv``: N arms
stepped as one batch, with the observations, rewards, flags and infos of Gymnasium's
``SyncVectorEnv`` over N ``ReachPlanarEnv`` given the same seeds and actions, bit for bit
(``tests/test_reach_vector_env.py``), at a fraction of the cost per step
(``benchmarks/reach_vector_env.py``).

Seeding is per sub-env as in ``SyncVectorEnv``: ``reset(seed=s)`` seeds sub-env i with
s + i, a list gives one seed (or None) per sub-env, and later resets continue each
sub-env's own generator; each sub-env draws its start pose and goal exactly as
``ReachPlanarEnv.reset`` does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from neuromanip.envs.reach import observation_space
from neuromanip.envs.render import check_render_mode, planar_arm_frame, render_metadata
from neuromanip.envs.vector_seeding import SubEnvSeeds
from neuromanip.errors import UserError
from neuromanip.sim.planar_arm import ArmConfig, PlanarArmBatch

BoolArray = NDArray[np.bool_]


def _autoreset_mode(mode: str | AutoresetMode) -> AutoresetMode:
    try:
        return mode if isinstance(mode, AutoresetMode) else AutoresetMode(mode)
    except ValueError:
        valid = ", ".join(repr(m.value) for m in AutoresetMode)
        raise UserError(
            f"ReachPlanar vector env: autoreset_mode={mode!r} is not known; choose {valid}"
        ) from None


def _check_mask(mask: Any, num_envs: int) -> BoolArray:
    """``options["reset_mask"]``, checked as ``SyncVectorEnv`` checks it."""
    if not isinstance(mask, np.ndarray):
        raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
    if mask.shape != (num_envs,):
        raise ValueError(
            f"`options['reset_mask']` must have shape `({num_envs},)`, got {mask.shape}"
        )
    if mask.dtype != np.bool_:
        raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
    if not mask.any():
        raise ValueError("`options['reset_mask']` must contain at least one True value")
    return mask


# SubEnvSeeds gives per-sub-env generators where VectorEnv has one (hence the ignore).
class ReachPlanarVectorEnv(SubEnvSeeds, VectorEnv[np.ndarray, np.ndarray, np.ndarray]):  # type: ignore[misc]
    """``num_envs`` planar arms reaching random goals, stepped as one batch.

    Each sub-env is a ``ReachPlanarEnv`` (same spaces, reward, 60-step truncation and info
    keys ``distance_m`` and ``is_success``); the batched spaces are Gymnasium's
    ``batch_space`` of the single ones: observations ``Box`` (num_envs, 2n + 2) float32,
    actions ``MultiDiscrete`` (num_envs, n).

    ## Autoreset
    ``autoreset_mode`` (``metadata["autoreset_mode"]``): ``AutoresetMode.NEXT_STEP``
    (default, as ``SyncVectorEnv``): the step after a sub-env's episode ends resets it,
    ignoring its action, with reward 0 and the reset's info; ``SAME_STEP``: the ending
    step resets it at once and returns the last observation and info under
    ``final_obs`` and ``final_info``; ``DISABLED``: the caller resets ended sub-envs with
    ``reset(options={"reset_mask": mask})`` (accepted in every mode).

    ## Arguments
    ``num_envs``, ``n_joints`` (2–7), ``render_mode`` (None or ``"rgb_array"``: ``render``
    returns one frame per sub-env), ``autoreset_mode``, and any field of ``ArmConfig``.
    Actions are checked as a whole batch: every entry must be 0, 1 or 2.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        **render_metadata(0.05),
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        n_joints: int = 3,
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **arm: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise UserError(f"ReachPlanar vector env: num_envs={num_envs!r} must be an int >= 1")
        self.render_mode = check_render_mode("ReachPlanar", render_mode)
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.config = ArmConfig(n_joints=n_joints, **arm)
        self.metadata = {
            **render_metadata(self.config.control_dt_s),
            "autoreset_mode": self.autoreset_mode,
        }
        self.num_envs = num_envs
        self.arm = PlanarArmBatch(self.config, batch=num_envs)
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = spaces.MultiDiscrete([3] * n_joints)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._init_seeds(num_envs)
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)
        self._one = np.zeros(num_envs, dtype=np.bool_)  # a one-sub-env mask, kept clear

    def _reset_arms(self, envs: NDArray[np.intp], seeds: list[int | None]) -> None:
        """Reset each sub-env of ``envs`` from its own generator, one by one: the draws of
        ``ReachPlanarEnv.reset`` (``PlanarArmBatch.reset`` of one arm)."""
        one = self._one
        for i in envs.tolist():
            one[i] = True
            self.arm.reset(self._rng(i, seeds[i]), mask=one)
            one[i] = False

    # --- gymnasium API -----------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every sub-env (or those of ``options["reset_mask"]``): noisy home pose and a
        new goal from each sub-env's generator. ``seed``: None, an int s (sub-env i gets
        s + i) or one seed per sub-env."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(
                f"If seeds are passed as a list the length must match num_envs={n} but got "
                f"length={len(seeds)}."
            )
        if options is not None and "reset_mask" in options:
            mask = _check_mask(options["reset_mask"], n)
        else:
            mask = np.ones(n, dtype=np.bool_)
        self._reset_arms(np.flatnonzero(mask), seeds)
        self._autoreset[mask] = False
        distance = np.where(mask, self.arm.distance_m(), 0.0)
        infos = {"distance_m": distance, "_distance_m": mask.copy()}
        return self.arm.observe().astype(np.float32), infos

    def _check_actions(self, actions: Any) -> NDArray[np.int64]:
        act = np.asarray(actions, dtype=np.int64)
        shape = (self.num_envs, self.config.n_joints)
        if act.shape != shape or act.min() < 0 or act.max() > 2:
            raise ValueError(f"actions {actions!r} are not in {self.action_space}")
        return act

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One 50 ms control cycle of every sub-env, with autoreset as ``autoreset_mode``."""
        act = self._check_actions(actions)
        ended = self._autoreset
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and ended.any():
            raise RuntimeError(
                "ReachPlanar vector env: sub-envs "
                f"{np.flatnonzero(ended).tolist()} ended; reset them with "
                "reset(options={'reset_mask': mask}) before stepping (autoreset is disabled)"
            )
        rewards = self.arm.step(act)
        idle: list[int | None] = [None] * self.num_envs
        if mode == AutoresetMode.NEXT_STEP and ended.any():
            # Their step above is discarded: a reset replaces every part of an arm's state.
            self._reset_arms(np.flatnonzero(ended), idle)
            rewards[ended] = 0.0
        truncated = self.arm.steps >= self.config.max_steps
        terminated = np.zeros(self.num_envs, dtype=np.bool_)
        distance = self.arm.distance_m()
        obs = self.arm.observe().astype(np.float32)
        success = truncated & (rewards >= self.config.success_reward)
        infos: dict[str, Any] = {
            "distance_m": distance,
            "_distance_m": np.ones(self.num_envs, dtype=np.bool_),
        }
        if mode == AutoresetMode.SAME_STEP and truncated.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(truncated):
                final_obs[i] = obs[i].copy()
            infos["final_obs"], infos["_final_obs"] = final_obs, truncated.copy()
            infos["final_info"] = {
                "distance_m": np.where(truncated, distance, 0.0),
                "_distance_m": truncated.copy(),
                "is_success": success,
                "_is_success": truncated.copy(),
            }
            infos["_final_info"] = truncated.copy()
            self._reset_arms(np.flatnonzero(truncated), idle)
            obs = self.arm.observe().astype(np.float32)
            infos["distance_m"] = self.arm.distance_m()
        elif truncated.any():
            infos["is_success"], infos["_is_success"] = success, truncated.copy()
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame (480, 480, 3), uint8, per sub-env; None without a render mode."""
        if self.render_mode != "rgb_array":
            return None
        return tuple(
            planar_arm_frame(self.config, self.arm.angle_rad[i], self.arm.goal_m[i])
            for i in range(self.num_envs)
        )
