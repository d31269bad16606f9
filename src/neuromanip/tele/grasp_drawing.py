"""The grasp hand of seed 000 (``sim.grasp_hand``, MuJoCo) as drawable shapes for the viewer.

``GraspHandShapes`` compiles the grasp hand's generated MJCF, poses it with one curl angle
(every finger hinge, the cable-coupled q1 = q2 of ``grasp_hand``; the object stays at its
fixture) by MuJoCo's forward kinematics, and returns its geoms in the world frame: the
capsules (phalanges and the object) as segments with radius, the palm as a box. Nothing
is simulated: the drawing shows a pose, the grasp study runs the physics.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclasses.dataclass
class GraspPose:
    """Shapes of one pose (world frame, m): capsule segments and the palm box."""

    capsule_start_m: FloatArray  # (C, 3) one end of each capsule's axis
    capsule_rotation: FloatArray  # (C, 3, 3) local +x along the axis
    capsule_length_m: FloatArray  # (C,)
    capsule_radius_m: FloatArray  # (C,)
    capsule_rgb: NDArray[np.uint8]  # (C, 3)
    box_center_m: FloatArray  # (3,)
    box_rotation: FloatArray  # (3, 3)
    box_size_m: FloatArray  # (3,) full edge lengths


_X_TO_Z = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # local x -> z


class GraspHandShapes:
    """The grasp hand posed by a curl angle (module notes)."""

    def __init__(self) -> None:
        import mujoco

        from neuromanip.sim.grasp.hand import GraspHandConfig, load_model

        self._mj = mujoco
        self.model = load_model(GraspHandConfig(), None)
        self.data = mujoco.MjData(self.model)
        m = self.model
        hinge = np.flatnonzero(m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
        self._hinge_qpos = m.jnt_qposadr[hinge]
        self._hinge_range = m.jnt_range[hinge]
        self.capsules = np.flatnonzero(m.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE)
        boxes = np.flatnonzero(m.geom_type == mujoco.mjtGeom.mjGEOM_BOX)
        self.palm = int(boxes[0])
        self.curl_rad = 0.0

    @property
    def curl_limits_rad(self) -> tuple[float, float]:
        """The range every finger hinge shares (rad)."""
        return float(self._hinge_range[:, 0].max()), float(self._hinge_range[:, 1].min())

    def pose(self, curl_rad: float) -> GraspPose:
        """Forward kinematics at ``curl_rad`` (clipped to the hinge range) for every hinge."""
        lo, hi = self.curl_limits_rad
        self.curl_rad = float(np.clip(curl_rad, lo, hi))
        m, d = self.model, self.data
        d.qpos[:] = m.qpos0
        d.qpos[self._hinge_qpos] = self.curl_rad
        self._mj.mj_kinematics(m, d)
        caps = self.capsules
        rot = d.geom_xmat[caps].reshape(-1, 3, 3)  # columns: the geom's axes in the world
        axis = rot[:, :, 2]
        half = m.geom_size[caps, 1]
        start = d.geom_xpos[caps] - half[:, None] * axis
        rgb = (255 * m.geom_rgba[caps, :3]).round().astype(np.uint8)
        return GraspPose(
            capsule_start_m=np.array(start),
            capsule_rotation=rot @ _X_TO_Z,
            capsule_length_m=2.0 * half,
            capsule_radius_m=np.array(m.geom_size[caps, 0]),
            capsule_rgb=rgb,
            box_center_m=np.array(d.geom_xpos[self.palm]),
            box_rotation=d.geom_xmat[self.palm].reshape(3, 3).copy(),
            box_size_m=2.0 * m.geom_size[self.palm],
        )
