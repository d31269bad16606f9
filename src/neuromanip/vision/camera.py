"""The camera (seed 002, section 7): a 160 × 120 picture of the SMA hand, rendered offscreen
by MuJoCo through the calibrated pinhole camera of the scene.

Camera model (``PinholeCamera``)
    A pinhole camera read from the compiled MuJoCo model, never typed in: the focal length
    from ``cam_fovy`` (f = (H/2) / tan(fovy/2), square pixels, principal point at the image
    centre) or, for a camera given by ``focal``/``sensorsize``/``principal``, from those
    (fx = focal_x W / sensor_x, cx = W/2 − principal_x W / sensor_x, likewise y); the pose
    from ``cam_xpos`` and ``cam_xmat`` (MuJoCo cameras look along their −z with +y up).
    Image coordinates are pixel indices: x the column, y the row, pixel (row r, column c)
    centred at (c, r); that is the frame in which the centroid of a blob's pixels is
    measured, so the projection of a marker's centre and its blob's centroid compare
    directly.

The image model applied after rendering (``ImageModel``, the capture card's settings, and the
seed's ``*_SETTINGS``) lives in the light module ``vision.image``; it is re-exported here.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.sim import mujoco_arm as _gl
from neuromanip.sim.sma.hand import HandConfig
from neuromanip.sim.sma.mjcf import HandGeometry, HandScene, SceneConfig
from neuromanip.vision.image import DARKENED_SETTINGS as DARKENED_SETTINGS
from neuromanip.vision.image import NORMAL_SETTINGS as NORMAL_SETTINGS
from neuromanip.vision.image import TUNED_SETTINGS as TUNED_SETTINGS
from neuromanip.vision.image import Image as Image
from neuromanip.vision.image import ImageModel as ImageModel
from neuromanip.vision.image import check_image as check_image

import mujoco  # isort: skip  (after the EGL choice made by neuromanip.sim.mujoco_arm)

FloatArray = NDArray[np.float64]

EGL_HINT = (
    "set MUJOCO_GL=egl in the environment before Python starts (headless rendering; needs "
    "libEGL and a Mesa or GPU driver, e.g. Debian's libegl1 and libgl1-mesa-dri), or "
    "MUJOCO_GL=osmesa for pure software rendering"
)


class RenderingUnavailable(UserError):
    """MuJoCo cannot render offscreen here (no OpenGL context)."""


@dataclasses.dataclass(frozen=True)
class PinholeCamera:
    """A calibrated pinhole camera: intrinsics (px) and pose (world, m).

    ``rotation`` holds the camera's right, down and forward axes as rows (world → camera),
    ``position`` its centre. Image coordinates are pixel indices (x column, y row).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    rotation: FloatArray
    position: FloatArray

    def to_camera(self, points_m: FloatArray) -> FloatArray:
        """World points (..., 3) in the camera frame (x right, y down, z forward), m."""
        return np.asarray(points_m - self.position) @ self.rotation.T

    def project(self, points_m: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Image positions (..., 2) (px, x column, y row) and depths (..., ) (m)."""
        p = self.to_camera(np.asarray(points_m, dtype=np.float64))
        z = p[..., 2]
        uv = np.stack([self.cx + self.fx * p[..., 0] / z, self.cy + self.fy * p[..., 1] / z], -1)
        return uv, z

    @property
    def matrix(self) -> FloatArray:
        """The 3 × 4 projection matrix K [R | −R c] in pixel-index coordinates."""
        k = np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])
        return k @ np.hstack([self.rotation, -(self.rotation @ self.position)[:, None]])


def camera_from_mujoco(
    model: Any, data: Any, camera: str | int, *, width: int, height: int
) -> PinholeCamera:
    """The pinhole camera of a MuJoCo camera at a ``width`` × ``height`` rendering.

    ``data`` must have its camera poses computed (``mj_kinematics`` + ``mj_camlight``).
    """
    cam = model.camera(camera).id
    sensor = np.asarray(model.cam_sensorsize[cam], dtype=np.float64)
    if sensor[0] > 0 and sensor[1] > 0:
        focal_x, focal_y, principal_x, principal_y = (float(v) for v in model.cam_intrinsic[cam])
        fx, fy = focal_x * width / sensor[0], focal_y * height / sensor[1]
        cx = width / 2 - principal_x * width / sensor[0]
        cy = height / 2 - principal_y * height / sensor[1]
    else:
        fy = height / 2 / math.tan(math.radians(float(model.cam_fovy[cam])) / 2)
        fx, cx, cy = fy, width / 2, height / 2
    xmat = np.asarray(data.cam_xmat[cam], dtype=np.float64).reshape(3, 3)
    # MuJoCo camera axes (columns): x right, y up, z backwards. Ours: right, down, forward.
    rotation = np.stack([xmat[:, 0], -xmat[:, 1], -xmat[:, 2]])
    return PinholeCamera(
        fx=float(fx),
        fy=float(fy),
        cx=float(cx) - 0.5,  # continuous image coordinates → pixel-index coordinates
        cy=float(cy) - 0.5,
        width=int(width),
        height=int(height),
        rotation=rotation,
        position=np.array(data.cam_xpos[cam], dtype=np.float64),
    )


def _renderer(model: Any, height: int, width: int) -> Any:
    """A MuJoCo offscreen renderer, or ``RenderingUnavailable`` saying how to get one."""
    try:
        _gl._check_gl_backend()
        return mujoco.Renderer(model, height=height, width=width)
    except RenderingUnavailable:
        raise
    except Exception as exc:  # GL context creation fails in backend-specific ways
        raise RenderingUnavailable(
            f"MuJoCo cannot render offscreen ({type(exc).__name__}: {exc}); {EGL_HINT}"
        ) from exc


class HandCamera:
    """The scene's fixed camera: renders the posed hand and applies the image model."""

    def __init__(
        self,
        scene: SceneConfig | None = None,
        geometry: HandGeometry | None = None,
        hand: HandConfig | None = None,
    ) -> None:
        self.world = HandScene(geometry, scene, hand)
        self.scene = self.world.scene
        self.camera = camera_from_mujoco(
            self.world.model,
            self.world.data,
            "hand_cam",
            width=self.scene.width_px,
            height=self.scene.height_px,
        )
        self._renderer = _renderer(self.world.model, self.scene.height_px, self.scene.width_px)

    def render(self, angles_rad: FloatArray | None = None) -> Image:
        """The raw picture (uint8, (H, W, 3)) of the hand at ``angles_rad`` (20,) rad, or at
        its current pose."""
        if angles_rad is not None:
            self.world.set_pose(angles_rad)
        self._renderer.update_scene(self.world.data, camera=self.world.camera_id)
        return np.asarray(self._renderer.render())

    def capture(
        self,
        angles_rad: FloatArray | None = None,
        settings: ImageModel = TUNED_SETTINGS,
        rng: np.random.Generator | None = None,
    ) -> Image:
        """The picture after the image model (default: the seed's tuned settings)."""
        return settings.apply(self.render(angles_rad), rng)

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()

    def __enter__(self) -> HandCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
