"""The SMA-actuated humanoid hand's layout and configuration (seed 002, section 2): 20
kinematic degrees of freedom, 8 of them driven by Flexinol wires pulling tendons against
rubber return springs (light: no numba import; the simulator is ``neuromanip.sim.sma.hand``).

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
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from neuromanip.config import Knobs, check_range, knob
from neuromanip.errors import UserError
from neuromanip.sim.sma.datasheet import WireConfig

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
class HandConfig(Knobs):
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
        range=(1e-4, 0.1),
    )
    tendon_stiffness_n_per_m: float = knob(
        2000.0,
        "series stiffness of the tendon line (N/m): ~0.3 mm braided line, 0.1 m",
        range=(1.0, 1e9),
    )
    rest_stress_mpa: float = knob(
        70.0,
        "wire stress at the rest pose (MPa); Dynalloy's cooling deformation stress",
        range=(0.0, 600.0),
    )
    limit_stress_mpa: float = knob(
        150.0,
        "wire stress holding the pulled joint at its upper limit (MPa); below Dynalloy's "
        "172 MPa cycling limit",
    )
    coupling_stiffness_nm_per_rad: float = knob(
        2e-3, "rubber between distal and middle phalanx (N m/rad)", range=(0, 1)
    )
    follow_ratio: float = knob(
        0.8,
        "steady middle-knuckle angle / distal-knuckle angle of a distal unit (-)",
        range=(0.01, 1.0),
    )
    abd_limit_rad: float = knob(
        math.radians(20.0), "sideways range, symmetric (rad): 20 deg", range=(1e-3, math.pi)
    )
    mcp_limit_rad: float = knob(
        math.radians(100.0), "knuckle flexion limit (rad): 100 deg", range=(1e-3, math.pi)
    )
    pip_limit_rad: float = knob(
        math.radians(110.0), "middle knuckle flexion limit (rad)", range=(1e-3, math.pi)
    )
    dip_limit_rad: float = knob(
        math.radians(100.0), "distal knuckle flexion limit (rad)", range=(1e-3, math.pi)
    )
    inertia_mcp_kgm2: float = knob(
        5e-5,
        "inertia about the knuckle (kg m^2): 20 g copper finger, 90 mm, m l^2/3",
        range=(1e-12, 1.0),
    )
    inertia_pip_kgm2: float = knob(
        7e-6, "inertia about the middle knuckle (kg m^2): 10 g, 45 mm", range=(1e-12, 1.0)
    )
    inertia_dip_kgm2: float = knob(
        1e-6, "inertia about the distal knuckle (kg m^2): 5 g, 25 mm", range=(1e-12, 1.0)
    )
    damping_mcp_nms_per_rad: float = knob(
        1.5e-3,
        "knuckle damping (N m s/rad): ~0.7 of critical for the stiff tendon mode",
        range=(0.0, 10.0),
    )
    damping_pip_nms_per_rad: float = knob(
        1.5e-4, "middle knuckle damping (N m s/rad)", range=(0.0, 10.0)
    )
    damping_dip_nms_per_rad: float = knob(
        2e-4,
        "distal knuckle damping (N m s/rad): ~0.6 of critical for the tendon mode",
        range=(0.0, 10.0),
    )
    mech_substeps: int = knob(1, "mechanical sub-steps per thermal step (-)", range=(1, 1000))

    def check(self) -> None:
        """Valid, distinct actuators; the limit stress above the rest stress; a coupling
        rubber softer than the distal return spring."""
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
        check_range(owner, "limit_stress_mpa", self.limit_stress_mpa, self.rest_stress_mpa, 600)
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
