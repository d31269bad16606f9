"""The picture and the capture card (seed 002, section 7): the image type, its check, and
the image model applied to a rendered picture (white balance, sensor noise, the card's
brightness, contrast and saturation). Light: numpy only (OpenCV is imported on use).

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

import numpy as np
from numpy.typing import NDArray

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError

FloatArray = NDArray[np.float64]
Image = NDArray[np.uint8]


@dataclasses.dataclass(frozen=True)
class ImageModel(Knobs):
    """Camera and capture-card settings applied to a rendered picture (see module notes)."""

    brightness: float = knob(
        128.0, "capture card brightness, 0-255, 128 neutral (luma offset)", range=(0.0, 255.0)
    )
    contrast: float = knob(
        128.0, "capture card contrast, 0-255, 128 neutral (luma gain /128)", range=(0.0, 255.0)
    )
    saturation: float = knob(
        128.0,
        "capture card saturation, 0-255, 128 neutral (chroma gain /128)",
        range=(0.0, 255.0),
    )
    white_balance: tuple[float, float, float] = knob(
        (1.0, 1.0, 1.0),
        "white balance gains on R, G, B (-); (1, 1, 1) is neutral",
        range=(0.0, 4.0),
    )
    noise_std: float = knob(
        0.0, "Gaussian sensor noise, standard deviation (8-bit levels)", range=(0.0, 100.0)
    )

    def check(self) -> None:
        """The white balance is three gains."""
        if len(self.white_balance) != 3:
            raise UserError("ImageModel: white_balance must be three gains (R, G, B)")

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
        import cv2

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
