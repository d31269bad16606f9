"""The planar reaching arm of ``planar_arm`` in MuJoCo: rigid links, gravity, servo motors.

This is the "realistic simulation" the paper transfers its policies to (Feldotto et al.
2022, section 3): the same kinematics, limits, action step and observation as
``PlanarArmBatch``, but with multibody dynamics (coupled, configuration-dependent inertia,
gravity, viscous joint friction) instead of independent rotors.

Geometry and frames
    The arm moves in the vertical x–z plane of the MuJoCo world (z up, base at the
    origin). Every hinge axis is +y, so a positive angle turns a link from +z towards +x,
    and angles are relative, measured from the vertical, exactly as in ``planar_arm``:
    the fingertip site lies at world (x, z) = (Σ L_i sin φ_i, Σ L_i cos φ_i) with
    φ_i = θ_1 + … + θ_i. The planar simulator's (x, y) is MuJoCo's (x, z).

Links and servos (``MuJoCoArmConfig``, the mass properties and the gains) are described
in ``neuromanip.sim.mujoco_arm_config``, whose names stay importable from here.

Time
    ``timestep_s`` = 2 ms physics steps (implicit-fast integrator), 25 of them per
    50 ms control cycle (``ArmConfig.control_dt_s``). ``ArmConfig.substeps`` and its
    PID gains belong to the planar simulator and are not used here.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.sim.gl import check_gl_backend as _check_gl_backend
from neuromanip.sim.mujoco_arm_config import (
    LinkInertia,
    MuJoCoArmConfig,
    ServoGains,
    driven_inertia_kgm2,
    link_inertia,
    servo_gains,
)
from neuromanip.sim.planar_arm import (
    ArmConfig,
    FloatArray,
    PlanarArmBatch,
    observation,
    reach_reward,
)

import mujoco  # isort: skip  (after the EGL choice made by neuromanip.sim.gl)

__all__ = [
    "LinkInertia",
    "MuJoCoArm",
    "MuJoCoArmConfig",
    "ServoGains",
    "arm_mjcf",
    "driven_inertia_kgm2",
    "link_inertia",
    "servo_gains",
]


def _f(value: float) -> str:
    """A float written exactly for MJCF (repr round-trips float64)."""
    return repr(float(value))


def arm_mjcf(arm: ArmConfig, mj: MuJoCoArmConfig | None = None) -> str:
    """The MJCF (XML) of the planar arm described by ``arm`` and ``mj``.

    Bodies ``link1`` … ``linkN`` nest along +z; joints ``joint1`` … hinge about +y;
    actuators ``servo1`` …; sites ``fingertip`` (end of the last link) and ``goal``
    (world, moved by the simulator); camera ``side`` looks along +y at the x–z plane,
    in front of a visual-only backdrop plane.
    """
    mj = mj or MuJoCoArmConfig()
    n = arm.n_joints
    length = arm.reach_m / n
    link = link_inertia(arm, mj)
    gains = servo_gains(arm, mj)
    limits = arm.joint_limits_rad
    radius = mj.link_outer_diameter_m / 2
    reach = arm.reach_m
    tau = mj.torque_limit_nm

    bodies: list[str] = []
    for i in range(n):
        pad = "  " * (i + 2)
        pos = "0 0 0" if i == 0 else f"0 0 {_f(length)}"
        tip = (
            f'\n{pad}  <site name="fingertip" pos="0 0 {_f(length)}" size="{_f(1.5 * radius)}" '
            'rgba="0.1 0.8 0.1 1"/>'
            if i == n - 1
            else ""
        )
        bodies.append(
            f'{pad}<body name="link{i + 1}" pos="{pos}">\n'
            f'{pad}  <joint name="joint{i + 1}" range="{_f(-limits[i])} {_f(limits[i])}"/>\n'
            f'{pad}  <inertial pos="0 0 {_f(length / 2)}" mass="{_f(link.mass_kg)}" '
            f'diaginertia="{_f(link.transverse_kgm2)} {_f(link.transverse_kgm2)} '
            f'{_f(link.axial_kgm2)}"/>\n'
            f'{pad}  <geom name="link{i + 1}" fromto="0 0 0 0 0 {_f(length)}"/>{tip}'
        )
    closing = "\n".join("  " * (i + 2) + "</body>" for i in reversed(range(n)))
    actuators = "\n".join(
        f'    <position name="servo{i + 1}" joint="joint{i + 1}" kp="{_f(gains.kp[i])}" '
        f'kv="{_f(gains.kv[i])}" forcerange="{_f(-tau)} {_f(tau)}"/>'
        for i in range(n)
    )
    return f"""<mujoco model="planar_arm_{n}">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="{_f(mj.timestep_s)}" gravity="0 0 {_f(-mj.gravity_m_s2)}"
          integrator="implicitfast"/>
  <visual>
    <global offwidth="{mj.render_width_px}" offheight="{mj.render_height_px}"/>
  </visual>
  <default>
    <joint type="hinge" axis="0 1 0" limited="true"
           damping="{_f(mj.joint_damping_nm_s_per_rad)}" armature="{_f(arm.joint_inertia_kgm2)}"/>
    <geom type="capsule" size="{_f(radius)}" contype="0" conaffinity="0"
          rgba="0.35 0.4 0.5 1"/>
    <position ctrllimited="false" forcelimited="true"/>
  </default>
  <worldbody>
    <light name="key" pos="0 {_f(-2 * reach)} {_f(2 * reach)}" dir="0 1 -1"
           directional="true"/>
    <camera name="side" pos="0 {_f(-2.8 * reach)} 0" xyaxes="1 0 0 0 0 1"/>
    <geom name="backdrop" type="plane" pos="0 {_f(4 * radius)} 0" zaxis="0 -1 0"
          size="{_f(1.3 * reach)} {_f(1.3 * reach)} {_f(0.1 * reach)}" rgba="0.92 0.92 0.94 1"/>
    <geom name="base" type="cylinder" fromto="0 {_f(-2 * radius)} 0 0 {_f(2 * radius)} 0"
          size="{_f(2 * radius)}" rgba="0.2 0.2 0.25 1"/>
    <site name="goal" pos="0 0 {_f(reach / 2)}" size="{_f(1.5 * radius)}" rgba="0.9 0.1 0.1 1"/>
{chr(10).join(bodies)}
{closing}
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


class MuJoCoArm:
    """One planar arm simulated by MuJoCo, stepped in 50 ms control cycles.

    State: MuJoCo's ``qpos`` (actual relative joint angles, rad) and ``qvel`` (rad/s),
    the servo set-points (rad) and error integrals (rad s), the goal (m, world x and z)
    and the step counter. Actions are integers per joint: 0 = −step, 1 = hold, 2 = +step.
    """

    def __init__(self, arm: ArmConfig, mj: MuJoCoArmConfig | None = None) -> None:
        self.config = arm
        self.mj_config = mj or MuJoCoArmConfig()
        self.xml = arm_mjcf(arm, self.mj_config)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.gains = servo_gains(arm, self.mj_config)
        substeps = arm.control_dt_s / self.mj_config.timestep_s
        if abs(substeps - round(substeps)) > 1e-9 or round(substeps) < 1:
            raise UserError(
                f"MuJoCoArmConfig: timestep_s={self.mj_config.timestep_s!r} must divide "
                f"control_dt_s={arm.control_dt_s!r} into a whole number of steps"
            )
        self.substeps = round(substeps)
        n = arm.n_joints
        self.limits_rad = arm.joint_limits_rad
        self.links_m = arm.link_lengths_m
        self.setpoint_rad = np.zeros(n)
        self.integral_rad_s = np.zeros(n)
        self.goal_m = np.zeros(2)
        self.steps = 0
        self._tip_site = self.model.site("fingertip").id
        self._goal_site = self.model.site("goal").id
        # Integral torque clamp, as an integral of the error (anti-windup), rad s.
        with np.errstate(divide="ignore"):
            self._integral_max = np.where(
                self.gains.ki > 0, self.mj_config.torque_limit_nm / self.gains.ki, 0.0
            )
        self.set_state(np.zeros(n), np.array([0.0, arm.reach_m / 2]))

    # --- state -----------------------------------------------------------------------

    def reset(self, rng: np.random.Generator) -> None:
        """Noisy home pose and a new goal, drawn exactly as ``PlanarArmBatch.reset`` draws.

        The draws are made by a one-arm ``PlanarArmBatch`` on the same generator, so a
        seed gives the same start angles and goals here as in ``ReachPlanarEnv``.
        """
        fast = PlanarArmBatch(self.config, batch=1)
        fast.reset(rng)
        self.set_state(fast.angle_rad[0], fast.goal_m[0])

    def set_state(
        self, angles_rad: FloatArray, goal_m: FloatArray, *, preload_integral: bool = True
    ) -> None:
        """Place the arm at rest at ``angles_rad`` (rad) with goal ``goal_m`` (m, x and z).

        With ``preload_integral`` the servo integrals start at the pose's gravity torque
        (the arm is in equilibrium); without it they start at zero and the arm sags until
        the integral term catches up.
        """
        mujoco.mj_resetData(self.model, self.data)
        angles = np.asarray(angles_rad, dtype=np.float64)
        self.data.qpos[:] = angles
        self.data.qvel[:] = 0.0
        self.setpoint_rad = angles.copy()
        self.goal_m = np.asarray(goal_m, dtype=np.float64).copy()
        self.model.site_pos[self._goal_site] = [self.goal_m[0], 0.0, self.goal_m[1]]
        self.steps = 0
        mujoco.mj_forward(self.model, self.data)
        self.integral_rad_s = np.zeros(self.config.n_joints)
        if preload_integral and self.mj_config.integral_rate_rad_s > 0:
            # At rest the bias force is gravity alone: the servo must supply qfrc_bias.
            gravity_nm = np.array(self.data.qfrc_bias, dtype=np.float64)
            self.integral_rad_s = np.clip(
                gravity_nm / self.gains.ki, -self._integral_max, self._integral_max
            )
        self._apply_control()
        mujoco.mj_forward(self.model, self.data)

    @property
    def angle_rad(self) -> FloatArray:
        """Actual relative joint angles (rad), a copy of ``qpos``."""
        return np.array(self.data.qpos, dtype=np.float64)

    @property
    def velocity_rad_s(self) -> FloatArray:
        """Actual joint velocities (rad/s), a copy of ``qvel``."""
        return np.array(self.data.qvel, dtype=np.float64)

    def tip_m(self) -> FloatArray:
        """Fingertip site position in the arm plane (m): world (x, z)."""
        xpos = self.data.site_xpos[self._tip_site]
        return np.array([xpos[0], xpos[2]])

    def distance_m(self) -> float:
        """Fingertip-to-goal distance (m)."""
        return float(np.linalg.norm(self.tip_m() - self.goal_m))

    def mass_matrix_kgm2(self) -> FloatArray:
        """Joint-space inertia matrix M(θ) at the current pose, armature included (kg m²)."""
        # Column by column with mj_mulM, whose signature is the same in MuJoCo 3 and 4
        # (mj_fullM's is not).
        n = self.config.n_joints
        full = np.zeros((n, n))
        unit = np.zeros(n)
        column = np.zeros(n)
        for j in range(n):
            unit[:] = 0.0
            unit[j] = 1.0
            mujoco.mj_mulM(self.model, self.data, column, unit)
            full[:, j] = column
        return full

    def gravity_torque_nm(self) -> FloatArray:
        """Joint torques (N m) the servos must supply to hold the current pose at rest."""
        scratch = mujoco.MjData(self.model)
        scratch.qpos[:] = self.data.qpos
        mujoco.mj_forward(self.model, scratch)
        return np.array(scratch.qfrc_bias, dtype=np.float64)

    def observe(self) -> FloatArray:
        """Eq. 1 observation from the actual angles, shape (2n + 2,), float64."""
        return observation(self.angle_rad[None], self.goal_m[None])[0]

    # --- dynamics --------------------------------------------------------------------

    def _apply_control(self) -> None:
        """Actuator input u = s + (ki/kp) ∫e dt, so τ = kp e + ki ∫e dt − kv θ̇."""
        self.data.ctrl[:] = self.setpoint_rad + self.gains.ki / self.gains.kp * self.integral_rad_s

    def step(self, action: NDArray[np.integer]) -> float:
        """Apply integer actions (n,) in {0, 1, 2}, run one control cycle, return the reward."""
        cfg = self.config
        # Move the set-point by one step per joint, within the joint limits.
        delta = (np.asarray(action, dtype=np.float64) - 1.0) * cfg.step_rad
        self.setpoint_rad = np.clip(self.setpoint_rad + delta, -self.limits_rad, self.limits_rad)
        dt = self.mj_config.timestep_s
        for _ in range(self.substeps):
            # PID integral of the set-point error (rad s), clamped against wind-up.
            if self.mj_config.integral_rate_rad_s > 0:
                error = self.setpoint_rad - self.data.qpos
                self.integral_rad_s = np.clip(
                    self.integral_rad_s + error * dt, -self._integral_max, self._integral_max
                )
            self._apply_control()
            mujoco.mj_step(self.model, self.data)
        # site_xpos after mj_step belongs to the previous qpos: recompute the kinematics.
        mujoco.mj_kinematics(self.model, self.data)
        self.steps += 1
        return float(reach_reward(self.distance_m()))

    # --- rendering -------------------------------------------------------------------

    def renderer(self) -> mujoco.Renderer:
        """A new offscreen renderer of this arm's model (needs an OpenGL backend).

        Raises ``RuntimeError`` (instead of letting GLFW abort the process) when MuJoCo
        was imported with its GLFW backend on a machine without a display.
        """
        _check_gl_backend()
        return mujoco.Renderer(
            self.model, height=self.mj_config.render_height_px, width=self.mj_config.render_width_px
        )
