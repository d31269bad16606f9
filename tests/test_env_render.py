"""Rendering of every registered env: ``render_mode="rgb_array"`` through ``gymnasium.make``,
Gymnasium's ``check_env`` with its render checks and no warning, a video written by
``RecordVideo`` with the real encoder (moviepy + ffmpeg) and read back, Stable-Baselines3's
``make_vec_env`` without render warnings, and the planar arm's drawing pixel by pixel."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import load_env_creator
from gymnasium.utils.env_checker import check_env

from neuromanip.envs import ENV_IDS
from neuromanip.envs.reach import ReachPlanarEnv
from neuromanip.envs.render import planar_arm_frame
from neuromanip.errors import UserError
from neuromanip.sim.arm_config import ArmConfig

SHORT: dict[str, dict[str, Any]] = {"neuromanip/Grasp-v0": {"session_grasps": 3}}
"""Keyword arguments that keep an id's episodes short in these tests."""
SQUARE = ("neuromanip/ReachPlanar-v0", "neuromanip/ReachPlanarMuJoCo-v0", "neuromanip/Grasp-v0")
"""The ids whose frames are 480 × 480."""


def frame_ok(frame: Any, env_id: str) -> np.ndarray:
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3 and min(frame.shape[:2]) >= 64
    if env_id in SQUARE:
        assert frame.shape == (480, 480, 3)
    assert frame.std() > 5.0  # not a blank frame
    return frame


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_with_rgb_array_renders_and_check_env_is_clean(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array", **SHORT.get(env_id, {}))
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] > 0
    env.reset(seed=0)
    first = frame_ok(env.render(), env_id)
    env.step(env.action_space.sample())
    env.step(env.action_space.sample())
    moved = np.abs(frame_ok(env.render(), env_id).astype(int) - first.astype(int)).sum()
    assert moved > 1000 or env_id not in SQUARE  # the frame follows the state
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)  # its render checks make the id again for every mode
        check_env(gym.make(env_id).unwrapped)
    assert [str(w.message) for w in caught] == []
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_an_unknown_render_mode_is_a_clear_error(env_id: str) -> None:
    spec = gym.spec(env_id)
    assert spec.entry_point is not None
    env_class = load_env_creator(spec.entry_point)
    with pytest.raises(UserError, match="render_mode='ansi' is not allowed"):
        env_class(render_mode="ansi")
    assert gym.make(env_id).unwrapped.render() is None  # no render mode: no frame


def test_planar_frame_draws_arm_goal_and_success_radius_where_they_are() -> None:
    config = ArmConfig(n_joints=3)
    frame = planar_arm_frame(config, np.zeros(3), np.array([0.5, 0.5]))
    scale = 0.45 * 480  # pixels per metre (reach 1 m), base at the centre, y up
    tip = (240, round(240 - 1.0 * scale))
    goal = (round(240 + 0.5 * scale), round(240 - 0.5 * scale))
    np.testing.assert_array_equal(frame[tip[1], tip[0]], (245, 150, 20))  # fingertip, orange
    np.testing.assert_array_equal(frame[goal[1], goal[0]], (215, 40, 40))  # goal, red
    ring = 9  # px: outside the goal dot (6 px), inside the success radius (11.7 px)
    assert 6 + 1 < ring < config.success_distance_m * scale - 1
    np.testing.assert_array_equal(frame[goal[1], goal[0] + ring], (190, 235, 190))
    outside = goal[0] + round(config.success_distance_m * scale) + 3
    np.testing.assert_array_equal(frame[goal[1], outside], (250, 250, 247))  # background
    link = (240, round(240 - scale / 6))  # the middle of link 1
    np.testing.assert_array_equal(frame[link[1], link[0]], (30, 60, 140))
    joint = (240, round(240 - scale / 3))  # joint 2, white inside its rim
    np.testing.assert_array_equal(frame[joint[1], joint[0]], (255, 255, 255))
    bent = planar_arm_frame(config, np.array([np.pi / 2, 0.0, 0.0]), np.array([0.5, 0.5]))
    np.testing.assert_array_equal(bent[240, round(240 + scale)], (245, 150, 20))  # tip at +x
    np.testing.assert_array_equal(bent[joint[1], joint[0]], (250, 250, 247))  # moved away


def test_reach_env_frame_follows_its_state() -> None:
    env = ReachPlanarEnv(3, render_mode="rgb_array")
    env.reset(seed=0)
    env.arm.set_state(np.zeros((1, 3)), np.array([[0.5, 0.5]]))
    frame = env.render()
    drawn = planar_arm_frame(env.config, np.zeros(3), np.array([0.5, 0.5]))
    assert frame is not None
    np.testing.assert_array_equal(frame[:, 230:], drawn[:, 230:])  # right of the caption
    assert not np.array_equal(frame[:60, :230], drawn[:60, :230])  # the caption
    assert ReachPlanarEnv(3).render() is None


def read_video(path: Path) -> tuple[list[np.ndarray], float, tuple[int, int]]:
    """(frames, fps, (width, height)) of a video file, decoded by moviepy's ffmpeg reader."""
    from moviepy import VideoFileClip

    with VideoFileClip(str(path)) as clip:
        return list(clip.iter_frames()), float(clip.fps), tuple(clip.size)  # type: ignore[return-value]


def off(a: np.ndarray, b: np.ndarray) -> float:
    """The fraction of pixels whose colours differ by more than 48 of 255 in some channel."""
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > 48).mean())


def close_to(decoded: np.ndarray, rendered: np.ndarray) -> bool:
    """A decoded frame is the rendered one up to the encoder's loss (measured: <= 0.06 % of
    the pixels off, where a moved arm changes >= 0.7 %)."""
    return off(decoded, rendered) < 0.002


def test_record_video_of_a_reaching_episode(tmp_path: Path) -> None:
    env = gym.make("neuromanip/ReachPlanar-v0", render_mode="rgb_array")
    recorder = gym.wrappers.RecordVideo(
        env, str(tmp_path / "videos"), episode_trigger=lambda e: e == 0
    )
    recorder.reset(seed=0)
    truncated = False
    while not truncated:
        _, _, _, truncated, _ = recorder.step(recorder.action_space.sample())
    rendered = list(recorder.recorded_frames)
    assert len(rendered) == 61  # the reset frame and 60 steps
    recorder.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.stat().st_size > 20_000
    frames, fps, size = read_video(video)
    # moviepy 2 sums 61 steps of 1/20 s to 3.0499… s and so writes 60 frames.
    assert len(frames) in (60, 61) and fps == 20.0 and size == (480, 480)
    assert close_to(frames[0], rendered[0]) and close_to(frames[59], rendered[59])
    assert off(frames[0], frames[59]) > 0.01  # the arm moved


@pytest.mark.parametrize("env_id", ["neuromanip/ReachPlanarMuJoCo-v0", "neuromanip/Grasp-v0"])
def test_record_video_of_the_mujoco_envs(env_id: str, tmp_path: Path) -> None:
    env = gym.make(env_id, render_mode="rgb_array", **SHORT.get(env_id, {}))
    recorder = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), video_length=4)
    recorder.reset(seed=0)
    rendered = []
    for _ in range(3):
        recorder.step(recorder.action_space.sample())
        rendered = list(recorder.recorded_frames) or rendered
    recorder.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    assert video.stat().st_size > 2_000
    frames, fps, size = read_video(video)
    assert (len(frames), fps, size) == (4, float(env.metadata["render_fps"]), (480, 480))
    assert all(close_to(f, r) for f, r in zip(frames, rendered, strict=True))
    assert all(f.std() > 5.0 for f in frames)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_make_vec_env_renders_without_warnings(env_id: str) -> None:
    from stable_baselines3.common.env_util import make_vec_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        venv = make_vec_env(env_id, n_envs=2, seed=0, env_kwargs=SHORT.get(env_id))
        venv.reset()
        image = venv.render()
    assert [str(w.message) for w in caught if "render" in str(w.message)] == []
    assert venv.render_mode == "rgb_array"
    assert isinstance(image, np.ndarray) and image.ndim == 3 and image.std() > 5.0
    venv.close()
