"""The native vector env of ``neuromanip/ReachPlanar-v0``: built by ``gymnasium.make_vec``,
equal bit for bit to Gymnasium's ``SyncVectorEnv`` of single envs (observations, rewards,
flags and infos, over episode boundaries, in every autoreset mode), seeded per sub-env.

Gymnasium 1.4 ships no checker for vector envs (``gymnasium.utils.env_checker`` takes only
``gymnasium.Env``), so the checks its ``check_env`` makes of a single env are made here for
the vector env: spaces hold what it returns, seeded resets are deterministic, returned
arrays are not reused, and Gymnasium's vector wrappers run on it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import batch_space

import neuromanip.envs  # noqa: F401  (registers the ids)
from neuromanip.envs.reach import ReachPlanarEnv
from neuromanip.envs.reach_vector import ReachPlanarVectorEnv
from neuromanip.errors import UserError

ENV_ID = "neuromanip/ReachPlanar-v0"


def pair(
    num_envs: int, mode: AutoresetMode, **kwargs: object
) -> tuple[ReachPlanarVectorEnv, SyncVectorEnv]:
    native = gym.make_vec(
        ENV_ID, num_envs, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs
    )
    sync = gym.make_vec(
        ENV_ID, num_envs, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode},
        **kwargs,
    )  # fmt: skip
    assert isinstance(native, ReachPlanarVectorEnv) and isinstance(sync, SyncVectorEnv)
    return native, sync


def test_make_vec_builds_the_native_env_with_batched_spaces() -> None:
    env = gym.make_vec(ENV_ID, num_envs=6, n_joints=4)  # the default mode: vector_entry_point
    assert isinstance(env, ReachPlanarVectorEnv) and env.num_envs == 6
    single = ReachPlanarEnv(4)
    assert env.single_observation_space == single.observation_space
    assert env.single_action_space == single.action_space
    assert env.observation_space == batch_space(single.observation_space, 6)
    assert env.action_space == batch_space(single.action_space, 6)
    assert env.observation_space.shape == (6, 10) and env.action_space.shape == (6, 4)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.metadata["render_fps"] == 20.0 and env.metadata["render_modes"] == ["rgb_array"]
    assert env.spec is not None and env.spec.id == ENV_ID
    env.close()


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("joints", [2, 3])
def test_equal_to_sync_vector_env_over_episode_boundaries(mode: AutoresetMode, joints: int) -> None:
    native, sync = pair(4, mode, n_joints=joints)
    assert native.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"] == mode
    seeds = [5, 9, 2, 11]
    assert data_equivalence(native.reset(seed=seeds), sync.reset(seed=seeds), exact=True)
    rng = np.random.default_rng(joints)
    ends = 0
    for _ in range(2 * 61 + 10):  # two episode ends and their autoresets, part of a third
        actions = rng.integers(0, 3, size=(4, joints))
        out_native, out_sync = native.step(actions), sync.step(actions)
        assert data_equivalence(out_native, out_sync, exact=True)
        obs, rewards, terminated, truncated, infos = out_native
        assert native.observation_space.contains(obs)
        assert rewards.dtype == np.float64 and rewards.shape == (4,)
        assert terminated.dtype == truncated.dtype == np.bool_ and not terminated.any()
        ends += int(truncated.all())
        if truncated.any():
            assert "is_success" in (
                infos if mode == AutoresetMode.NEXT_STEP else infos["final_info"]
            )
    assert ends == 2
    # The reset pulls its randomness from each sub-env's own generator: also after autoresets.
    assert data_equivalence(native.reset(), sync.reset(), exact=True)


def test_the_step_after_an_episode_end_resets_with_reward_zero() -> None:
    env = ReachPlanarVectorEnv(3, n_joints=2)
    env.reset(seed=0)
    hold = np.ones((3, 2), dtype=np.int64)
    for step in range(1, 61):
        _, rewards, _, truncated, infos = env.step(hold)
        assert truncated.all() == (step == 60) and (rewards > 0).all()
    assert infos["_is_success"].all()
    np.testing.assert_array_equal(infos["is_success"], rewards >= env.config.success_reward)
    obs, rewards, _, truncated, infos = env.step(np.zeros((3, 2), dtype=np.int64))  # ignored
    np.testing.assert_array_equal(rewards, 0.0)
    assert not truncated.any() and "is_success" not in infos
    fresh = ReachPlanarEnv(2)  # sub-env 1 was seeded 0 + 1; its second episode is that env's
    fresh.reset(seed=1)
    np.testing.assert_array_equal(obs[1], fresh.reset()[0])
    assert (env.arm.steps == 0).all()


def test_partial_reset_with_autoreset_disabled() -> None:
    native, sync = pair(3, AutoresetMode.DISABLED)
    assert data_equivalence(native.reset(seed=4), sync.reset(seed=4), exact=True)
    rng = np.random.default_rng(0)
    for _ in range(60):
        actions = rng.integers(0, 3, size=(3, 3))
        assert data_equivalence(native.step(actions), sync.step(actions), exact=True)
    with pytest.raises(RuntimeError, match="reset_mask"):
        native.step(actions)
    mask = np.array([True, False, True])
    assert data_equivalence(
        native.reset(options={"reset_mask": mask}),
        sync.reset(options={"reset_mask": mask.copy()}),
        exact=True,
    )
    with pytest.raises(RuntimeError, match=r"\[1\]"):  # sub-env 1 still waits for its reset
        native.step(actions)
    mask = np.array([False, True, False])
    native.reset(options={"reset_mask": mask})
    sync.reset(options={"reset_mask": mask.copy()})
    for _ in range(5):
        actions = rng.integers(0, 3, size=(3, 3))
        assert data_equivalence(native.step(actions), sync.step(actions), exact=True)
    with pytest.raises(ValueError, match="at least one True"):
        native.reset(options={"reset_mask": np.zeros(3, dtype=np.bool_)})
    with pytest.raises(TypeError, match="dtype"):
        native.reset(options={"reset_mask": np.ones(3, dtype=np.int64)})


def test_seeding_per_sub_env() -> None:
    env = ReachPlanarVectorEnv(3)
    first = env.reset(seed=21)[0]
    np.testing.assert_array_equal(env.reset(seed=21)[0], first)
    assert env.np_random_seed == (21, 22, 23)
    for i in range(3):
        np.testing.assert_array_equal(first[i], ReachPlanarEnv().reset(seed=21 + i)[0])
    mixed = env.reset(seed=[22, None, 21])[0]
    np.testing.assert_array_equal(mixed[0], first[1])
    np.testing.assert_array_equal(mixed[2], first[0])
    assert env.np_random_seed[0] == 22 and env.np_random_seed[1] == 22  # None: continued
    unseeded = ReachPlanarVectorEnv(2)
    assert not np.array_equal(*unseeded.reset()[0])  # each sub-env its own generator
    with pytest.raises(ValueError, match="num_envs=3"):
        env.reset(seed=[1, 2])


def test_returned_arrays_are_not_reused_and_actions_are_checked() -> None:
    env = ReachPlanarVectorEnv(2, n_joints=2)
    obs0, _ = env.reset(seed=0)
    obs1, rew1, _, _, info1 = env.step(np.array([[2, 2], [0, 0]]))
    obs2, rew2, _, _, info2 = env.step(np.array([[2, 2], [0, 0]]))
    assert obs0 is not obs1 and obs1 is not obs2 and rew1 is not rew2
    assert not np.array_equal(obs1, obs2) and not np.array_equal(rew1, rew2)
    assert info1["distance_m"] is not info2["distance_m"]
    with pytest.raises(ValueError, match="not in"):
        env.step(np.array([[3, 1], [1, 1]]))
    with pytest.raises(ValueError, match="not in"):
        env.step(np.array([1, 1]))
    with pytest.raises(UserError, match="autoreset_mode"):
        ReachPlanarVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(UserError, match="num_envs"):
        ReachPlanarVectorEnv(0)
    with pytest.raises(UserError, match="render_mode"):
        ReachPlanarVectorEnv(2, render_mode="human")


def test_gymnasium_vector_wrappers_and_render() -> None:
    env = gym.wrappers.vector.RecordEpisodeStatistics(
        gym.make_vec(ENV_ID, num_envs=3, render_mode="rgb_array")
    )
    env.reset(seed=0)
    for _ in range(60):
        _, _, _, truncated, infos = env.step(env.action_space.sample())
    assert truncated.all()
    np.testing.assert_array_equal(infos["episode"]["l"], 60)
    frames = env.render()
    assert frames is not None and len(frames) == 3
    assert all(f.shape == (480, 480, 3) and f.dtype == np.uint8 for f in frames)
    assert not np.array_equal(frames[0], frames[1])  # different goals and poses
    assert ReachPlanarVectorEnv(2).render() is None
    env.close()
