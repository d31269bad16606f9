"""The viewer's geometry (no viser needed): the DH hand (``sim.dh``) as capsule segments
and joint spheres, rotation matrices as the quaternions three.js takes, and the unit
meshes every capsule and sphere of the scene is scaled from.

World = the hand frame of ``sim.dh``: wrist at the origin, fingers +z, z up. Every DH link
is a capsule: a cylinder along each segment of the chain (the translation d along
z_{i−1}, then a along x_i) with a sphere at every joint.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.sim.sma.dh import N_DH, N_DIGITS, DHHand

FloatArray = NDArray[np.float64]


def wxyz_from_matrix(rot: ArrayLike) -> FloatArray:
    """Unit quaternions (w, x, y, z) of rotation matrices (..., 3, 3) (Shepperd's method)."""
    m = np.asarray(rot, dtype=np.float64)
    trace = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack(
        [
            np.stack([1 + trace, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                      m[..., 1, 0] - m[..., 0, 1]], -1),
            np.stack([m[..., 2, 1] - m[..., 1, 2], 1 + 2 * m[..., 0, 0] - trace,
                      m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]], -1),
            np.stack([m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0],
                      1 + 2 * m[..., 1, 1] - trace, m[..., 1, 2] + m[..., 2, 1]], -1),
            np.stack([m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0],
                      m[..., 1, 2] + m[..., 2, 1], 1 + 2 * m[..., 2, 2] - trace], -1),
        ],
        axis=-2,
    )  # fmt: skip
    diag = np.stack([trace, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], -1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


_X_TO_Z = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # Ry(−90°): x → z


class HandSkeleton:
    """The DH hand as capsule segments and joint spheres (world frame, metres)."""

    def __init__(self, dh: DHHand | None = None) -> None:
        self.dh = dh or DHHand()
        theta, d, a, alpha = self.dh.parameters.arrays()
        del theta, alpha
        # Segments of the chain: (digit, transform k, kind 'd' or 'a'), fixed by the table.
        self.segments: list[tuple[int, int, str]] = []
        for i in range(N_DIGITS):
            for k in range(N_DH):
                if abs(d[i, k]) > 1e-9:
                    self.segments.append((i, k, "d"))
                if a[i, k] > 1e-9:
                    self.segments.append((i, k, "a"))
        self._d, self._a = d, a
        g = self.dh.geometry
        thin = 0.45 * g.link_radius_m
        #: Capsule radius of each segment (m): phalanges as the camera scene's, the rest thin.
        self.radius_m = np.array([g.link_radius_m if k >= 2 else thin for _, k, _ in self.segments])
        self.marker_radius_m = g.marker_radius_m

    def pose(
        self, angles_rad: ArrayLike, wrist_rad: float = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Segment start points (S, 3), orientations as wxyz (S, 4) (local +x along the
        segment), lengths (S,), joint-sphere centres (5·4+1, 3) and all DH frames
        (5, 6, 4, 4), for one 20-DOF pose."""
        frames = self.dh.frames(np.asarray(angles_rad, dtype=np.float64), wrist_rad, world=True)
        starts, rots, lengths = [], [], []
        for i, k, kind in self.segments:
            before, after = frames[i, k], frames[i, k + 1]
            if kind == "d":
                dk = self._d[i, k]
                start = before[:3, 3] + min(dk, 0.0) * before[:3, 2]
                starts.append(start)
                rots.append(before[:3, :3] @ _X_TO_Z)
                lengths.append(abs(dk))
            else:
                starts.append(after[:3, 3] - self._a[i, k] * after[:3, 0])
                rots.append(after[:3, :3])
                lengths.append(self._a[i, k])
        joints = np.concatenate([frames[0, 0, :3, 3][None], frames[:, 2:, :3, 3].reshape(-1, 3)])
        return (
            np.array(starts),
            wxyz_from_matrix(np.array(rots)),
            np.array(lengths),
            joints,
            frames,
        )


def cylinder_mesh(segments: int = 16) -> tuple[FloatArray, NDArray[np.uint32]]:
    """A unit open cylinder along +x from 0 to 1, radius 1."""
    ang = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    ring = np.stack([np.zeros_like(ang), np.cos(ang), np.sin(ang)], axis=1)
    verts = np.concatenate([ring, ring + np.array([1.0, 0.0, 0.0])])
    faces = []
    for s in range(segments):
        t = (s + 1) % segments
        faces += [(s, segments + s, segments + t), (s, segments + t, t)]
    return verts, np.array(faces, dtype=np.uint32)


def sphere_mesh(rings: int = 8, segments: int = 12) -> tuple[FloatArray, NDArray[np.uint32]]:
    """A unit UV sphere."""
    verts = [(0.0, 0.0, 1.0)]
    for r in range(1, rings):
        phi = math.pi * r / rings
        for s in range(segments):
            th = 2 * math.pi * s / segments
            verts.append(
                (math.sin(phi) * math.cos(th), math.sin(phi) * math.sin(th), math.cos(phi))
            )
    verts.append((0.0, 0.0, -1.0))
    faces = []
    for s in range(segments):
        faces.append((0, 1 + s, 1 + (s + 1) % segments))
    for r in range(rings - 2):
        base = 1 + r * segments
        for s in range(segments):
            a, b = base + s, base + (s + 1) % segments
            faces += [(a, a + segments, b), (b, a + segments, b + segments)]
    last = len(verts) - 1
    base = 1 + (rings - 2) * segments
    for s in range(segments):
        faces.append((last, base + (s + 1) % segments, base + s))
    return np.array(verts), np.array(faces, dtype=np.uint32)
