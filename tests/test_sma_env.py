"""neuromanip/SMAHand-v0: Gymnasium's checker, the physics of the hand bit for bit, the
reward's known answers, determinism under a seed, the PWM controller through the env equal
to run_control, the vector env equal to SyncVectorEnv, rendering and the camera mode."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import neuromanip  # noqa: F401  (registers the ids)
from neuromanip.control.pwm import PWMConfig, PWMController, run_control, staircase
from neuromanip.envs.sma_hand import SMAHandEnv
from neuromanip.envs.sma_hand_batch import SMAHandVectorEnv
from neuromanip.envs.sma_hand_config import SMAHandEnvConfig
from neuromanip.envs.sma_hand_kernels import pack_constants, unpack_constants
from neuromanip.envs.sma_hand_pwm import PWMPolicy
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import HandConfig, SMAHand

ENV_ID = "neuromanip/SMAHand-v0"
# a short protocol: 0.1 s rest, then 30, 60 deg for 0.2 s each (5 + 10 + 10 = 25 steps)
SHORT = {"rest_s": 0.1, "step_s": 0.2, "desired_deg": (30.0, 60.0)}
RANDOM = {"protocol": "random", "random_steps": 2, "ambient_jitter_c": 5.0, **SHORT}


def _rollout(env: SMAHandEnv, seed: int, steps: int) -> list[tuple[object, ...]]:
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    out: list[tuple[object, ...]] = [(obs, info)]
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(rng.uniform(0, 1, 8).astype(np.float32))
        out.append((obs, reward, term, trunc, info))
        if trunc:
            obs, info = env.reset()
            out.append((obs, info))
    return out


def test_check_env_is_clean_with_rendering() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array", **SHORT)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    env.close()
    assert [str(w.message) for w in caught] == []


def test_spaces_and_episode_length_of_fig11() -> None:
    env = gym.make(ENV_ID)
    assert env.action_space == gym.spaces.Box(0.0, 1.0, (8,), np.float32)
    assert env.observation_space.shape == (16,)
    assert env.observation_space.high[0] == np.float32(math.radians(100.0))
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and not obs.any()  # rest pose, reference 0 (the rest)
    # Fig. 11: 8 s rest + 9 x 4 s at 50 Hz
    assert env.unwrapped.episode.ticks == 2200
    steps = 0
    truncated = False
    while not truncated:
        obs, _, terminated, truncated, info = env.step(np.zeros(8, np.float32))
        assert not terminated
        steps += 1
    assert steps == 2200
    # duty 0 from the cold rest: the joints never move, the last reference is 90 deg
    assert info["mean_abs_error_deg"] == pytest.approx(
        (400 * 0 + 200 * sum(range(10, 100, 10))) / 2200, abs=1e-9
    )
    assert info["energy_j"] == 0.0 and info["duty_s"] == 0.0
    np.testing.assert_array_equal(obs[8:], np.float32(math.radians(90.0)))


def test_reward_known_answers() -> None:
    env = SMAHandEnv(rest_s=0.04, step_s=0.1, desired_deg=(10.0,), energy_weight=2.0)
    env.reset(seed=0)
    # rest with the wires off: no error, no drive
    _, reward, _, _, info = env.step(np.zeros(8, np.float32))
    assert reward == 0.0 and info["abs_error_deg"] == 0.0
    env.step(np.zeros(8, np.float32))
    # reference 10 deg, joints still at 0, duty 0.25 on every wire for 20 ms
    _, reward, _, _, info = env.step(np.full(8, 0.25, np.float32))
    assert env.hand.angle_rad[0, :8].max() < 1e-9  # 20 ms of heating moves nothing yet
    error = float(np.mean(np.abs(env.hand.angle_rad[0, :8] - math.radians(10.0))))
    assert reward == pytest.approx(-error - 2.0 * 8 * 0.25 * 0.02, abs=1e-15)
    assert info["abs_error_deg"] == pytest.approx(math.degrees(error), abs=1e-12)
    # out-of-range duties are clipped, NaN is refused
    env.step(np.array([2.0] * 4 + [-1.0] * 4, np.float32))
    np.testing.assert_array_equal(env._fused.drive[0, 0], [1.0] * 4 + [0.0] * 4)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(8, np.nan, np.float32))


def test_step_is_the_hands_advance_bit_for_bit() -> None:
    env = SMAHandEnv(ambient_c=25.0)
    env.reset(seed=0)
    hand = SMAHand(ambient_c=25.0)
    rng = np.random.default_rng(3)
    for _ in range(150):
        duty = rng.uniform(0, 1, 8).astype(np.float32)
        obs, *_ = env.step(duty)
        angles = hand.advance(duty.astype(np.float64), 25.0, 20)
    np.testing.assert_array_equal(env.hand.wires.state, hand.wires.state)
    np.testing.assert_array_equal(env.hand.angle_rad, hand.angle_rad)
    np.testing.assert_array_equal(obs[:8], angles[0].astype(np.float32))


def test_constants_travel_exactly() -> None:
    hand = SMAHand()
    _, _, tendon = hand.kernel_constants()
    back_tendon, back_wire = unpack_constants(pack_constants(tendon, hand.wires.constants))
    assert tuple(back_tendon) == tuple(tendon)
    assert tuple(back_wire) == tuple(hand.wires.constants)


def test_seeded_rollouts_are_identical() -> None:
    a = _rollout(SMAHandEnv(**RANDOM), seed=7, steps=60)
    b = _rollout(SMAHandEnv(**RANDOM), seed=7, steps=60)
    assert len(a) == len(b) > 60
    assert all(data_equivalence(x, y) for x, y in zip(a, b, strict=True))
    c = _rollout(SMAHandEnv(**RANDOM), seed=8, steps=60)
    # another seed: another ambient offset and other references
    assert a[0][1]["ambient_c"] != c[0][1]["ambient_c"]
    assert not data_equivalence(a[10][0], c[10][0])


def test_drift_follows_the_study_law() -> None:
    env = SMAHandEnv(ambient_c=15.0, ambient_end_c=35.0, **SHORT)
    _, info = env.reset(seed=0)
    ep = env.episode
    assert info["ambient_c"] == 15.0
    seen = [env.step(np.zeros(8, np.float32))[4]["ambient_c"] for _ in range(ep.ticks)]
    expected = [15.0 + 20.0 * min(max(t / ep.end_time_s, 0.0), 1.0) for t in ep.time_s]
    assert seen == expected
    assert seen[-1] == pytest.approx(35.0 - 20.0 / 25)


def test_pwm_through_the_env_is_run_control() -> None:
    opts = {"ambient_c": 15.0, "ambient_end_c": 35.0, "rest_s": 0.5, "step_s": 1.0}
    env = SMAHandEnv(desired_deg=(20.0, 50.0, 30.0), **opts)
    policy = PWMPolicy(env)
    obs, _ = env.reset(seed=0)
    policy.reset()
    duties, angles = [], []
    truncated = False
    while not truncated:
        duties.append(policy(obs))
        obs, _, _, truncated, info = env.step(duties[-1])
        angles.append(env.hand.angle_rad[0, :8].copy())
    end = env.episode.end_time_s
    hand = SMAHand(ambient_c=15.0)
    controller = PWMController(
        PWMConfig(), limits_rad=hand.actuated_limits_rad, actuator_names=hand.actuator_names
    )
    trace = run_control(
        controller,
        hand,
        staircase((20.0, 50.0, 30.0), step_s=1.0, rest_s=0.5),
        lambda t: 15.0 + 20.0 * min(max(t / end, 0.0), 1.0),
        record=True,
    )
    np.testing.assert_array_equal(np.array(duties), trace.duty)
    np.testing.assert_array_equal(np.array(angles), trace.angle_rad)
    spent = sum(float(s.energy_j.sum()) for s in trace.segments)
    assert info["energy_j"] == pytest.approx(spent, rel=1e-12)


@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_vector_env_equals_sync_vector_env(mode: str) -> None:
    n = 3
    sync = gym.vector.SyncVectorEnv(
        [lambda: SMAHandEnv(**RANDOM) for _ in range(n)],
        autoreset_mode=gym.vector.AutoresetMode(mode),
    )
    native = SMAHandVectorEnv(n, autoreset_mode=mode, **RANDOM)
    assert native.single_observation_space == sync.single_observation_space
    assert native.action_space == sync.action_space
    for a, b in zip(sync.reset(seed=5), native.reset(seed=5), strict=True):
        assert data_equivalence(a, b)
    rng = np.random.default_rng(0)
    for _ in range(60):  # over two episodes of 25 steps and their autoresets
        actions = rng.uniform(0, 1, (n, 8)).astype(np.float32)
        for a, b in zip(sync.step(actions), native.step(actions), strict=True):
            assert data_equivalence(a, b), (a, b)
    sync.close()
    native.close()


def test_make_vec_builds_the_native_env_and_partial_resets() -> None:
    env = gym.make_vec(ENV_ID, num_envs=4, **RANDOM)
    assert isinstance(env.unwrapped, SMAHandVectorEnv)
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = env.reset(seed=1)
    single = SMAHandEnv(**RANDOM)
    single_obs, _ = single.reset(seed=3)
    np.testing.assert_array_equal(obs[2], single_obs)
    env.step(np.full((4, 8), 0.5, np.float32))
    mask = np.array([False, True, False, False])
    obs2, info = env.reset(seed=[None, 3, None, None], options={"reset_mask": mask})
    np.testing.assert_array_equal(obs2[1], single_obs)
    assert info["_ambient_c"].tolist() == mask.tolist()
    with pytest.raises(UserError, match="camera"):
        SMAHandVectorEnv(2, observation="camera")


def test_render_and_record_video(tmp_path: Path) -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array", rest_s=0.02, step_s=1.0, desired_deg=(90.0,))
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "video"), episode_trigger=lambda _: True)
    env.reset(seed=0)
    first = env.render()
    for _ in range(45):
        env.step(np.full(8, 1.0, np.float32))
    last = env.render()
    env.close()
    assert first.shape == (240, 320, 3) and first.dtype == np.uint8
    assert not np.array_equal(first, last)  # the fingers flexed
    videos = list((tmp_path / "video").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_camera_observations_track_the_true_angles() -> None:
    env = SMAHandEnv(observation="camera", rest_s=0.02, step_s=1.0, desired_deg=(30.0,))
    obs, _ = env.reset(seed=0)
    for _ in range(40):  # 0.8 s at full duty: the joints flex to 13-28 deg
        obs, *_ = env.step(np.full(8, 1.0, np.float32))
    true = env.hand.angle_rad[0, :8]
    assert true.min() > math.radians(10.0)
    # a new picture after every other step (25 frames/s): this one is of the current pose
    assert env._sensor is not None and env._sensor.frames == 21
    error_deg = np.degrees(np.abs(env.measured_angles_rad - true))
    assert error_deg.max() < 2.0
    np.testing.assert_array_equal(obs[:8], env.measured_angles_rad.astype(np.float32))
    env.close()


def test_options_are_checked() -> None:
    with pytest.raises(UserError, match="unknown option"):
        gym.make(ENV_ID, temperature=3)
    with pytest.raises(UserError, match="control_period_s"):
        SMAHandEnvConfig(control_period_s=0.0125)
    with pytest.raises(UserError, match="outside the allowed range"):
        SMAHandEnvConfig(desired_deg=(120.0,))
    low = HandConfig(mcp_limit_rad=math.radians(60.0))
    with pytest.raises(UserError, match="beyond the pulled joints' limit of 60 deg"):
        SMAHandEnvConfig(hand=low, desired_deg=(70.0,))
    with pytest.raises(UserError, match=r"reference \[70.0, 70.0,.*outside"):
        SMAHandEnv(hand=low)  # Fig. 11's staircase reaches 90 deg
    with pytest.raises(UserError, match="render_mode"):
        SMAHandEnv(render_mode="human")
    with pytest.raises(gym.error.ResetNeeded):
        SMAHandEnv().step(np.zeros(8, np.float32))
