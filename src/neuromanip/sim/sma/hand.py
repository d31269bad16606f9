"""SMA-actuated humanoid hand (seed 002, section 2): 20 kinematic degrees of freedom, 8 of
them driven by Flexinol wires pulling tendons against rubber return springs.

Kinematic model (20 DOF)
    Five digits (thumb, index, middle, ring, little), four joints each, ordered digit by
    digit as ``abd`` (sideways, at the knuckle), ``mcp`` (knuckle flexion), ``pip``
    (middle knuckle) and ``dip`` (upper, distal knuckle): section 8's "first joint with two
    degrees of freedom, the other two planar". For the thumb the same four slots stand for
    CMC abduction, CMC flexion, MCP and IP. All angles in rad; 0 is the rest pose (digits
    straight, no spread), flexion is positive. ``JOINT_NAMES`` lists them.

Actuation (8 of the 20, configurable by ``HandConfig.actuators``)
    The seed drives eight freedoms and pulls "only the upper knuckle, and across the rubber
    it will pull up the middle knuckle too" (DIP is not controlled separately). The
    default assignment is two wires per long finger: ``<finger>.mcp`` pulls the knuckle
    (MCP) directly and ``<finger>.distal`` pulls the distal phalanx (DIP); a coupling rubber
    between the distal and middle phalanx drags the middle knuckle (PIP) along, which
    settles at ``follow_ratio`` × the distal angle. The thumb and the sideways joints are
    kinematic only: they hold their pose (``set_passive_pose``).

Mechanics of one actuator
    Tendon path: flexing the pulled joint by θ shortens the wire path by r θ (moment arm r).
    Wire + tendon act as a tension-only spring whose natural length is the wire's
    phase-dependent length L(ξ) = L_M (1 − ε_L (1 − ξ)):

        F = max(0, e) / c(ξ),   e = e_rest + L_M − L(ξ) − r θ,   c = L(ξ)/(E(ξ) A) + 1/k_t

    with k_t the tendon stiffness. A rubber return spring with preload holds each pulled
    joint against its tendon: τ_spring = −τ_pre − k θ (plus the coupling rubber
    k_c (θ_dip − θ_pip) for distal units). The preload and rate are set from two wire
    stresses: ``rest_stress_mpa`` at θ = 0 (the bias that re-stretches the cold wire;
    Dynalloy's cooling deformation stress ~70 MPa) and ``limit_stress_mpa`` at the joint's
    upper limit, so the cold wire (ξ = 1) is in equilibrium exactly at the rest pose.
    Each dynamic joint: I θ'' = τ_tendon + τ_spring − b θ', integrated by semi-implicit
    Euler with implicit damping at the wire's ``dt_s`` (1 ms), ``mech_substeps`` times per
    step; the joint limits are hard inelastic stops. The wire stress of one step feeds the
    next step's stress-shifted transformation temperatures (a 1 ms lag).

Use by a controller
    ``step(duty, ambient_c)`` advances one ``dt_s`` with a PWM duty (0–1) per wire and
    returns the angles of the pulled joints (the controlled angles, rad); ``advance``
    holds a duty for several steps (a 50 Hz controller over the 1 kHz model).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.config import check_range, knob
from neuromanip.errors import UserError
from neuromanip.sim.jit import njit
from neuromanip.sim.sma.wire import (
    SMAWireBank,
    WireConfig,
    WireConstants,
    check_duty,
    check_temperature,
    wire_update,
)

FloatArray = NDArray[np.float64]

DIGITS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "little")
JOINTS: tuple[str, ...] = ("abd", "mcp", "pip", "dip")
JOINT_NAMES: tuple[str, ...] = tuple(f"{d}.{j}" for d in DIGITS for j in JOINTS)
ACTUATOR_KINDS: tuple[str, ...] = ("mcp", "distal")
DEFAULT_ACTUATORS: tuple[str, ...] = tuple(
    f"{finger}.{kind}"
    for finger in ("index", "middle", "ring", "little")
    for kind in ACTUATOR_KINDS
)
VALID_ACTUATORS: tuple[str, ...] = tuple(f"{d}.{k}" for d in DIGITS for k in ACTUATOR_KINDS)
DEFAULT_WIRE = WireConfig()


def joint_index(name: str) -> int:
    """Index of joint ``name`` (e.g. ``"index.pip"``) in the 20-DOF vector."""
    try:
        return JOINT_NAMES.index(name)
    except ValueError:
        raise UserError(
            f"unknown joint {name!r}; valid joints are {', '.join(JOINT_NAMES)}"
        ) from None


@dataclasses.dataclass(frozen=True)
class HandConfig:
    """The SMA hand's mechanism. Geometry of a human-sized copper hand (seed: copper)."""

    wire: WireConfig = knob(  # noqa: RUF009 (a frozen dataclass is an immutable default)
        DEFAULT_WIRE, "the SMA wire of every actuator (Flexinol 0.006 in HT, 0.2 m)"
    )
    actuators: tuple[str, ...] = knob(
        DEFAULT_ACTUATORS,
        "driven freedoms, '<digit>.mcp' or '<digit>.distal' (seed: 8 of 20, DIP via rubber)",
    )
    moment_arm_m: float = knob(
        4e-3,
        "tendon moment arm at the pulled joint (m); 4 mm x 100 deg = 7 mm of the 8 mm stroke",
    )
    tendon_stiffness_n_per_m: float = knob(
        2000.0, "series stiffness of the tendon line (N/m): ~0.3 mm braided line, 0.1 m"
    )
    rest_stress_mpa: float = knob(
        70.0, "wire stress at the rest pose (MPa); Dynalloy's cooling deformation stress"
    )
    limit_stress_mpa: float = knob(
        150.0,
        "wire stress holding the pulled joint at its upper limit (MPa); below Dynalloy's "
        "172 MPa cycling limit",
    )
    coupling_stiffness_nm_per_rad: float = knob(
        2e-3, "rubber between distal and middle phalanx (N m/rad)"
    )
    follow_ratio: float = knob(
        0.8, "steady middle-knuckle angle / distal-knuckle angle of a distal unit (-)"
    )
    abd_limit_rad: float = knob(math.radians(20.0), "sideways range, symmetric (rad): 20 deg")
    mcp_limit_rad: float = knob(math.radians(100.0), "knuckle flexion limit (rad): 100 deg")
    pip_limit_rad: float = knob(math.radians(110.0), "middle knuckle flexion limit (rad)")
    dip_limit_rad: float = knob(math.radians(100.0), "distal knuckle flexion limit (rad)")
    inertia_mcp_kgm2: float = knob(
        5e-5, "inertia about the knuckle (kg m^2): 20 g copper finger, 90 mm, m l^2/3"
    )
    inertia_pip_kgm2: float = knob(7e-6, "inertia about the middle knuckle (kg m^2): 10 g, 45 mm")
    inertia_dip_kgm2: float = knob(1e-6, "inertia about the distal knuckle (kg m^2): 5 g, 25 mm")
    damping_mcp_nms_per_rad: float = knob(
        1.5e-3, "knuckle damping (N m s/rad): ~0.7 of critical for the stiff tendon mode"
    )
    damping_pip_nms_per_rad: float = knob(1.5e-4, "middle knuckle damping (N m s/rad)")
    damping_dip_nms_per_rad: float = knob(
        2e-4, "distal knuckle damping (N m s/rad): ~0.6 of critical for the tendon mode"
    )
    mech_substeps: int = knob(1, "mechanical sub-steps per thermal step (-)")

    def __post_init__(self) -> None:
        owner = "HandConfig"
        if not isinstance(self.actuators, tuple) or not self.actuators:
            raise UserError(f"{owner}: actuators must be a non-empty tuple of names")
        for name in self.actuators:
            if name not in VALID_ACTUATORS:
                raise UserError(
                    f"{owner}: actuator {name!r} is not allowed; choose from "
                    f"{', '.join(VALID_ACTUATORS)}"
                )
        if len(set(self.actuators)) != len(self.actuators):
            raise UserError(f"{owner}: actuators {self.actuators!r} name one freedom twice")
        check_range(owner, "moment_arm_m", self.moment_arm_m, 1e-4, 0.1)
        check_range(owner, "tendon_stiffness_n_per_m", self.tendon_stiffness_n_per_m, 1.0, 1e9)
        check_range(owner, "rest_stress_mpa", self.rest_stress_mpa, 0.0, 600.0)
        check_range(owner, "limit_stress_mpa", self.limit_stress_mpa, self.rest_stress_mpa, 600)
        check_range(owner, "follow_ratio", self.follow_ratio, 0.01, 1.0)
        check_range(
            owner, "coupling_stiffness_nm_per_rad", self.coupling_stiffness_nm_per_rad, 0, 1
        )
        for name in ("abd_limit_rad", "mcp_limit_rad", "pip_limit_rad", "dip_limit_rad"):
            check_range(owner, name, getattr(self, name), 1e-3, math.pi)
        for joint in ("mcp", "pip", "dip"):
            name = f"inertia_{joint}_kgm2"
            check_range(owner, name, getattr(self, name), 1e-12, 1.0)
            name = f"damping_{joint}_nms_per_rad"
            check_range(owner, name, getattr(self, name), 0.0, 10.0)
        check_range(owner, "mech_substeps", self.mech_substeps, 1, 1000)
        if any(a.endswith(".distal") for a in self.actuators):
            own = self.distal_stiffness_nm_per_rad - self.coupling_stiffness_nm_per_rad * (
                1.0 - self.follow_ratio
            )
            if own <= 0.0:
                raise UserError(
                    f"{owner}: coupling_stiffness_nm_per_rad="
                    f"{self.coupling_stiffness_nm_per_rad!r} is too stiff for the return "
                    f"spring ({self.distal_stiffness_nm_per_rad:.3g} N m/rad) at "
                    f"follow_ratio={self.follow_ratio!r}"
                )

    @property
    def preload_nm(self) -> float:
        """Return-spring torque at the rest pose, σ_rest A r (N m)."""
        return self.rest_stress_mpa * 1e6 * self.wire.area_m2 * self.moment_arm_m

    def _spring_rate(self, limit_rad: float) -> float:
        span = (self.limit_stress_mpa - self.rest_stress_mpa) * 1e6 * self.wire.area_m2
        return span * self.moment_arm_m / limit_rad

    @property
    def mcp_stiffness_nm_per_rad(self) -> float:
        """Return-spring rate of a pulled knuckle (N m/rad)."""
        return self._spring_rate(self.mcp_limit_rad)

    @property
    def distal_stiffness_nm_per_rad(self) -> float:
        """Static return rate of a pulled distal knuckle, coupling included (N m/rad)."""
        return self._spring_rate(self.dip_limit_rad)

    def limits_rad(self) -> FloatArray:
        """Lower and upper limit of each of the 20 joints (rad), shape (20, 2)."""
        per_joint = {
            "abd": (-self.abd_limit_rad, self.abd_limit_rad),
            "mcp": (0.0, self.mcp_limit_rad),
            "pip": (0.0, self.pip_limit_rad),
            "dip": (0.0, self.dip_limit_rad),
        }
        return np.array([per_joint[name.split(".")[1]] for name in JOINT_NAMES])


class TendonConstants(NamedTuple):
    """Constants of the hand's tendons and joints read by the kernel (plain numbers)."""

    n_act: int  # actuators (the first n_act dynamic joints are the pulled ones)
    substeps: int  # mechanical sub-steps per thermal step
    dt_mech: float  # mechanical step (s)
    length_m: float  # cold wire length L_M (m)
    eps: float  # usable recovery strain ε_L (-)
    e_m: float  # martensite modulus (Pa)
    e_a: float  # austenite modulus (Pa)
    area: float  # wire cross-section (m²)
    stress_per_n: float  # 1e-6 / area: tension (N) to stress (MPa)
    tendon_compliance: float  # 1/k_t (m/N)
    rest_extension: float  # spring extension at rest (m)
    arm: float  # moment arm r (m)
    coupling: float  # distal-middle rubber k_c (N m/rad)


@njit(cache=True)
def tendon_tension(xi: float, pulled_rad: float, c: TendonConstants) -> float:
    """Tendon tension (N) from a wire's martensite fraction and its pulled angle (module
    notes: F = max(0, e)/c(ξ))."""
    natural = c.length_m * (1.0 - c.eps * (1.0 - xi))
    modulus = c.e_a + (c.e_m - c.e_a) * xi
    compliance = natural / (modulus * c.area) + c.tendon_compliance
    extension = c.rest_extension + (c.length_m - natural) - c.arm * pulled_rad
    return max(extension, 0.0) / compliance


@njit(cache=True)
def _valid_drive(duty: FloatArray, ambient_c: FloatArray) -> bool:
    """Every duty in [0, 1] and every ambient in [-100, 1000] C (NaN fails), as
    ``sma_wire.check_duty`` / ``check_temperature`` demand."""
    for b in range(duty.shape[0]):
        for a in range(duty.shape[1]):
            if not (0.0 <= duty[b, a] <= 1.0 and -100.0 <= ambient_c[b, a] <= 1000.0):
                return False
    return True


@njit(cache=True)
def _advance_kernel(
    n_steps: int,
    duty: FloatArray,
    ambient_c: FloatArray,
    wire: FloatArray,
    theta: FloatArray,
    omega: FloatArray,
    tension: FloatArray,
    time_s: FloatArray,
    joints: FloatArray,
    pair_pulled: NDArray[np.int64],
    c: TendonConstants,
    k: WireConstants,
) -> bool:
    """``n_steps`` thermal steps of every hand, in place. ``duty``, ``ambient_c``,
    ``tension``: (batch, n_act); ``wire``: the wire state matrix (rows
    ``sma_wire.STATE_ROWS``, batch·n_act columns); ``theta``, ``omega``: (batch,
    n_dyn); ``joints`` rows: stiffness diagonal, preload, inertia, damping divisor, lower
    and upper limit (6, n_dyn). Returns False, changing nothing, if a duty or an ambient is
    out of range (``_valid_drive``)."""
    if not _valid_drive(duty, ambient_c):
        return False
    batch, n_dyn = theta.shape
    n_act = c.n_act
    torque = np.empty(n_dyn)
    for _ in range(n_steps):
        for b in range(batch):
            # 1. wires: heat balance and phase change under last step's tendon stress
            for a in range(n_act):
                i = b * n_act + a
                wire_update(wire, i, duty[b, a], ambient_c[b, a], tension[b, a] * c.stress_per_n, k)
            for _sub in range(c.substeps):
                # 2. tendon tension from the wire's natural length and the joint angle
                for a in range(n_act):
                    tension[b, a] = tendon_tension(wire[1, b * n_act + a], theta[b, a], c)
                # 3. torques: tendon, preloaded return rubber, distal-middle coupling rubber
                for j in range(n_dyn):
                    torque[j] = -theta[b, j] * joints[0, j] - joints[1, j]
                for a in range(n_act):
                    torque[a] += c.arm * tension[b, a]
                for f in range(pair_pulled.size):
                    dip = pair_pulled[f]
                    pulled_dip = theta[b, dip]
                    torque[dip] += c.coupling * theta[b, n_act + f]
                    torque[n_act + f] += c.coupling * pulled_dip
                # 4. semi-implicit Euler, damping implicit; hard inelastic stops at the limits
                for j in range(n_dyn):
                    w = (omega[b, j] + c.dt_mech * torque[j] / joints[2, j]) / joints[3, j]
                    t_new = theta[b, j] + c.dt_mech * w
                    clipped = min(max(t_new, joints[4, j]), joints[5, j])
                    omega[b, j] = w * (1.0 if clipped == t_new else 0.0)
                    theta[b, j] = clipped
            time_s[b] = time_s[b] + k.dt
    return True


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
    """``batch`` SMA hands stepped together (float64; the 1 kHz loop is ``_advance_kernel``).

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
        stress (``sma_wire.wire_step``), then ``mech_substeps`` times 2. the tendon tension,
        3. the torques of tendon, return rubber and coupling rubber, 4. semi-implicit Euler
        with implicit damping and hard stops (``_advance_kernel``, compiled by numba).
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
        valid = _advance_kernel(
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
