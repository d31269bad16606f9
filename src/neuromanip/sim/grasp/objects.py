"""Grasp objects of one size and different compliance (Matsuoka 1995, sections 2.1-2.3).

Every object is the same capsule (radius, length and mass are the hand's, see
``GraspHandConfig``): only the surface compliance differs, as in the paper's "eight
different objects of the same size and different compressibilities".

Compliance model (MuJoCo direct solref form)
    An object is a rigid core with a compliant surface: the normal contact force is a
    spring-damper on the contact's penetration r (m) and its rate v (m/s),

        F = K r + C v,      K = ``stiffness_n_per_m``,  C = 2 ζ sqrt(K m)

    (ζ = ``damping_ratio`` on the object's mass m: ζ = 1 leaves no rebound, as foams and
    rubbers show when pressed slowly). MuJoCo does not take N/m: its direct form
    ``solref = (-s, -c)`` sets the *reference acceleration* a_ref = -(c/d) v - (s/d) r of
    a contact with constant impedance d (``solimp = (d, d, …)``), and the solver's
    regulariser for that row is R = (1 - d)/d · A, with A MuJoCo's approximation of the
    inverse inertia seen by the contact (``efc_diagApprox``: the translational
    ``body_invweight0`` of the two bodies, 1/kg, fixed at compile time). At rest the row's
    force is f = -(s/d) r / R, so the static stiffness is s / ((1 - d) A), and likewise the
    damping. The mapping used here is therefore

        s = K (1 - d) A,      c = C (1 - d) A,      A = w(body 1) + w(body 2)

    evaluated per contact pair (each finger phalanx has its own w), so a phalanx pressing
    the object with 1 N compresses it by 1/K m whatever the phalanx (MuJoCo's default
    compile-time diagonal; not with the ``diagexact`` flag). Tests in
    ``tests/test_grasp_sim.py`` check it to 1e-4 on a resting body and to 1 % on the
    hand's loaded finger contacts.

    Only the statics are exact. Dynamically the contact row also carries an inertia
    1/R = d / ((1 − d) A), with d = 0.9 nine times the lighter body's mass, so contact
    transients are slower than a physical spring–mass (lower d is closer but made the
    grasp simulation unstable when tried: 0.2 crushed hard objects numerically). The
    curls and grasps are slow (seconds), where this does not matter.

Catalogue (``TRAINING_OBJECTS``, ``TEST_OBJECTS``, ``NEW_OBJECT``)
    The stiffnesses of a 60 mm object span soft foam to hard rubber. A block of modulus E
    and size D compressed across its size has K ≈ E·D: a 60 mm ball of soft polyurethane
    foam (E ≈ 3-10 kPa) gives 200-600 N/m, a stress ball about 100 N/m, solid silicone
    rubber (E ≈ 1-5 MPa) 10^4 N/m and more. The eight training objects are log-spaced by
    factors of 2 from 100 to 12,800 N/m; the four test objects sit between them (geometric
    means, not used in training); the new object for the adaptation experiment is far
    softer than any of them (15 N/m, an ultra-soft foam or a half-inflated balloon): the
    curling finger hardly slows on it and folds fully, reading about 9 of 127.
    The linear spring is a small-strain model: the softest training object is compressed
    about 35 mm by a curl (the finger's 5 N on 100 N/m), where real foam would densify.

    Mass (0.1 kg) and size are the hand's (``GraspHandConfig``), equal for all objects;
    friction 0.8 (rubber on rubber), crush strain 0.3 (compression above 30 % of the
    radius damages the object: used to define the optimal grasp, not simulated).
"""

from __future__ import annotations

import dataclasses
import math

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError


@dataclasses.dataclass(frozen=True)
class ObjectSpec(Knobs):
    """One grasp object: its name and surface compliance (its size and mass are shared)."""

    name: str = knob("object", "label used in results and figures")
    stiffness_n_per_m: float = knob(
        1000.0, "normal contact stiffness K of the surface (N/m)", range=(1e-3, 1e6)
    )
    damping_ratio: float = knob(
        1.0,
        "contact damping ratio zeta on the object's mass: C = 2 zeta sqrt(K m)",
        range=(0.0, 10.0),
    )
    friction: float = knob(
        0.8,
        "Coulomb friction coefficient against the hand's rubber pads (rubber on rubber)",
        range=(0.0, 5.0),
    )
    crush_strain: float = knob(
        0.3,
        "compression / radius above which the object counts as crushed (damaged)",
        range=(0.0, 1.0),
    )

    def __post_init__(self) -> None:
        """Name and numbers first (a clear error for a wrong type, NaN or a negative
        stiffness), then the declared ranges, each error naming the object."""
        owner = f"ObjectSpec({self.name!r})"
        if not isinstance(self.name, str) or not self.name:
            raise UserError(f"{owner}: name={self.name!r} must be a non-empty string")
        for field in ("stiffness_n_per_m", "damping_ratio", "friction", "crush_strain"):
            value = getattr(self, field)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise UserError(f"{owner}: {field}={value!r} must be a finite number")
        if self.stiffness_n_per_m <= 0:
            raise UserError(
                f"{owner}: stiffness_n_per_m={self.stiffness_n_per_m!r} must be positive "
                "(a physical stiffness in N/m; allowed range (0, 1e6])"
            )
        try:
            super().__post_init__()
        except UserError as exc:  # the declared checks name the class; name the object
            raise UserError(str(exc).replace("ObjectSpec:", f"{owner}:", 1)) from None

    def damping_n_s_per_m(self, mass_kg: float) -> float:
        """Contact damping C = 2 ζ sqrt(K m) (N s/m) for an object of ``mass_kg``."""
        return 2.0 * self.damping_ratio * math.sqrt(self.stiffness_n_per_m * mass_kg)


def direct_solref(
    stiffness_n_per_m: float, damping_n_s_per_m: float, *, inv_weight: float, impedance: float
) -> tuple[float, float]:
    """MuJoCo direct-form ``solref`` (negative numbers) for a physical stiffness and damping.

    ``inv_weight`` is A = w(body 1) + w(body 2) (1/kg, MuJoCo's ``body_invweight0``
    translational entries) and ``impedance`` the constant d of ``solimp = (d, d, …)``:
    s = K (1 - d) A and c = C (1 - d) A (see the module docstring).
    """
    if inv_weight <= 0:
        raise ValueError(f"inv_weight must be positive, got {inv_weight!r}")
    if not 0 < impedance < 1:
        raise ValueError(f"impedance must lie in (0, 1), got {impedance!r}")
    scale = (1.0 - impedance) * inv_weight
    return (-stiffness_n_per_m * scale, -damping_n_s_per_m * scale)


def _catalogue(prefix: str, stiffnesses: tuple[float, ...]) -> tuple[ObjectSpec, ...]:
    return tuple(
        ObjectSpec(name=f"{prefix}{i + 1}_{k:g}Npm", stiffness_n_per_m=k)
        for i, k in enumerate(stiffnesses)
    )


TRAINING_STIFFNESS_N_PER_M: tuple[float, ...] = tuple(100.0 * 2.0**i for i in range(8))
"""100, 200, … 12,800 N/m: soft foam to hard rubber, factors of 2."""

TEST_STIFFNESS_N_PER_M: tuple[float, ...] = (141.0, 566.0, 2263.0, 9051.0)
"""Geometric means between training neighbours (100·2^0.5, 400·2^0.5, …), never trained on."""

NEW_OBJECT_STIFFNESS_N_PER_M: float = 15.0
"""The dramatically softer object of the adaptation experiment (section 2.1.1)."""

TRAINING_OBJECTS: tuple[ObjectSpec, ...] = _catalogue("train", TRAINING_STIFFNESS_N_PER_M)
TEST_OBJECTS: tuple[ObjectSpec, ...] = _catalogue("test", TEST_STIFFNESS_N_PER_M)
NEW_OBJECT: ObjectSpec = ObjectSpec(
    name="new_15Npm", stiffness_n_per_m=NEW_OBJECT_STIFFNESS_N_PER_M
)
