"""Batched planar reaching arm (Feldotto et al. 2022, section 3): n revolute joints in a
vertical plane, each joint driven by a PID position controller.

Geometry and frames
    The arm moves in the vertical x–y plane (y up, the base at the origin). Angles are
    relative: link i points at φ_i = θ_1 + … + θ_i from the vertical, rotating about the
    +z axis towards +x, so the fingertip is p = (Σ L_i sin φ_i, Σ L_i cos φ_i). All joint
    angles zero is the arm straight up (the "candle" home pose of industrial arms). Every
    joint is orthogonal to its link, so each joint can replicate its neighbour's motion.

Dynamics (the "simplified simulation" of the paper)
    Each joint is an independent rotor of inertia I under a PID torque on the set-point
    error, integrated by semi-implicit Euler in ``substeps`` sub-steps per 50 ms control
    step. The default gains give a critically damped joint (ω_n = 30 rad/s, ζ = 1), so the
    actual angle lags a moving set-point by about one control step (≈ 2ζ/ω_n = 67 ms).
    Set-points and angles are clipped to the joint limits (a hard stop zeroes velocity).

Values the paper fixes are kept (step 0.05 rad, 50 ms control cycle, 60 steps, the reward
and its 0.9 threshold); the others are chosen and justified in ``ArmConfig``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.arm_config import MAX_JOINTS as MAX_JOINTS
from neuromanip.sim.arm_config import MIN_JOINTS as MIN_JOINTS
from neuromanip.sim.arm_config import ArmConfig as ArmConfig

FloatArray = NDArray[np.float64]


def forward_kinematics(angles_rad: FloatArray, link_lengths_m: FloatArray) -> FloatArray:
    """Joint positions of planar arms: (..., n) relative angles -> (..., n + 1, 2) points.

    Point 0 is the base at the origin, point n the fingertip.
    """
    absolute = np.cumsum(angles_rad, axis=-1)
    steps = np.stack([np.sin(absolute), np.cos(absolute)], axis=-1) * link_lengths_m[:, None]
    zero = np.zeros((*angles_rad.shape[:-1], 1, 2))
    return np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)


def fingertip(angles_rad: FloatArray, link_lengths_m: FloatArray) -> FloatArray:
    """Fingertip position (..., 2) of planar arms with relative angles (..., n)."""
    absolute = np.cumsum(angles_rad, axis=-1)
    x = np.sum(link_lengths_m * np.sin(absolute), axis=-1)
    y = np.sum(link_lengths_m * np.cos(absolute), axis=-1)
    return np.stack([x, y], axis=-1)


def reach_reward(distance_m: FloatArray | float) -> FloatArray:
    """The paper's reward r = (1 / (|p̂ − p*| + 1))² (section 3)."""
    return np.asarray(1.0 / (np.asarray(distance_m) + 1.0) ** 2)


def observation(angles_rad: FloatArray, goal_m: FloatArray) -> FloatArray:
    """Eq. 1: [sin θ1, cos θ1, …, sin θn, cos θn, x*, y*] for a batch of arms."""
    sincos = np.stack([np.sin(angles_rad), np.cos(angles_rad)], axis=-1)
    flat = sincos.reshape(*angles_rad.shape[:-1], -1)
    return np.concatenate([flat, goal_m], axis=-1)


def sample_goals(config: ArmConfig, rng: np.random.Generator, count: int) -> FloatArray:
    """Goals uniform by area in the annulus sector above the base (m), shape (count, 2)."""
    r_lo = config.goal_radius_min * config.reach_m
    r_hi = config.goal_radius_max * config.reach_m
    radius = np.sqrt(rng.uniform(r_lo**2, r_hi**2, size=count))
    angle = rng.uniform(-config.goal_angle_rad, config.goal_angle_rad, size=count)
    return np.stack([radius * np.sin(angle), radius * np.cos(angle)], axis=-1)


class PlanarArmBatch:
    """``batch`` independent planar arms stepped together (numpy, float64).

    State per arm: actual angle and velocity, PID set-point and error integral, goal,
    and the step counter. Actions are integers per joint: 0 = −step, 1 = hold, 2 = +step.
    """

    def __init__(self, config: ArmConfig, batch: int) -> None:
        self.config = config
        self.batch = batch
        n = config.n_joints
        self.links_m = config.link_lengths_m
        self.limits_rad = config.joint_limits_rad
        self.angle_rad = np.zeros((batch, n))
        self.velocity_rad_s = np.zeros((batch, n))
        self.setpoint_rad = np.zeros((batch, n))
        self.integral_rad_s = np.zeros((batch, n))
        self.goal_m = np.zeros((batch, 2))
        self.steps = np.zeros(batch, dtype=np.int64)

    def reset(self, rng: np.random.Generator, mask: NDArray[np.bool_] | None = None) -> None:
        """Reset the arms selected by ``mask`` (all when None): noisy home pose, new goal."""
        idx = np.arange(self.batch) if mask is None else np.flatnonzero(mask)
        if idx.size == 0:
            return
        n = self.config.n_joints
        noise = self.config.start_noise_rad
        start = rng.uniform(-noise, noise, size=(idx.size, n))
        self.angle_rad[idx] = start
        self.setpoint_rad[idx] = start
        self.velocity_rad_s[idx] = 0.0
        self.integral_rad_s[idx] = 0.0
        self.goal_m[idx] = sample_goals(self.config, rng, idx.size)
        self.steps[idx] = 0

    def set_state(self, angles_rad: FloatArray, goal_m: FloatArray) -> None:
        """Place every arm at rest at ``angles_rad`` with goals ``goal_m``."""
        self.angle_rad[:] = angles_rad
        self.setpoint_rad[:] = angles_rad
        self.velocity_rad_s[:] = 0.0
        self.integral_rad_s[:] = 0.0
        self.goal_m[:] = goal_m
        self.steps[:] = 0

    def observe(self) -> FloatArray:
        """Eq. 1 observation of every arm, shape (batch, 2n + 2)."""
        return observation(self.angle_rad, self.goal_m)

    def distance_m(self) -> FloatArray:
        """Fingertip-to-goal distance of every arm (m)."""
        return np.linalg.norm(fingertip(self.angle_rad, self.links_m) - self.goal_m, axis=-1)

    def step(self, actions: NDArray[np.integer]) -> FloatArray:
        """Apply integer actions (batch, n) in {0, 1, 2}, run one control cycle, return rewards."""
        cfg = self.config
        delta = (np.asarray(actions, dtype=np.float64) - 1.0) * cfg.step_rad
        self.setpoint_rad = np.clip(self.setpoint_rad + delta, -self.limits_rad, self.limits_rad)
        dt = cfg.control_dt_s / cfg.substeps
        inv_inertia = 1.0 / cfg.joint_inertia_kgm2
        for _ in range(cfg.substeps):
            error = self.setpoint_rad - self.angle_rad
            self.integral_rad_s += error * dt
            torque = (
                cfg.kp_nm_per_rad * error
                + cfg.ki_nm_per_rad_s * self.integral_rad_s
                - cfg.kd_nm_s_per_rad * self.velocity_rad_s
            )
            self.velocity_rad_s += torque * inv_inertia * dt
            self.angle_rad += self.velocity_rad_s * dt
        over = np.abs(self.angle_rad) > self.limits_rad
        if over.any():
            self.angle_rad = np.clip(self.angle_rad, -self.limits_rad, self.limits_rad)
            self.velocity_rad_s[over] = 0.0
        self.steps += 1
        return reach_reward(self.distance_m())
