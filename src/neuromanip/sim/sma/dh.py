"""Denavit–Hartenberg model of the SMA hand (seed 002, section 8, Eq. 14–20).

The seed's assumptions, as built here
    * One common base frame for all digits, frame 0 at the wrist (joint 0); every pose is
      given with respect to it (Eq. 20).
    * Each digit has three joints; the first has two degrees of freedom (lateral
      ``abd``, then flexion ``mcp``), the other two (``pip``, ``dip``) one each. With joint
      0 that makes five transforms per digit, ``T = A₁⁰(q₁) A₂¹(q₂) A₃²(q₃) A₄³(q₄)
      A₅⁴(q₅)`` (Eq. 18): q₁ the wrist (joint 0), q₂ the lateral and q₃ the flexion of the
      first joint ("joint 2 has two transformation matrices and frames"), q₄ and q₅ the
      middle and distal knuckles. Frame 5's origin is the fingertip, P = T X¹⁵ (Eq. 19).
    * Along a digit d = 0 and a = the link length; the twist α is non-zero only at the
      base frame (α₁) and at the first joint (α₂ = −90°, from the lateral to the flexion
      axis).
    * Each transform is the standard DH matrix of Eq. 15,
      ``A = Rz(θ) Tz(d) Tx(a) Rx(α)``; joint i turns about z_{i−1}, its link runs along x_i.

Frames
    World = the hand frame of ``sim.sma.geometry`` (the camera scene): wrist at the origin,
    fingers along +z at rest, palm facing −y, index at −x. Frame 0 sits at the wrist with
    z₀ = world +x (the wrist's flexion axis, across the palm), x₀ = world +z (along the
    palm), y₀ = world −y. For the four long fingers the base transform A₁⁰ then reads
    θ₁ = q_wrist, d₁ = the finger's sideways position x_d (along the wrist axis), a₁ = l₀ =
    the palm length to the knuckle (the seed's l₀) and α₁ = +90° (the lateral axis, world
    +y). Positive angles follow ``sim.sma.hand``: flexion turns a digit towards the palm
    (world −y), a positive ``abd`` towards the little finger (+x), a positive wrist angle
    turns the hand towards the palm.

The thumb
    The seed's Eq. 20 lists four fingers. The camera scene's thumb (``HandGeometry``) has a
    tilted base whose lateral (CMC abduction) axis does not meet the common normal from the
    wrist axis at the CMC joint, so the exact DH form needs one offset along that axis,
    d₂ ≈ 11 mm for the default geometry: the only non-zero d after the base frame. With it
    the DH hand reproduces ``geometry.forward_kinematics`` for all five digits (tested
    to 1e-12 m).

Angles
    The 20 angles are taken in ``hand_config.JOINT_NAMES`` order (digit by digit ``abd``,
    ``mcp``, ``pip``, ``dip``); DH joint variables are θ = θ_offset + q. All kinematics is
    batched numpy over any leading axes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError
from neuromanip.sim.sma.geometry import HandGeometry
from neuromanip.sim.sma.hand_config import DIGITS, JOINT_NAMES

FloatArray = NDArray[np.float64]

#: The five DH joint variables of one digit (Eq. 18: q₁ … q₅).
DH_JOINTS: tuple[str, ...] = ("wrist", "abd", "mcp", "pip", "dip")
N_DIGITS = len(DIGITS)
N_DH = len(DH_JOINTS)

#: Rotation of frame 0 in the world (columns: x₀, y₀, z₀ in world coordinates).
WORLD_FROM_BASE_ROTATION: FloatArray = np.array(
    [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]
)

_Table = tuple[tuple[float, ...], ...]


def dh_matrix(
    theta_rad: ArrayLike, d_m: ArrayLike, a_m: ArrayLike, alpha_rad: ArrayLike
) -> FloatArray:
    """Eq. 15: the standard DH transform Rz(θ) Tz(d) Tx(a) Rx(α), batched → (..., 4, 4)."""
    theta, d, a, alpha = np.broadcast_arrays(
        *(np.asarray(v, dtype=np.float64) for v in (theta_rad, d_m, a_m, alpha_rad))
    )
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    out = np.zeros((*theta.shape, 4, 4))
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2], out[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    out[..., 1, 0], out[..., 1, 1], out[..., 1, 2], out[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    out[..., 2, 1], out[..., 2, 2], out[..., 2, 3] = sa, ca, d
    out[..., 3, 3] = 1.0
    return out


def _signed_angle(a: FloatArray, b: FloatArray, axis: FloatArray) -> float:
    """Angle turning unit vector ``a`` into ``b`` about ``axis`` (both ⊥ axis), rad."""
    return math.atan2(float(np.cross(a, b) @ axis), float(a @ b))


@dataclasses.dataclass(frozen=True)
class DHParameters:
    """The DH table of the hand: one row of five transforms per digit (``DIGITS`` order).

    Each field is 5 digits × 5 transforms (``DH_JOINTS``); lengths in m, angles in rad.
    """

    theta_offset_rad: _Table
    d_m: _Table
    a_m: _Table
    alpha_rad: _Table

    def __post_init__(self) -> None:
        for name in ("theta_offset_rad", "d_m", "a_m", "alpha_rad"):
            table = np.asarray(getattr(self, name), dtype=np.float64)
            if table.shape != (N_DIGITS, N_DH) or not np.isfinite(table).all():
                raise UserError(
                    f"DHParameters: {name} must be {N_DIGITS} digits x {N_DH} finite values"
                )
        if (np.asarray(self.a_m) < 0).any():
            raise UserError("DHParameters: a_m (link lengths) must not be negative")

    def arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(theta_offset, d, a, alpha), each a (5, 5) float array."""
        return tuple(  # type: ignore[return-value]
            np.asarray(getattr(self, n), dtype=np.float64)
            for n in ("theta_offset_rad", "d_m", "a_m", "alpha_rad")
        )

    @classmethod
    def from_geometry(cls, geometry: HandGeometry | None = None) -> DHParameters:
        """The DH table whose kinematics equals the camera scene's (``HandGeometry``).

        Per digit: the common normal from the wrist axis z₀ to the digit's lateral axis
        gives d₁, a₁ (l₀), θ₁'s offset and α₁; the offset d₂ along the lateral axis brings
        frame 2 onto the first joint (zero for the four fingers), θ₂'s offset turns x₂ onto
        the straight digit and α₂ the lateral axis onto the flexion axis; then a = the
        three link lengths, d = α = 0.
        """
        geometry = geometry or HandGeometry()
        base_rot = WORLD_FROM_BASE_ROTATION
        z0 = np.array([0.0, 0.0, 1.0])
        x0 = np.array([1.0, 0.0, 0.0])
        links = geometry.links_m()
        rows: dict[str, list[list[float]]] = {"theta": [], "d": [], "a": [], "alpha": []}
        for digit in range(N_DIGITS):
            p = base_rot.T @ geometry.base_positions_m()[digit]
            rot = base_rot.T @ geometry.base_rotations()[digit]
            flex_axis, lateral_axis, straight = rot[:, 0], rot[:, 1], rot[:, 2]
            # Common normal between z0 (through the origin) and the lateral axis through p.
            b = float(lateral_axis @ z0)
            if abs(1.0 - b * b) < 1e-12:  # parallel axes: the normal through p
                t = 0.0
            else:
                t = (b * float(p @ z0) - float(lateral_axis @ p)) / (1.0 - b * b)
            foot = p + t * lateral_axis  # on the lateral axis
            d1 = float(foot @ z0)
            normal = foot - d1 * z0
            a1 = float(np.linalg.norm(normal))
            if a1 > 1e-12:
                x1 = normal / a1
            else:  # the axes meet: x1 along their common perpendicular
                x1 = np.cross(z0, lateral_axis)
                x1 /= np.linalg.norm(x1)
            theta1 = _signed_angle(x0, x1, z0)
            alpha1 = _signed_angle(z0, lateral_axis, x1)
            theta2 = _signed_angle(x1, straight, lateral_axis)
            alpha2 = _signed_angle(lateral_axis, flex_axis, straight)
            l1, l2, l3 = (float(v) for v in links[digit])
            rows["theta"].append([theta1, theta2, 0.0, 0.0, 0.0])
            rows["d"].append([d1, 0.0 - t if t else 0.0, 0.0, 0.0, 0.0])
            rows["a"].append([a1, 0.0, l1, l2, l3])
            rows["alpha"].append([alpha1, alpha2, 0.0, 0.0, 0.0])

        def table(key: str) -> _Table:
            return tuple(tuple(float(v) for v in row) for row in rows[key])

        return cls(table("theta"), table("d"), table("a"), table("alpha"))


def split_angles(angles_rad: ArrayLike, wrist_rad: ArrayLike = 0.0) -> FloatArray:
    """The DH joint variables q (..., 5 digits, 5) from 20 hand angles (..., 20) in
    ``JOINT_NAMES`` order and the wrist angle (joint 0, rad; scalar or (...,))."""
    q = np.asarray(angles_rad, dtype=np.float64)
    if q.shape[-1:] != (len(JOINT_NAMES),):
        raise UserError(f"angles_rad has shape {q.shape}; the last axis must be the 20 joints")
    per_digit = q.reshape((*q.shape[:-1], N_DIGITS, 4))
    wrist = np.broadcast_to(np.asarray(wrist_rad, dtype=np.float64)[..., None], (*q.shape[:-1], 1))
    wrist = np.broadcast_to(wrist[..., None, :], (*q.shape[:-1], N_DIGITS, 1))
    return np.concatenate([wrist, per_digit], axis=-1)


class DHHand:
    """Batched DH forward kinematics of the five-digit hand (numpy, float64, metres)."""

    def __init__(
        self, parameters: DHParameters | None = None, *, geometry: HandGeometry | None = None
    ) -> None:
        self.geometry = geometry or HandGeometry()
        self.parameters = parameters or DHParameters.from_geometry(self.geometry)
        self._offset, self._d, self._a, self._alpha = self.parameters.arrays()
        world = np.eye(4)
        world[:3, :3] = WORLD_FROM_BASE_ROTATION
        #: Pose of frame 0 (the wrist) in the world, (4, 4).
        self.world_from_base: FloatArray = world

    def transforms(self, angles_rad: ArrayLike, wrist_rad: ArrayLike = 0.0) -> FloatArray:
        """The joint transforms A_i^{i−1} (Eq. 15–17) of every digit, (..., 5, 5, 4, 4)."""
        theta = self._offset + split_angles(angles_rad, wrist_rad)
        return dh_matrix(theta, self._d, self._a, self._alpha)

    def frames(
        self, angles_rad: ArrayLike, wrist_rad: ArrayLike = 0.0, *, world: bool = False
    ) -> FloatArray:
        """Frames 0 … 5 of every digit, (..., 5, 6, 4, 4): frame k = A₁⁰ ⋯ A_k^{k−1}
        (frame 0 the identity, frame 5 the fingertip), in the base frame or the world."""
        mats = self.transforms(angles_rad, wrist_rad)
        start = np.broadcast_to(
            self.world_from_base if world else np.eye(4), (*mats.shape[:-3], 4, 4)
        )
        out = [start]
        for k in range(N_DH):
            out.append(out[-1] @ mats[..., k, :, :])
        return np.stack(out, axis=-3)

    def fingertip_poses(
        self, angles_rad: ArrayLike, wrist_rad: ArrayLike = 0.0, *, world: bool = False
    ) -> FloatArray:
        """Eq. 18/20: the pose T of every fingertip, (..., 5, 4, 4)."""
        return self.frames(angles_rad, wrist_rad, world=world)[..., -1, :, :]

    def fingertip_positions(
        self,
        angles_rad: ArrayLike,
        wrist_rad: ArrayLike = 0.0,
        *,
        local_point_m: ArrayLike = (0.0, 0.0, 0.0),
        world: bool = False,
    ) -> FloatArray:
        """Eq. 19: P = T X¹⁵, a point given in each fingertip frame, (..., 5, 3)."""
        tip = self.fingertip_poses(angles_rad, wrist_rad, world=world)
        point = np.asarray(local_point_m, dtype=np.float64)
        return np.asarray(tip[..., :3, :3] @ point + tip[..., :3, 3])

    def joint_positions(
        self, angles_rad: ArrayLike, wrist_rad: ArrayLike = 0.0, *, world: bool = True
    ) -> FloatArray:
        """Centres of the first joint, middle and distal knuckles and the fingertip,
        (..., 5, 4, 3): the marker layout of ``geometry.forward_kinematics``."""
        return self.frames(angles_rad, wrist_rad, world=world)[..., 2:, :3, 3]
