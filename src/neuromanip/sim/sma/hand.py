"""SMA-actuated humanoid hand (seed 002, section 2): 20 kinematic degrees of freedom, 8 of
them driven by Flexinol wires pulling tendons against rubber return springs.

The layout (20 joints, the driven freedoms) and the mechanics of an actuator are described
with ``HandConfig`` in ``neuromanip.sim.sma.hand_config``; the compiled 1 kHz loop is
``neuromanip.sim.sma.hand_kernels``. Their names stay importable from here.

Use by a controller
    ``step(duty, ambient_c)`` advances one ``dt_s`` with a PWM duty (0–1) per wire and
    returns the angles of the pulled joints (the controlled angles, rad); ``advance``
    holds a duty for several steps (a 50 Hz controller over the 1 kHz model).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError
from neuromanip.sim.sma.hand_config import (
    ACTUATOR_KINDS,
    DEFAULT_ACTUATORS,
    DEFAULT_WIRE,
    DIGITS,
    JOINT_NAMES,
    JOINTS,
    VALID_ACTUATORS,
    HandConfig,
    joint_index,
)
from neuromanip.sim.sma.hand_kernels import TendonConstants, advance_kernel, tendon_tension
from neuromanip.sim.sma.wire import SMAWireBank, check_duty, check_temperature

__all__ = [
    "ACTUATOR_KINDS",
    "DEFAULT_ACTUATORS",
    "DEFAULT_WIRE",
    "DIGITS",
    "JOINTS",
    "JOINT_NAMES",
    "VALID_ACTUATORS",
    "HandConfig",
    "SMAHand",
    "TendonConstants",
    "joint_index",
    "tendon_tension",
]

FloatArray = NDArray[np.float64]


def _field(
    value: ArrayLike, shape: tuple[int, ...], *, per_hand: bool = False
) -> FloatArray | None:
    """``value`` as a C-contiguous float64 array of ``shape`` (no copy when it is one
    already); ``per_hand``: a 1-D value is one per hand (batch,). None if it does not fit."""
    if type(value) is np.ndarray and value.shape == shape and value.dtype == np.float64:
        return value if value.flags.c_contiguous else np.ascontiguousarray(value)
    if isinstance(value, float | int):
        return np.full(shape, float(value))
    arr = np.asarray(value, dtype=np.float64)
    if per_hand and arr.ndim == 1:
        arr = arr[:, None]
    try:
        return np.ascontiguousarray(np.broadcast_to(arr, shape))
    except ValueError:
        return None


class SMAHand:
    """``batch`` SMA hands stepped together (float64; the 1 kHz loop is
    ``hand_kernels.advance_kernel``).

    State: the wires (an ``SMAWireBank`` of shape (batch, n_actuators)), the angle and
    velocity of every dynamic joint (the pulled joints, then the middle knuckles dragged by
    distal units) and the pose of the passive joints. Units: rad, rad/s, °C, N, MPa.
    """

    def __init__(
        self, config: HandConfig | None = None, *, batch: int = 1, ambient_c: float = 20.0
    ) -> None:
        self.config = cfg = config if config is not None else HandConfig()
        if not (isinstance(batch, int) and batch >= 1):
            raise UserError(f"batch={batch!r} must be a positive integer")
        self.batch = batch
        self.actuator_names: tuple[str, ...] = cfg.actuators
        self.n_actuators = n_act = len(cfg.actuators)
        limits = cfg.limits_rad()
        pulled, followers, follower_of = [], [], []
        for a, name in enumerate(cfg.actuators):
            digit, kind = name.split(".")
            pulled.append(joint_index(f"{digit}.{'mcp' if kind == 'mcp' else 'dip'}"))
            if kind == "distal":
                followers.append(joint_index(f"{digit}.pip"))
                follower_of.append(a)
        #: 20-DOF index of each actuator's pulled (controlled) joint, shape (n_actuators,)
        self.pulled_joint_index = np.array(pulled, dtype=np.int64)
        #: 20-DOF index of the middle knuckle each actuator drags, −1 for knuckle units
        self.follower_joint_index = np.full(n_act, -1, dtype=np.int64)
        self.follower_joint_index[follower_of] = followers
        self._dyn_index = np.array(pulled + followers, dtype=np.int64)
        n_dyn = self._dyn_index.size
        self._n_dyn = n_dyn
        self._lo = limits[self._dyn_index, 0].copy()
        self._hi = limits[self._dyn_index, 1].copy()

        # Per-joint inertia and damping, by joint type.
        kinds = [JOINT_NAMES[j].split(".")[1] for j in self._dyn_index]
        self._inertia = np.array([getattr(cfg, f"inertia_{k}_kgm2") for k in kinds])
        damping = np.array([getattr(cfg, f"damping_{k}_nms_per_rad") for k in kinds])
        self._damp_div = 1.0 + cfg.wire.dt_s / cfg.mech_substeps * damping / self._inertia

        # Passive stiffness (τ = −θ K − τ_pre, see the module notes) as its diagonal plus the
        # symmetric distal–middle coupling pairs; elementwise, so a batch of hands computes
        # bit for bit what single hands do.
        diag = np.zeros(n_dyn)
        self._preload = np.zeros(n_dyn)
        self._preload[:n_act] = cfg.preload_nm
        k_c, ratio = cfg.coupling_stiffness_nm_per_rad, cfg.follow_ratio
        for a, name in enumerate(cfg.actuators):
            if name.endswith(".mcp"):
                diag[a] = cfg.mcp_stiffness_nm_per_rad
        for f, a in enumerate(follower_of):
            own = cfg.distal_stiffness_nm_per_rad - k_c * (1.0 - ratio)
            diag[a] = own + k_c
            diag[n_act + f] = k_c / ratio
        self._diag_stiffness = diag
        self._coupling = k_c
        self._pair_pulled = np.array(follower_of, dtype=np.int64)  # dynamic index of the DIP

        # Tendon constants.
        w = cfg.wire
        self._area = w.area_m2
        self._length_m = w.length_m
        self._eps = w.max_recovery_strain
        self._e_m, self._e_a = w.martensite_modulus_gpa * 1e9, w.austenite_modulus_gpa * 1e9
        self._tendon_compliance = 1.0 / cfg.tendon_stiffness_n_per_m
        rest_force = cfg.rest_stress_mpa * 1e6 * self._area
        cold_compliance = w.length_m / (self._e_m * self._area) + self._tendon_compliance
        self._rest_extension = rest_force * cold_compliance
        self._arm = cfg.moment_arm_m

        self._tendon = TendonConstants(
            n_act=n_act,
            substeps=cfg.mech_substeps,
            dt_mech=w.dt_s / cfg.mech_substeps,
            length_m=self._length_m,
            eps=self._eps,
            e_m=self._e_m,
            e_a=self._e_a,
            area=self._area,
            stress_per_n=1e-6 / self._area,
            tendon_compliance=self._tendon_compliance,
            rest_extension=self._rest_extension,
            arm=self._arm,
            coupling=float(k_c),
        )
        self._joints = np.stack(
            [diag, self._preload, self._inertia, self._damp_div, self._lo, self._hi]
        )

        self.wires = SMAWireBank(w, (batch, n_act), ambient_c=ambient_c)
        self.angle_rad = np.zeros((batch, n_dyn))
        self.velocity_rad_s = np.zeros((batch, n_dyn))
        self.tension_n = np.zeros((batch, n_act))
        self.passive_pose_rad = np.zeros((batch, len(JOINT_NAMES)))
        self.time_s = np.zeros(batch)
        self.reset(ambient_c=ambient_c)

    # ------------------------------------------------------------------ geometry
    @property
    def joint_names(self) -> tuple[str, ...]:
        """The 20 joint names, in state order."""
        return JOINT_NAMES

    @property
    def actuated_limits_rad(self) -> FloatArray:
        """Lower and upper limit of each actuator's pulled joint (rad), (n_actuators, 2)."""
        return np.stack([self._lo[: self.n_actuators], self._hi[: self.n_actuators]], axis=1)

    def check_reference(self, angle_rad: ArrayLike) -> FloatArray:
        """``angle_rad`` (broadcast to (batch, n_actuators)) if inside the pulled joints'
        limits; otherwise a ``UserError`` naming the actuator and its range."""
        ref = np.broadcast_to(np.asarray(angle_rad, dtype=np.float64), self.wires.shape)
        lo, hi = self._lo[: self.n_actuators], self._hi[: self.n_actuators]
        ok = (ref >= lo) & (ref <= hi)
        if not bool(ok.all()):
            b, a = np.argwhere(~ok)[0]
            raise UserError(
                f"reference {math.degrees(float(ref[b, a])):.6g} deg for actuator "
                f"{self.actuator_names[a]!r} is outside its joint limits "
                f"[{math.degrees(lo[a]):.6g}, {math.degrees(hi[a]):.6g}] deg"
            )
        return np.array(ref)

    # ------------------------------------------------------------------ state views
    @property
    def actuated_angles_rad(self) -> FloatArray:
        """Angle of each actuator's pulled joint (rad), (batch, n_actuators); a copy."""
        return self.angle_rad[:, : self.n_actuators].copy()

    @property
    def follower_angles_rad(self) -> FloatArray:
        """Middle-knuckle angle dragged by each actuator (rad), NaN for knuckle units."""
        out = np.full((self.batch, self.n_actuators), np.nan)
        mask = self.follower_joint_index >= 0
        out[:, mask] = self.angle_rad[:, self.n_actuators :]
        return out

    @property
    def joint_angles_rad(self) -> FloatArray:
        """All 20 joint angles (rad), (batch, 20), in ``JOINT_NAMES`` order; a copy."""
        full = self.passive_pose_rad.copy()
        full[:, self._dyn_index] = self.angle_rad
        return full

    @property
    def wire_stress_mpa(self) -> FloatArray:
        """Tensile stress in each wire (MPa), (batch, n_actuators)."""
        return self.tension_n / self._area * 1e-6

    def set_passive_pose(self, angles_rad: ArrayLike) -> None:
        """Set the pose of the joints no wire moves (rad, (20,) or (batch, 20)); the entries
        of dynamic joints are ignored. Angles outside the limits raise ``UserError``."""
        pose = np.broadcast_to(np.asarray(angles_rad, dtype=np.float64), (self.batch, 20))
        limits = self.config.limits_rad()
        bad = ~((pose >= limits[:, 0]) & (pose <= limits[:, 1]))
        if bad.any():
            j = int(np.argwhere(bad)[0][1])
            raise UserError(f"passive pose of {JOINT_NAMES[j]} is outside its joint limits")
        self.passive_pose_rad = np.array(pose)

    # ------------------------------------------------------------------ dynamics
    def _tension(self, xi: FloatArray, pulled_rad: FloatArray) -> FloatArray:
        """Tendon tension (N) from the wires' martensite fraction and the pulled angles
        (``tendon_tension`` per wire)."""
        xi_b, theta_b = np.broadcast_arrays(np.asarray(xi, float), np.asarray(pulled_rad, float))
        out = np.empty(xi_b.shape)
        for idx in np.ndindex(xi_b.shape):
            out[idx] = tendon_tension(float(xi_b[idx]), float(theta_b[idx]), self._tendon)
        return out

    def reset(self, *, ambient_c: ArrayLike = 20.0, mask: NDArray[np.bool_] | None = None) -> None:
        """Put hands (all, or those in ``mask``) at the rest pose with cold wires at the
        ambient temperature (°C)."""
        sel = np.ones(self.batch, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        amb = np.broadcast_to(np.asarray(ambient_c, dtype=np.float64), (self.batch,))
        self.angle_rad[sel] = 0.0
        self.velocity_rad_s[sel] = 0.0
        self.time_s[sel] = 0.0
        rest = self._tension(
            np.ones((self.batch, self.n_actuators)), self.angle_rad[:, : self.n_actuators]
        )
        self.tension_n[sel] = rest[sel]
        wire_mask = np.broadcast_to(sel[:, None], self.wires.shape)
        self.wires.reset(
            ambient_c=np.broadcast_to(amb[:, None], self.wires.shape),
            stress_mpa=self.wire_stress_mpa,
            mask=wire_mask,
        )

    def step(self, duty: ArrayLike, ambient_c: ArrayLike) -> FloatArray:
        """Advance every hand by one ``dt_s`` (1 ms by default).

        ``duty``: PWM duty 0–1 per wire, broadcast to (batch, n_actuators); ``ambient_c``:
        ambient temperature (°C), a scalar or one per hand (batch,), may change at any step.
        Returns the pulled joints' angles (rad), (batch, n_actuators), a copy.
        """
        return self.advance(duty, ambient_c, 1)

    def advance(self, duty: ArrayLike, ambient_c: ArrayLike, n_steps: int) -> FloatArray:
        """Hold ``duty`` and ``ambient_c`` (as in ``step``) for ``n_steps`` steps; return the
        pulled angles (rad), (batch, n_actuators).

        Each step: 1. the wires' heat balance and phase change under the last step's tendon
        stress (``wire_kernels.wire_step``), then ``mech_substeps`` times 2. the tendon tension,
        3. the torques of tendon, return rubber and coupling rubber, 4. semi-implicit Euler
        with implicit damping and hard stops (``hand_kernels.advance_kernel``, compiled by numba).
        """
        if not (isinstance(n_steps, int | np.integer) and n_steps >= 1):
            raise UserError(f"n_steps={n_steps!r} must be an integer of at least 1")
        n_steps = int(n_steps)
        shape = self.wires.shape
        duty_arr, amb = _field(duty, shape), _field(ambient_c, shape, per_hand=True)
        if duty_arr is None or amb is None:
            raise UserError(
                f"duty {np.shape(duty)} and ambient_c {np.shape(ambient_c)} must broadcast to "
                f"(batch, n_actuators) = {shape} (ambient_c may also be (batch,))"
            )
        wire = self.wires.state.copy()  # arrays handed out before keep their values
        theta, omega = self.angle_rad.copy(), self.velocity_rad_s.copy()
        tension, time_s = self.tension_n.copy(), self.time_s.copy()
        valid = advance_kernel(
            n_steps,
            duty_arr,
            amb,
            wire,
            theta,
            omega,
            tension,
            time_s,
            self._joints,
            self._pair_pulled,
            self._tendon,
            self.wires.constants,
        )
        if not valid:  # nothing changed; name the bad value
            check_duty(duty_arr)
            check_temperature("ambient_c", amb)
            raise UserError("duty must lie in [0, 1] and ambient_c in [-100, 1000] C")
        self.wires.state = wire
        self.angle_rad, self.velocity_rad_s = theta, omega
        self.tension_n, self.time_s = tension, time_s
        return theta[:, : self.n_actuators].copy()

    def kernel_constants(self) -> tuple[FloatArray, NDArray[np.int64], TendonConstants]:
        """The joint table, the distal-pair index and the tendon constants that
        ``hand_kernels.advance_kernel`` takes after the state arrays: for a caller that fuses
        the kernel into its own compiled step on this hand's state (``envs.sma_hand``)."""
        return self._joints, self._pair_pulled, self._tendon

    def get_state(self) -> dict[str, FloatArray]:
        """A copy of the complete state (arrays only: fits a safetensors checkpoint)."""
        state = {f"wire.{k}": v for k, v in self.wires.get_state().items()}
        state.update(
            angle_rad=self.angle_rad.copy(),
            velocity_rad_s=self.velocity_rad_s.copy(),
            tension_n=self.tension_n.copy(),
            passive_pose_rad=self.passive_pose_rad.copy(),
            time_s=self.time_s.copy(),
        )
        return state

    def set_state(self, state: dict[str, FloatArray]) -> None:
        """Restore a state from ``get_state`` (same batch and actuators)."""
        self.wires.set_state({k[5:]: v for k, v in state.items() if k.startswith("wire.")})
        for key in ("angle_rad", "velocity_rad_s", "tension_n", "passive_pose_rad", "time_s"):
            current = getattr(self, key)
            setattr(self, key, np.array(state[key], dtype=np.float64).reshape(current.shape))
