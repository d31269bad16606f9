"""The physical design of the MuJoCo arm (light: numpy only): tube links, their mass
properties, and the servo gains placed on them; ``neuromanip.sim.mujoco_arm`` simulates it.

Links (``MuJoCoArmConfig``)
    Each link is an aluminium tube (6061-T6, ρ = 2700 kg/m³, the handbook value, e.g.
    ASM Aerospace Specification Metals / MatWeb) of 40 mm outer diameter and 2 mm wall,
    a common extruded size: 0.645 kg per metre, so a 1 m arm of three links weighs
    3 × 0.215 kg. The inertia is that of the thin-walled tube (not of the solid capsule
    drawn): axial m (r_o² + r_i²) / 2, transverse m (3 (r_o² + r_i²) + L²) / 12, at the
    link's centre. Links never collide (contype = conaffinity = 0). Each joint adds the
    motor's reflected rotor inertia (MuJoCo ``armature``, the planar simulator's
    ``joint_inertia_kgm2``, 0.05 kg m²) and a small gearbox viscous friction.

Servos
    Each joint has a MuJoCo ``position`` actuator, torque τ = kp (u − θ) − kv θ̇, clipped
    to ± ``torque_limit_nm``. The gains are placed per joint from the largest inertia
    that joint drives, I_j (armature plus the outboard links of the stretched arm, about
    joint j), for a closed-loop bandwidth ω_n and damping ratio ζ (30 rad/s and 1, the
    planar simulator's defaults): kp = I_j ω_n², kv = 2 ζ I_j ω_n − joint damping.
    An integral term is added in Python, once per physics step: the actuator's control
    is u = s + (ki / kp) ∫ (s − θ) dt with s the set-point, so the torque is the PID law
    kp e + ki ∫ e dt − kv θ̇. ki = kp ω_i with ω_i = 1 rad/s: the closed loop
    I s³ + kv s² + kp s + ki has three real poles (≈ −35, −24, −1.1 /s), so the gravity
    sag decays as ≈ e^{−1.1 t}; the loop's zero at −ω_i gives ≈ 7 % overshoot on a
    set-point step (the planar simulator's slower integral, 3 %). A faster integral
    removes the sag sooner but winds up while the set-point ramps: after a 0.5 rad ramp
    at 1 rad/s the shoulder passes the stopped set-point by up to ≈ 0.05 rad (one action
    step) with ω_i = 3 rad/s, ≈ 0.03 rad with 1 rad/s. Without the integral (ω_i = 0)
    the horizontal 1 m arm sags by τ_gravity / kp = 3.16 N m / 238.5 N m/rad = 0.013 rad
    at the shoulder (documented bound: 0.015 rad per joint); with it, a level arm
    started from an empty integral is back within 1 mrad after 3 s.
    Anti-windup: the integral torque is clamped to ± ``torque_limit_nm``. At reset and in
    ``set_state`` the integral is pre-loaded with the gravity torque of the start pose,
    as if the servo had been holding that pose before the episode began; the arm
    therefore starts in equilibrium instead of sagging.

    The torque limit, 40 N m, is a large smart servo's stall torque; the 1 m arm needs
    3.2 N m to hold itself level and ≈ 16 N m (kp × lag) to follow a 1 rad/s ramp.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from neuromanip.config import Knobs, check_range, knob
from neuromanip.sim.planar_arm import ArmConfig, FloatArray


@dataclasses.dataclass(frozen=True)
class MuJoCoArmConfig(Knobs):
    """Physical constants of the MuJoCo arm (the kinematics come from ``ArmConfig``)."""

    timestep_s: float = knob(
        0.002, "physics step (s); 25 steps per 50 ms control cycle", range=(1e-5, 0.05)
    )
    gravity_m_s2: float = knob(
        9.81, "gravitational acceleration along -z (m/s^2)", range=(0.0, 100.0)
    )
    link_outer_diameter_m: float = knob(
        0.04,
        "outer diameter of each aluminium tube link (m); a common extruded size",
        range=(1e-4, 1.0),
    )
    link_wall_m: float = knob(0.002, "wall thickness of each tube link (m)")
    link_density_kg_m3: float = knob(
        2700.0,
        "link material density (kg/m^3): aluminium 6061-T6 (ASM / MatWeb)",
        range=(1.0, 25_000.0),
    )
    joint_damping_nm_s_per_rad: float = knob(
        0.1, "viscous friction of each joint's gearbox (N m s/rad)", range=(0.0, 1e4)
    )
    bandwidth_rad_s: float = knob(
        30.0,
        "servo closed-loop natural frequency omega_n (rad/s), as the planar sim",
        range=(0.1, 1e3),
    )
    damping_ratio: float = knob(
        1.0, "servo damping ratio zeta (1 = critically damped)", range=(0.0, 10.0)
    )
    integral_rate_rad_s: float = knob(
        1.0,
        "integral corner omega_i (rad/s): ki = kp * omega_i; 0 disables the I term",
        range=(0.0, 1e3),
    )
    torque_limit_nm: float = knob(
        40.0,
        "servo torque limit per joint (N m); a large smart servo's stall torque",
        range=(1e-3, 1e6),
    )
    render_width_px: int = knob(480, "width of rgb_array frames (pixels)", range=(16, 4096))
    render_height_px: int = knob(480, "height of rgb_array frames (pixels)", range=(16, 4096))

    def check(self) -> None:
        """The tube wall is at most half the outer diameter."""
        check_range(
            "MuJoCoArmConfig",
            "link_wall_m",
            self.link_wall_m,
            1e-5,
            self.link_outer_diameter_m / 2,
        )


@dataclasses.dataclass(frozen=True)
class LinkInertia:
    """Mass properties of one tube link, about its centre (SI units)."""

    mass_kg: float
    axial_kgm2: float
    transverse_kgm2: float


def link_inertia(arm: ArmConfig, mj: MuJoCoArmConfig) -> LinkInertia:
    """Thin-walled tube of length reach / n: mass and central moments of inertia."""
    length = arm.reach_m / arm.n_joints
    r_out = mj.link_outer_diameter_m / 2
    r_in = r_out - mj.link_wall_m
    mass = mj.link_density_kg_m3 * math.pi * (r_out**2 - r_in**2) * length
    radii2 = r_out**2 + r_in**2
    return LinkInertia(
        mass_kg=mass,
        axial_kgm2=mass * radii2 / 2,
        transverse_kgm2=mass * (3 * radii2 + length**2) / 12,
    )


def driven_inertia_kgm2(arm: ArmConfig, mj: MuJoCoArmConfig) -> FloatArray:
    """Largest inertia each joint drives (kg m²): armature plus the stretched outboard arm.

    I_j = armature + Σ_{k ≥ j} (I_transverse + m ((k − j) L + L/2)²) (parallel axes).
    """
    n = arm.n_joints
    length = arm.reach_m / n
    link = link_inertia(arm, mj)
    inertia = np.full(n, arm.joint_inertia_kgm2)
    for j in range(n):
        for k in range(j, n):
            lever = (k - j) * length + length / 2
            inertia[j] += link.transverse_kgm2 + link.mass_kg * lever**2
    return inertia


@dataclasses.dataclass(frozen=True)
class ServoGains:
    """Per-joint PID gains: kp (N m/rad), kv (N m s/rad, actuator part), ki (N m/(rad s))."""

    kp: FloatArray
    kv: FloatArray
    ki: FloatArray


def servo_gains(arm: ArmConfig, mj: MuJoCoArmConfig) -> ServoGains:
    """Gains for bandwidth ω_n and damping ratio ζ on each joint's driven inertia.

    kp = I ω_n², kv = 2 ζ I ω_n − joint damping (the joint's own friction supplies the
    rest of the damping), ki = kp ω_i.
    """
    inertia = driven_inertia_kgm2(arm, mj)
    omega = mj.bandwidth_rad_s
    kp = inertia * omega**2
    kv = np.maximum(2 * mj.damping_ratio * inertia * omega - mj.joint_damping_nm_s_per_rad, 0.0)
    ki = kp * mj.integral_rate_rad_s
    return ServoGains(kp=kp, kv=kv, ki=ki)
