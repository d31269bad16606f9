"""Inputs between planar arms of different joint counts (Feldotto et al. 2022, section 6):
Eq. 1 observations of a target arm with n_t joints turned into inputs of a source network
trained on an arm with n_s joints (``transform_observations``), by mapping the joint
angles (``transform_angles``: the paper's naive and balanced transforms, Figure 6 D1/D2).
"""

from __future__ import annotations

import math
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError
from neuromanip.sim.planar_arm import fingertip, observation

FloatArray = NDArray[np.float64]

InputTransform = Literal["naive", "balanced"]
INPUT_TRANSFORMS: tuple[str, ...] = get_args(InputTransform)


def _arc_pose(tip: FloatArray, n_joints: int, bend_sign: FloatArray) -> FloatArray:
    """Angles (a, b, …, b) of an n-joint arm of unit reach whose fingertip is ``tip``.

    Links of length 1/n at absolute angles a + i·b (i = 0 … n−1) sum to a vector of length
    ρ(b) = sin(n b/2) / (n sin(b/2)) at angle a + (n−1) b/2; ρ falls monotonically from 1
    to 0 on b ∈ [0, 2π/n], so ρ(b) = |tip| is solved by bisection (60 halvings: exact to
    float64). Angles are measured from the vertical, as in ``sim.planar_arm``.
    """
    radius = np.clip(np.linalg.norm(tip, axis=-1), 0.0, 1.0)
    heading = np.arctan2(tip[..., 0], tip[..., 1])
    lo = np.zeros_like(radius)
    hi = np.full_like(radius, 2.0 * math.pi / n_joints)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        half = 0.5 * mid
        rho = np.where(half > 0.0, np.sin(n_joints * half) / (n_joints * np.sin(half)), 1.0)
        too_straight = rho > radius
        lo = np.where(too_straight, mid, lo)
        hi = np.where(too_straight, hi, mid)
    bend = bend_sign * 0.5 * (lo + hi)
    first = heading - 0.5 * (n_joints - 1) * bend
    return np.concatenate(
        [first[..., None], np.repeat(bend[..., None], n_joints - 1, axis=-1)], axis=-1
    )


def transform_angles(
    angles_rad: ArrayLike, *, source_joints: int, method: InputTransform
) -> FloatArray:
    """Map target-arm joint angles θ′ (..., n_t) to source-arm angles θ (..., n_s) (rad).

    The inputs come from episodes of the target network; the source network receives the
    result. The paper's mapping "a-b" has source a and target b, so its 4-2 is 4 ← 2 here.
    Both arms are the homogeneous arms of ``sim.planar_arm``: equal links and the same
    total reach (relative angles, measured from the vertical).

    ``"naive"`` (Figure 6 D1): θ_i = θ′_i for the joints both arms have; source joints the
    target lacks are set to angle 0 (the feature pair becomes sin 0 = 0, cos 0 = 1, not
    two zero features); target joints the source lacks are dropped. For 4 ← 2 this is the
    paper's θ₁ = θ₁′, θ₂ = θ₂′, θ₃ = θ₄ = 0.

    ``"balanced"`` (Figure 6 D2): the source arm takes a pose with the target's fingertip.
    * n_s = n_t: unchanged.
    * n_s a multiple r·n_t (4 ← 2): target joint j is copied to the source joint at the
      same place along the arm, θ_{(j−1)r+1} = θ′_j, the other source joints are 0, so
      every target link is replaced by r straight source links of the same total length:
      the paper's θ₁ = θ₁′, θ₃ = θ₂′, θ₂ = θ₄ = 0. Exact fingertip.
    * otherwise (3 ← 2, 4 ← 3, and every n_s < n_t: 2 ← 3, 2 ← 4, 3 ← 4): the target's
      bend is duplicated evenly over the source joints, θ = (a, b, …, b), with b solved so
      that the source fingertip equals the target's (``_arc_pose``) and the sign of b that
      of the target's net bend θ′₂ + … + θ′_n (+ when 0). Exact fingertip: any point the
      target reaches lies within the common reach. Joint limits are not applied (|b| can
      pass 160° only for the 2-joint source and fingertips nearer than 0.17 reach).
    """
    if method not in INPUT_TRANSFORMS:
        raise UserError(
            f"input transform: {method!r} is not known; valid transforms are "
            f"{', '.join(INPUT_TRANSFORMS)}"
        )
    theta = np.asarray(angles_rad, dtype=np.float64)
    if theta.ndim < 1 or theta.shape[-1] < 1:
        raise UserError(f"angles_rad: expected shape (..., n_joints), got {theta.shape}")
    n_t = theta.shape[-1]
    n_s = int(source_joints)
    if n_s < 1:
        raise UserError(f"source_joints: {source_joints!r} is not allowed; use n ≥ 1")
    batch = theta.shape[:-1]
    if n_s == n_t:
        return theta.copy()
    if method == "naive" or (n_s > n_t and n_s % n_t == 0):
        out = np.zeros((*batch, n_s))
        if method == "naive":
            common = min(n_s, n_t)
            out[..., :common] = theta[..., :common]
        else:
            out[..., :: n_s // n_t] = theta
        return out
    tip = fingertip(theta, np.full(n_t, 1.0 / n_t))
    net_bend = theta[..., 1:].sum(axis=-1)
    sign = np.where(net_bend < 0.0, -1.0, 1.0)
    return _arc_pose(tip, n_s, sign)


def transform_observations(
    obs: ArrayLike, *, source_joints: int, method: InputTransform
) -> FloatArray:
    """Turn Eq. 1 observations of the target arm (..., 2 n_t + 2) into inputs of a network
    trained on an ``source_joints``-joint arm (..., 2 n_s + 2).

    The layout is [sin θ1, cos θ1, …, sin θn, cos θn, x*, y*] (``sim.planar_arm.
    observation``); angles are recovered as atan2(sin, cos), mapped by
    ``transform_angles`` and encoded again; the goal (x*, y*) (m) is passed unchanged.
    """
    x = np.asarray(obs, dtype=np.float64)
    if x.ndim < 1 or x.shape[-1] < 4 or x.shape[-1] % 2:
        raise UserError(f"obs: expected Eq. 1 observations of shape (..., 2n + 2), got {x.shape}")
    n_t = (x.shape[-1] - 2) // 2
    sincos = x[..., : 2 * n_t].reshape(*x.shape[:-1], n_t, 2)
    theta = np.arctan2(sincos[..., 0], sincos[..., 1])
    mapped = transform_angles(theta, source_joints=source_joints, method=method)
    return observation(mapped, x[..., 2 * n_t :])
