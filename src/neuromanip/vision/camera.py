"""The camera (seed 002, section 7): a 160 × 120 picture of the SMA hand and the options of
the seed's capture card (brightness, contrast, saturation), plus sensor noise and white
balance.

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

Image model (``ImageModel``), applied to the rendered picture in this order
    1. white balance: per-channel gains (r, g, b) on the sensor's RGB;
    2. sensor noise: Gaussian, standard deviation ``noise_std`` (8-bit levels), per pixel
       and channel, from a seeded generator;
    3. the capture card, in YCbCr (ITU-R BT.601, full range; Y = 0.299 R + 0.587 G +
       0.114 B, Cb = 0.564 (B − Y), Cr = 0.713 (R − Y)) with its three sliders on the
       card's 0–255 scale, 128 neutral:
          contrast    Y ← 128 + (contrast/128) (Y − 128)
          brightness  Y ← Y + (brightness − 128)
          saturation  Cb, Cr ← (saturation/128) Cb, Cr
    4. back to RGB, clipped to 0–255 and rounded to 8 bits.

    Lowering the brightness from 128 to 16 (seed Fig. 16) drops the luma by 112 levels:
    grey and white parts (no chroma) go black while strongly coloured ones keep colour,
    red markers as dark red; raising the saturation from 128 to 255 (Fig. 17) then doubles
    the chroma, so the markers come back bright red on a dark green hand.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from neuromanip.config import check_range, knob
from neuromanip.errors import UserError
from neuromanip.sim import mujoco_arm as _gl
from neuromanip.sim.sma.hand import HandConfig
from neuromanip.sim.sma.mjcf import HandGeometry, HandScene, SceneConfig

import mujoco  # isort: skip  (after the EGL choice made by neuromanip.sim.mujoco_arm)

FloatArray = NDArray[np.float64]
Image = NDArray[np.uint8]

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


@dataclasses.dataclass(frozen=True)
class ImageModel:
    """Camera and capture-card settings applied to a rendered picture (see module notes)."""

    brightness: float = knob(128.0, "capture card brightness, 0-255, 128 neutral (luma offset)")
    contrast: float = knob(128.0, "capture card contrast, 0-255, 128 neutral (luma gain /128)")
    saturation: float = knob(
        128.0, "capture card saturation, 0-255, 128 neutral (chroma gain /128)"
    )
    white_balance: tuple[float, float, float] = knob(
        (1.0, 1.0, 1.0), "white balance gains on R, G, B (-); (1, 1, 1) is neutral"
    )
    noise_std: float = knob(0.0, "Gaussian sensor noise, standard deviation (8-bit levels)")

    def __post_init__(self) -> None:
        owner = "ImageModel"
        for name in ("brightness", "contrast", "saturation"):
            check_range(owner, name, getattr(self, name), 0.0, 255.0)
        if len(self.white_balance) != 3:
            raise UserError(f"{owner}: white_balance must be three gains (R, G, B)")
        for gain in self.white_balance:
            check_range(owner, "white_balance", gain, 0.0, 4.0)
        check_range(owner, "noise_std", self.noise_std, 0.0, 100.0)

    @property
    def is_identity(self) -> bool:
        """True when the model leaves every picture unchanged."""
        return self == ImageModel()

    def apply(self, image: Image, rng: np.random.Generator | None = None) -> Image:
        """The picture as the capture card delivers it (uint8, same shape).

        Steps 1, 3 and 4 are linear in RGB, so they run as one affine colour transform
        (``card_matrix``; OpenCV ``transform`` in float32, as the steps one by one were);
        with sensor noise, added after the white balance, steps 3 and 4 are the
        transform."""
        check_image(image)
        if self.is_identity:
            return image.copy()
        rgb = image.astype(np.float32)
        if self.noise_std > 0:
            if rng is None:
                raise UserError("ImageModel: noise_std > 0 needs a random generator (rng=)")
            rgb *= np.asarray(self.white_balance, dtype=np.float32)  # step 1
            rgb += rng.normal(0.0, self.noise_std, size=rgb.shape).astype(np.float32)  # 2
            out = cv2.transform(rgb, self.card_matrix(white_balance=False))
        else:
            out = cv2.transform(rgb, self.card_matrix())
        # clipped below at 0, then rounded (half to even, as numpy's rint) and saturated
        return np.asarray(cv2.convertScaleAbs(cv2.max(out, 0.0)), dtype=np.uint8)

    def card_matrix(self, *, white_balance: bool = True) -> FloatArray:
        """The 3 × 4 affine map [M | offset] (8-bit levels, RGB → RGB) of steps 3 and 4,
        preceded by step 1 if ``white_balance``."""
        to_ycc = np.array(
            [
                [0.299, 0.587, 0.114],
                [-0.564 * 0.299, -0.564 * 0.587, 0.564 * (1.0 - 0.114)],  # 0.564 (B − Y)
                [0.713 * (1.0 - 0.299), -0.713 * 0.587, -0.713 * 0.114],  # 0.713 (R − Y)
            ]
        )
        to_rgb = np.array([[1.0, 0.0, 1.402], [1.0, -0.344136, -0.714136], [1.0, 1.772, 0.0]])
        gain = self.saturation / 128.0
        card = np.diag([self.contrast / 128.0, gain, gain])
        linear = to_rgb @ card @ to_ycc
        if white_balance:
            linear = linear @ np.diag(np.asarray(self.white_balance, dtype=np.float64))
        luma_offset = 128.0 * (1.0 - self.contrast / 128.0) + (self.brightness - 128.0)
        offset = to_rgb @ np.array([luma_offset, 0.0, 0.0])
        return np.hstack([linear, offset[:, None]])


#: The seed's picture sequence (section 7): the card's defaults, then brightness 128 → 16
#: (Fig. 16), then saturation 128 → 255 (Fig. 17).
NORMAL_SETTINGS = ImageModel()
DARKENED_SETTINGS = ImageModel(brightness=16.0)
TUNED_SETTINGS = ImageModel(brightness=16.0, saturation=255.0)


def check_image(image: object, *, width: int | None = None, height: int | None = None) -> None:
    """``UserError`` unless ``image`` is a non-empty (H, W, 3) uint8 array (of the size)."""
    if not isinstance(image, np.ndarray):
        raise UserError(f"an image must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise UserError(f"an image must have dtype uint8 (8-bit RGB), got {image.dtype}")
    if image.ndim != 3 or image.shape[2] != 3:
        raise UserError(f"an image must have shape (height, width, 3), got {image.shape}")
    if image.size == 0:
        raise UserError(f"the image is empty (shape {image.shape})")
    if (width is not None and image.shape[1] != width) or (
        height is not None and image.shape[0] != height
    ):
        raise UserError(
            f"the image is {image.shape[1]} x {image.shape[0]} px; this camera is calibrated "
            f"for {width} x {height}"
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
