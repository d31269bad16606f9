"""``neuromanip/SMAHand-v0`` for many hands at once: ``SMAHandVectorEnv``, a native
Gymnasium vector env over one ``SMAHand`` of ``num_envs`` hands.

``gymnasium.make_vec("neuromanip/SMAHand-v0", num_envs=N)`` builds it. Each control step is
one compiled call for the whole batch (``envs.sma_hand_kernels.control_step``), so the
per-step Python cost is shared by all hands (``benchmarks/sma_env_speed.py``). Its
observations, rewards, flags and infos are those of Gymnasium's ``SyncVectorEnv`` over N
``SMAHandEnv`` given the same seeds and actions, bit for bit
(``tests/test_sma_env.py``): the hand's kernel is elementwise over hands, and each hand
draws its episode from its own generator exactly as ``SMAHandEnv.reset`` does (seed s
gives sub-env i the seed s + i, as ``SyncVectorEnv``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from neuromanip.envs.render import check_render_mode, render_metadata
from neuromanip.envs.sma_hand import DEG, as_actions, observation_space, render_camera
from neuromanip.envs.sma_hand_config import env_config
from neuromanip.envs.sma_hand_kernels import FusedHand
from neuromanip.envs.sma_hand_protocol import draw_episode
from neuromanip.envs.vector_seeding import SubEnvSeeds
from neuromanip.errors import UserError
from neuromanip.sim.sma.geometry import passive_pose_rad
from neuromanip.sim.sma.hand import SMAHand

if TYPE_CHECKING:
    from neuromanip.vision.camera import HandCamera

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]


def _mask_of(options: dict[str, Any] | None, num_envs: int) -> BoolArray:
    """``options["reset_mask"]`` checked as ``SyncVectorEnv`` checks it; all by default."""
    if not options or "reset_mask" not in options:
        return np.ones(num_envs, dtype=np.bool_)
    mask = options["reset_mask"]
    if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (num_envs,):
        raise ValueError(f"options['reset_mask'] must be a bool numpy array of shape ({num_envs},)")
    if not mask.any():
        raise ValueError("options['reset_mask'] must contain at least one True value")
    return mask


# SubEnvSeeds gives per-sub-env generators where VectorEnv has one (hence the ignore).
class SMAHandVectorEnv(SubEnvSeeds, VectorEnv[np.ndarray, np.ndarray, np.ndarray]):  # type: ignore[misc]
    """``num_envs`` SMA hands tracking references, stepped as one batch.

    Each sub-env is an ``SMAHandEnv`` (spaces, reward, truncation and info keys: see its
    docstring); the batched spaces are ``batch_space`` of the single ones. Observations
    are the true angles: ``observation="camera"`` is refused (one picture per hand per
    frame: use ``SyncVectorEnv`` over ``SMAHandEnv`` for that).

    ## Autoreset
    ``autoreset_mode``: ``NEXT_STEP`` (default, as ``SyncVectorEnv``): the step after a
    sub-env's episode ends resets it, ignoring its action, with reward 0 and the reset's
    info; ``SAME_STEP``: the ending step resets it and returns the last observation and
    info under ``final_obs`` / ``final_info``; ``DISABLED``: reset ended sub-envs with
    ``reset(options={"reset_mask": mask})``.

    ## Arguments
    ``num_envs``, ``render_mode`` (None or ``"rgb_array"``: one frame per sub-env),
    ``autoreset_mode`` and every field of ``SMAHandEnvConfig``.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        **render_metadata(0.02),
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **options: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise UserError(f"SMAHand vector env: num_envs={num_envs!r} must be an int >= 1")
        self.render_mode = check_render_mode("SMAHand", render_mode)
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            valid = ", ".join(repr(m.value) for m in AutoresetMode)
            raise UserError(f"SMAHand vector env: autoreset_mode must be one of {valid}") from None
        self.config = cfg = env_config(options)
        if cfg.observation != "true":
            raise UserError(
                "SMAHand vector env: observation='camera' is not batched; use "
                "gymnasium.make_vec(..., vectorization_mode='sync') for camera observations"
            )
        self.metadata = {
            **render_metadata(cfg.control_period_s),
            "autoreset_mode": self.autoreset_mode,
        }
        self.num_envs = n_env = num_envs
        self.hand = hand = SMAHand(cfg.hand, batch=n_env, ambient_c=cfg.ambient_c)
        hand.set_passive_pose(passive_pose_rad())  # the camera scene's pose; no dynamics
        self.n_actuators = n = hand.n_actuators
        self.limits_rad = hand.actuated_limits_rad
        self.single_action_space = spaces.Box(0.0, 1.0, (n,), dtype=np.float32)
        self.single_observation_space = observation_space(self.limits_rad, cfg.observe_duty)
        self.action_space = batch_space(self.single_action_space, n_env)
        self.observation_space = batch_space(self.single_observation_space, n_env)
        self._dim = int(self.single_observation_space.shape[0])
        self._fused = FusedHand(hand, cfg)
        self._rows = np.arange(n_env)
        self._init_seeds(n_env)
        self._k = np.zeros(n_env, dtype=np.int64)
        self._ticks = 0
        self._ambient = np.zeros((n_env, 0))  # (num_envs, ticks): each hand's ambient (C)
        self._segment_refs = np.zeros((n_env, 0, n))  # (num_envs, segments, n) (rad)
        self._segment_of_step = np.zeros(0, dtype=np.int64)  # the same for every hand
        self._error_sum = np.zeros(n_env)
        self._drive_s = np.zeros(n_env)
        self._autoreset = np.zeros(n_env, dtype=np.bool_)
        self._started = False
        self._camera: HandCamera | None = None
        draw_episode(cfg, self.limits_rad, np.random.default_rng(0))  # references in range

    # ------------------------------------------------------------------ episodes
    def _reset_hands(self, mask: BoolArray, seeds: list[int | None]) -> None:
        """New episodes for the hands of ``mask``, each drawn from its own generator."""
        for i in np.flatnonzero(mask).tolist():
            ep = draw_episode(self.config, self.limits_rad, self._rng(i, seeds[i]))
            if self._ticks == 0:
                self._ticks = ep.ticks
                self._segment_of_step = ep.segment_of_step
                self._ambient = np.zeros((self.num_envs, ep.ticks))
                shape = (self.num_envs, *ep.segment_reference_rad.shape)
                self._segment_refs = np.zeros(shape)
            self._ambient[i] = ep.ambient_c
            self._segment_refs[i] = ep.segment_reference_rad
        self._k[mask] = 0
        self._error_sum[mask] = 0.0
        self._drive_s[mask] = 0.0
        self._fused.drive[0][mask] = 0.0
        self.hand.reset(ambient_c=self._ambient[:, 0], mask=mask)

    def _references(self, k: NDArray[np.int64]) -> FloatArray:
        """Each hand's reference at its step ``k`` (rad), (num_envs, n)."""
        return self._segment_refs[self._rows, self._segment_of_step[np.minimum(k, self._ticks - 1)]]

    def _observe(self) -> np.ndarray:
        """The observations after a reset of every hand or a step (true angles)."""
        n = self.n_actuators
        obs = np.zeros((self.num_envs, self._dim), dtype=np.float32)
        obs[:, :n] = self.hand.angle_rad[:, :n]
        obs[:, n : 2 * n] = self._references(self._k)
        if self.config.observe_duty:
            obs[:, 2 * n :] = self._fused.drive[0]
        return obs

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """New episodes for every sub-env (or those of ``options["reset_mask"]``); ``seed``:
        None, an int s (sub-env i gets s + i) or one seed per sub-env."""
        n_env = self.num_envs
        seeds: list[int | None]
        if seed is None:
            seeds = [None] * n_env
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n_env)]
        else:
            seeds = list(seed)
        if len(seeds) != n_env:
            raise ValueError(f"{len(seeds)} seeds given for num_envs={n_env}")
        if options and set(options) - {"reset_mask"}:
            raise UserError(
                f"SMAHand vector env: reset takes only reset_mask; got {sorted(options)}"
            )
        mask = _mask_of(options, n_env)
        if not self._started and not mask.all():
            raise UserError("SMAHand vector env: the first reset must reset every sub-env")
        self._reset_hands(mask, seeds)
        self._started = True
        self._autoreset[mask] = False
        obs = self._observe()
        infos = {
            "abs_error_deg": np.zeros(n_env),
            "_abs_error_deg": mask.copy(),
            "ambient_c": np.where(mask, self._ambient[:, 0], 0.0),
            "_ambient_c": mask.copy(),
        }
        return obs, infos

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One control period of every sub-env, with autoreset as ``autoreset_mode``."""
        if not self._started:
            raise RuntimeError("SMAHand vector env: call reset() before step()")
        n_env, n = self.num_envs, self.n_actuators
        act = as_actions(actions)
        if act.size != n_env * n:
            raise ValueError(f"actions of shape {np.shape(actions)} are not in {self.action_space}")
        ended = self._autoreset
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and ended.any():
            raise RuntimeError(
                f"SMAHand vector env: sub-envs {np.flatnonzero(ended).tolist()} ended; reset "
                "them with reset(options={'reset_mask': mask}) (autoreset is disabled)"
            )
        out = self._fused.out
        ambient = self._ambient[self._rows, np.minimum(self._k, self._ticks - 1)]
        obs = np.empty((n_env, self._dim), dtype=np.float32)
        done = self._fused.step(
            act, self._k, self._ambient, self._segment_of_step, self._segment_refs, obs.reshape(-1)
        )
        if not done:
            raise ValueError(f"actions {actions!r} are not in {self.action_space} (NaN)")
        rewards, error = out[0].copy(), out[1].copy()
        self._error_sum += error
        self._drive_s += out[2]
        truncated = self._k >= self._ticks
        terminated = np.zeros(n_env, dtype=np.bool_)
        infos: dict[str, Any] = {
            "abs_error_deg": error / DEG,
            "_abs_error_deg": np.ones(n_env, dtype=np.bool_),
            "ambient_c": ambient,
            "_ambient_c": np.ones(n_env, dtype=np.bool_),
        }
        if mode == AutoresetMode.NEXT_STEP and ended.any():
            # their step above is discarded: a reset replaces every part of a hand's state
            self._reset_hands(ended, [None] * n_env)
            rewards[ended] = 0.0
            truncated[ended] = False
            infos["abs_error_deg"][ended] = 0.0
            infos["ambient_c"][ended] = self._ambient[ended, 0]
            obs[ended] = self._observe()[ended]
        final = self._final_info(truncated) if truncated.any() else None
        if mode == AutoresetMode.SAME_STEP and final is not None:
            final_obs = np.full(n_env, None, dtype=object)
            for i in np.flatnonzero(truncated):
                final_obs[i] = obs[i].copy()
            infos["final_obs"], infos["_final_obs"] = final_obs, truncated.copy()
            infos["final_info"] = {
                "abs_error_deg": np.where(truncated, infos["abs_error_deg"], 0.0),
                "_abs_error_deg": truncated.copy(),
                "ambient_c": np.where(truncated, ambient, 0.0),
                "_ambient_c": truncated.copy(),
                **final,
            }
            infos["_final_info"] = truncated.copy()
            self._reset_hands(truncated, [None] * n_env)
            obs[truncated] = self._observe()[truncated]
            infos["abs_error_deg"] = np.where(truncated, 0.0, infos["abs_error_deg"])
            infos["ambient_c"] = np.where(truncated, self._ambient[:, 0], infos["ambient_c"])
        elif final is not None:
            infos.update(final)
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, infos

    def _final_info(self, truncated: BoolArray) -> dict[str, Any]:
        """The end-of-episode info keys (``SMAHandEnv``'s), set where ``truncated``."""
        steps = np.maximum(self._k, 1)
        energy = self.hand.wires.energy_j.sum(axis=1)
        return {
            "mean_abs_error_deg": np.where(truncated, self._error_sum / steps / DEG, 0.0),
            "_mean_abs_error_deg": truncated.copy(),
            "energy_j": np.where(truncated, energy, 0.0),
            "_energy_j": truncated.copy(),
            "duty_s": np.where(truncated, self._drive_s, 0.0),
            "_duty_s": truncated.copy(),
        }

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame (height, width, 3), uint8, per sub-env; None without a mode."""
        if self.render_mode != "rgb_array":
            return None
        if self._camera is None:
            self._camera = render_camera(self.config)
        poses = self.hand.joint_angles_rad
        return tuple(np.asarray(self._camera.render(p), dtype=np.uint8) for p in poses)

    def close_extras(self, **kwargs: Any) -> None:
        """Release the renderer."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None
