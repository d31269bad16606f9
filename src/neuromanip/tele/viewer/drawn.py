"""One hand in the viewer's viser scene: the DH skeleton (``geometry.HandSkeleton``) as
batched capsules and joint spheres, and optionally its DH frames, moved pose by pose."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.sma.mjcf import RED_PAINT
from neuromanip.tele.viewer.geometry import (
    HandSkeleton,
    cylinder_mesh,
    sphere_mesh,
    wxyz_from_matrix,
)

FloatArray = NDArray[np.float64]
MARKER_RGB = tuple(int(255 * c) for c in RED_PAINT)


class DrawnHand:
    """One hand in the scene: batched capsules and spheres (+ optional frames)."""

    def __init__(
        self, server: Any, name: str, skeleton: HandSkeleton, rgb: tuple[int, ...],
        opacity: float | None, pose: FloatArray,
    ) -> None:  # fmt: skip
        self.skeleton = skeleton
        starts, wxyz, lengths, joints, frames = skeleton.pose(pose)
        cyl_v, cyl_f = cylinder_mesh()
        sph_v, sph_f = sphere_mesh()
        r = skeleton.radius_m
        self.links = server.scene.add_batched_meshes_simple(
            f"/{name}/links", cyl_v, cyl_f, batched_wxyzs=wxyz, batched_positions=starts,
            batched_scales=np.stack([lengths, r, r], axis=1), batched_colors=rgb,
            opacity=opacity, lod="off", cast_shadow=False, receive_shadow=False,
        )  # fmt: skip
        n_joints = joints.shape[0]
        self.joints = server.scene.add_batched_meshes_simple(
            f"/{name}/joints", sph_v, sph_f, batched_wxyzs=np.tile([1.0, 0, 0, 0], (n_joints, 1)),
            batched_positions=joints,
            batched_scales=np.full(n_joints, skeleton.marker_radius_m),
            batched_colors=MARKER_RGB if opacity is None else rgb, opacity=opacity, lod="off",
            cast_shadow=False, receive_shadow=False,
        )  # fmt: skip
        flat = frames.reshape(-1, 4, 4)
        self.frames = server.scene.add_batched_axes(
            f"/{name}/frames", batched_wxyzs=wxyz_from_matrix(flat[:, :3, :3]),
            batched_positions=flat[:, :3, 3], axes_length=0.012, axes_radius=0.0008,
            visible=False,
        )  # fmt: skip
        #: Positions last drawn (segment starts, joint centres), for tests and status.
        self.drawn_joints = joints

    def update(self, pose: FloatArray) -> None:
        """Move the capsules, spheres (and frames, when shown) to ``pose`` (20 rad)."""
        starts, wxyz, lengths, joints, frames = self.skeleton.pose(pose)
        del lengths
        self.links.batched_positions = starts
        self.links.batched_wxyzs = wxyz
        self.joints.batched_positions = joints
        if self.frames.visible:
            flat = frames.reshape(-1, 4, 4)
            self.frames.batched_positions = flat[:, :3, 3]
            self.frames.batched_wxyzs = wxyz_from_matrix(flat[:, :3, :3])
        self.drawn_joints = joints
