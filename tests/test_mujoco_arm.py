"""The MuJoCo planar arm and ``neuromanip/ReachPlanarMuJoCo-v0``; and the test over every
registered environment id (check_env plus a seeded two-environment rollout)."""

from __future__ import annotations

import math
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from neuromanip.envs import ENV_IDS
from neuromanip.envs.reach import ReachPlanarEnv
from neuromanip.envs.reach_mujoco import ReachPlanarMuJoCoEnv, evaluate_on_mujoco
from neuromanip.errors import UserError
from neuromanip.sim.mujoco_arm import (
    MuJoCoArm,
    MuJoCoArmConfig,
    driven_inertia_kgm2,
    link_inertia,
    servo_gains,
)
from neuromanip.sim.planar_arm import (
    ArmConfig,
    PlanarArmBatch,
    fingertip,
    forward_kinematics,
)

HALF_PI = math.pi / 2
HOLD = 1  # the action that keeps a joint's set-point


def hold(n: int) -> np.ndarray:
    return np.full(n, HOLD, dtype=np.int64)


# --- the test over every registered id (DESIGN.md) -------------------------------------

SIXTY_STEP_EPISODES = (
    "neuromanip/ReachPlanar-v0",
    "neuromanip/ReachPlanarMuJoCo-v0",
    "neuromanip/Grasp-v0",
)
"""The ids whose episodes end after 60 steps (the others: identical rollouts only)."""


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_registered_id_passes_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_registered_id_seeded_rollouts_are_identical(env_id: str) -> None:
    envs = [gym.make(env_id), gym.make(env_id)]
    first = [env.reset(seed=7) for env in envs]
    np.testing.assert_array_equal(first[0][0], first[1][0])
    assert first[0][1] == first[1][1]
    actions = envs[0].action_space
    actions.seed(11)
    ends = 0
    for _ in range(130):  # two full episodes of 60 steps and part of a third
        action = actions.sample()
        out = [env.step(action) for env in envs]
        (obs_a, rew_a, term_a, trunc_a, info_a), (obs_b, rew_b, term_b, trunc_b, info_b) = out
        np.testing.assert_array_equal(obs_a, obs_b)
        assert (rew_a, term_a, trunc_a, info_a) == (rew_b, term_b, trunc_b, info_b)
        if term_a or trunc_a:
            ends += 1
            resets = [env.reset() for env in envs]
            np.testing.assert_array_equal(resets[0][0], resets[1][0])
    if env_id in SIXTY_STEP_EPISODES:
        assert ends == 2
    for env in envs:
        env.close()


# --- the environment -------------------------------------------------------------------


@pytest.mark.parametrize("n_joints", [2, 3, 4])
def test_check_env_mujoco(n_joints: int) -> None:
    env = gym.make("neuromanip/ReachPlanarMuJoCo-v0", n_joints=n_joints)
    assert isinstance(env.unwrapped, ReachPlanarMuJoCoEnv)
    check_env(env.unwrapped, skip_render_check=n_joints != 3)
    env.close()


@pytest.mark.parametrize("n_joints", [2, 3, 4])
def test_spaces_equal_the_fast_env(n_joints: int) -> None:
    fast, dyn = ReachPlanarEnv(n_joints), ReachPlanarMuJoCoEnv(n_joints)
    assert dyn.observation_space == fast.observation_space
    assert dyn.action_space == fast.action_space


@pytest.mark.parametrize("n_joints", [2, 3, 4])
def test_same_seed_same_start_and_goals_as_the_fast_env(n_joints: int) -> None:
    fast, dyn = ReachPlanarEnv(n_joints), ReachPlanarMuJoCoEnv(n_joints)
    for episode in range(4):  # the first reset seeded, later ones continue the generator
        seed = 123 if episode == 0 else None
        obs_fast, info_fast = fast.reset(seed=seed)
        obs_dyn, info_dyn = dyn.reset(seed=seed)
        # Same noisy home pose (sin/cos) and the same goal, bit for bit.
        np.testing.assert_array_equal(obs_dyn, obs_fast)
        assert info_dyn["distance_m"] == pytest.approx(info_fast["distance_m"], abs=1e-12)


def test_episode_truncates_at_60_steps_with_info_keys() -> None:
    env = ReachPlanarMuJoCoEnv(3)
    env.reset(seed=0)
    for step in range(1, 61):
        _, reward, terminated, truncated, info = env.step(hold(3))
        assert not terminated
        assert truncated == (step == 60)
        assert ("is_success" in info) == (step == 60)
        assert reward == pytest.approx(1.0 / (info["distance_m"] + 1.0) ** 2, rel=1e-12)


def test_unknown_option_lists_valid_ones() -> None:
    with pytest.raises(UserError, match=r"valid options are .*torque_limit_nm"):
        ReachPlanarMuJoCoEnv(3, torque_limt_nm=5.0)
    with pytest.raises(UserError, match="timestep_s"):
        ReachPlanarMuJoCoEnv(3, timestep_s=0.003)  # 50 ms is not a whole number of 3 ms
    with pytest.raises(UserError, match="render_mode"):
        ReachPlanarMuJoCoEnv(3, render_mode="human")


def test_render_rgb_array_shows_arm_and_goal() -> None:
    env = ReachPlanarMuJoCoEnv(3, render_mode="rgb_array")
    env.reset(seed=0)
    env.arm.set_state(np.zeros(3), np.array([0.6, 0.3]))
    upright = env.render()
    env.arm.set_state(np.array([HALF_PI, 0.0, 0.0]), np.array([0.6, 0.3]))
    level = env.render()
    env.close()
    env.close()  # closing twice is allowed
    assert upright is not None and level is not None
    assert upright.shape == (480, 480, 3) and upright.dtype == np.uint8
    assert upright.std() > 5.0  # not a blank frame
    red = (upright[..., 0] > 150) & (upright[..., 1] < 80) & (upright[..., 2] < 80)
    assert red.sum() > 20  # the goal marker is drawn
    assert np.abs(upright.astype(int) - level.astype(int)).sum() > 10_000  # the arm moved


# --- the model: geometry, masses, gains -------------------------------------------------


@pytest.mark.parametrize(
    ("angles", "tip"),
    [
        ([0.0, 0.0, 0.0], (0.0, 1.0)),  # straight up
        ([HALF_PI, 0.0, 0.0], (1.0, 0.0)),  # horizontal along +x, at base height
        ([-HALF_PI, 0.0, 0.0], (-1.0, 0.0)),
        ([HALF_PI, -HALF_PI, 0.0], (1 / 3, 2 / 3)),  # link 1 along +x, links 2-3 up
        ([0.0, HALF_PI, HALF_PI], (1 / 3, 0.0)),  # up, right, down
        ([math.pi, 0.0, 0.0], (0.0, -1.0)),  # hanging down
    ],
)
def test_fingertip_site_at_hand_computed_positions(
    angles: list[float], tip: tuple[float, float]
) -> None:
    arm = MuJoCoArm(ArmConfig(n_joints=3, reach_m=1.0))
    arm.set_state(np.array(angles), np.zeros(2))
    xyz = arm.data.site_xpos[arm.model.site("fingertip").id]
    assert xyz[1] == pytest.approx(0.0, abs=1e-15)  # stays in the x-z plane
    np.testing.assert_allclose(arm.tip_m(), tip, atol=1e-12)
    np.testing.assert_allclose(arm.tip_m(), fingertip(np.array(angles), arm.links_m), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    n_joints=st.integers(2, 7),
    fractions=st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7),
    reach=st.floats(0.2, 2.0),
)
def test_site_and_bodies_follow_planar_kinematics(
    n_joints: int, fractions: list[float], reach: float
) -> None:
    config = ArmConfig(n_joints=n_joints, reach_m=reach)
    arm = MuJoCoArm(config)
    angles = np.array(fractions[:n_joints]) * config.joint_limits_rad
    arm.set_state(angles, np.zeros(2))
    np.testing.assert_allclose(arm.tip_m(), fingertip(angles, arm.links_m), atol=1e-12)
    points = forward_kinematics(angles, arm.links_m)  # base, joints, fingertip
    joints_xz = arm.data.xpos[1 : n_joints + 1][:, [0, 2]]
    np.testing.assert_allclose(joints_xz, points[:n_joints], atol=1e-12)


def test_masses_inertias_and_options() -> None:
    config = ArmConfig(n_joints=3, reach_m=1.0)
    arm = MuJoCoArm(config)
    model = arm.model
    # 40 x 2 mm aluminium tube: 2700 kg/m^3 * pi * (0.020^2 - 0.018^2) m^2 = 0.6447 kg/m.
    per_metre = 2700.0 * math.pi * (0.020**2 - 0.018**2)
    assert per_metre == pytest.approx(0.64465, rel=1e-4)
    np.testing.assert_allclose(model.body_mass[1:], per_metre / 3, rtol=1e-12)
    link = link_inertia(config, MuJoCoArmConfig())
    transverse = per_metre / 3 * (3 * (0.020**2 + 0.018**2) + (1 / 3) ** 2) / 12
    assert link.transverse_kgm2 == pytest.approx(transverse, rel=1e-12)
    np.testing.assert_allclose(model.body_inertia[1:, 0], transverse, rtol=1e-12)
    np.testing.assert_allclose(model.opt.gravity, [0.0, 0.0, -9.81])
    assert model.opt.timestep == 0.002 and arm.substeps == 25
    assert (model.geom_contype == 0).all() and (model.geom_conaffinity == 0).all()
    np.testing.assert_allclose(model.jnt_axis, np.tile([0.0, 1.0, 0.0], (3, 1)))
    np.testing.assert_allclose(model.jnt_range[:, 1], config.joint_limits_rad)
    np.testing.assert_allclose(model.dof_armature, config.joint_inertia_kgm2)


@pytest.mark.parametrize("n_joints", [2, 3, 4])
def test_gains_come_from_mujocos_inertia_for_30_rad_s(n_joints: int) -> None:
    config, mj = ArmConfig(n_joints=n_joints), MuJoCoArmConfig()
    arm = MuJoCoArm(config, mj)
    arm.set_state(np.zeros(n_joints), np.zeros(2))  # stretched: the largest inertia
    mass_matrix = arm.mass_matrix_kgm2()
    inertia = driven_inertia_kgm2(config, mj)
    np.testing.assert_allclose(np.diag(mass_matrix), inertia, rtol=1e-10)
    gains = servo_gains(config, mj)
    np.testing.assert_allclose(np.sqrt(gains.kp / inertia), 30.0, rtol=1e-12)
    damping = gains.kv + mj.joint_damping_nm_s_per_rad
    np.testing.assert_allclose(damping / (2 * np.sqrt(gains.kp * inertia)), 1.0, rtol=1e-12)
    np.testing.assert_allclose(arm.model.actuator_gainprm[:, 0], gains.kp)
    np.testing.assert_allclose(arm.model.actuator_biasprm[:, 1], -gains.kp)
    np.testing.assert_allclose(arm.model.actuator_biasprm[:, 2], -gains.kv)
    # The shoulder of the 1 m arm: 0.05 kg m^2 armature + 0.645 kg * 1 m^2 / 3 (plus the
    # tube's own transverse term) -> kp = 0.265 kg m^2 * 900 /s^2 = 238.5 N m/rad.
    assert gains.kp[0] == pytest.approx(238.5, abs=0.1)


# --- the servo: gravity, lag, convergence ----------------------------------------------

LEVEL = np.array([HALF_PI, 0.0, 0.0])  # horizontal arm: the largest gravity torque


def test_p_only_sag_is_gravity_over_kp_and_within_bound() -> None:
    """Without the integral term, the level arm settles where kp e = gravity torque.

    Documented bound (``sim.mujoco_arm``): ≤ 0.015 rad per joint for the 1 m arm.
    """
    arm = MuJoCoArm(ArmConfig(n_joints=3), MuJoCoArmConfig(integral_rate_rad_s=0.0))
    arm.set_state(LEVEL, np.zeros(2))
    for _ in range(20):  # 1 s
        arm.step(hold(3))
    sag = arm.angle_rad - arm.setpoint_rad
    np.testing.assert_allclose(sag, -arm.gravity_torque_nm() / arm.gains.kp, rtol=1e-3)
    # Shoulder: 0.6447 kg * 9.81 m/s^2 * 0.5 m = 3.162 N m; / 238.5 N m/rad = 0.01326 rad.
    assert sag[0] == pytest.approx(3.162 / 238.5, rel=0.02)
    assert (sag > 0.005).all()  # gravity pulls every joint of the level arm down
    assert (np.abs(sag) < 0.015).all()


def test_pid_holds_the_level_arm() -> None:
    arm = MuJoCoArm(ArmConfig(n_joints=3))
    # Pre-loaded integral (as after reset): the arm starts and stays in equilibrium.
    arm.set_state(LEVEL, np.zeros(2))
    for _ in range(20):
        arm.step(hold(3))
        assert np.abs(arm.angle_rad - LEVEL).max() < 1e-6
    # From an empty integral the arm first sags, then the integral term lifts it back.
    arm.set_state(LEVEL, np.zeros(2), preload_integral=False)
    errors = []
    for _ in range(60):  # 3 s
        arm.step(hold(3))
        errors.append(np.abs(arm.angle_rad - LEVEL).max())
    assert max(errors) > 0.01
    assert errors[-1] < 1e-3


def test_step_response_lags_then_converges_like_the_fast_sim() -> None:
    config = ArmConfig(n_joints=3)
    arm = MuJoCoArm(config)
    fast = PlanarArmBatch(config, batch=1)
    start = np.array([0.3, -0.4, 0.2])
    arm.set_state(start, np.zeros(2))
    fast.set_state(start[None], np.zeros((1, 2)))
    up = hold(3)
    up[0] = 2  # one +0.05 rad step of the shoulder set-point, then hold
    arm.step(up)
    fast.step(up[None])
    moved = (arm.angle_rad[0] - start[0]) / config.step_rad
    moved_fast = (fast.angle_rad[0, 0] - start[0]) / config.step_rad
    assert 0.3 < moved < 0.7  # after one 50 ms cycle the actual angle lags the set-point
    assert moved == pytest.approx(moved_fast, abs=0.1)  # as in the fast simulator
    trace = []
    for _ in range(40):
        arm.step(hold(3))
        trace.append((arm.angle_rad[0] - start[0]) / config.step_rad)
    assert max(trace) < 1.1  # overshoot below 10 % (documented ≈ 7 %)
    assert abs(trace[-1] - 1.0) < 0.02  # within 1 mrad after 2 s
    assert np.abs(arm.angle_rad[1:] - start[1:]).max() < 1e-3  # other joints back


# --- evaluation of a policy ------------------------------------------------------------


def jacobian_policy(n_joints: int, reach_m: float, step_rad: float) -> Callable[..., np.ndarray]:
    """Greedy damped-least-squares controller: step each joint towards J⁺ (goal − tip)."""
    links = np.full(n_joints, reach_m / n_joints)

    def policy(obs: np.ndarray) -> np.ndarray:
        angles = np.arctan2(obs[0 : 2 * n_joints : 2], obs[1 : 2 * n_joints : 2]).astype(float)
        goal = obs[2 * n_joints :].astype(float)
        absolute = np.cumsum(angles)
        # d tip / d θ_i sums over the links outboard of joint i.
        dx = np.cumsum((links * np.cos(absolute))[::-1])[::-1]
        dy = -np.cumsum((links * np.sin(absolute))[::-1])[::-1]
        jac = np.stack([dx, dy])
        error = goal - fingertip(angles, links)
        delta = jac.T @ np.linalg.solve(jac @ jac.T + 0.01 * np.eye(2), error)
        return np.where(delta > step_rad / 2, 2, np.where(delta < -step_rad / 2, 0, 1))

    return policy


def test_evaluate_on_mujoco_with_a_jacobian_policy() -> None:
    policy = jacobian_policy(3, 1.0, 0.05)
    result = evaluate_on_mujoco(policy, n_joints=3, episodes=40, seed=0)
    assert set(result) >= {"success_rate", "mean_final_distance_m"}
    assert result["success_rate"] >= 0.8  # measured 0.95 on 100 episodes
    assert result["mean_final_distance_m"] < 0.05
    idle = evaluate_on_mujoco(lambda obs: hold(3), n_joints=3, episodes=10, seed=0)
    assert idle["success_rate"] < 0.2  # holding still rarely reaches the goal
    with pytest.raises(UserError, match="episodes"):
        evaluate_on_mujoco(policy, n_joints=3, episodes=0, seed=0)
