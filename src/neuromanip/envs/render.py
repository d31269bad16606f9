"""Frames for the environments' ``render_mode="rgb_array"``: the planar arm drawn in 2-D with
OpenCV, captions on any frame, and the check of a requested render mode.

The planar arm's picture (``planar_arm_frame``): the base frame of ``sim.planar_arm`` (y up,
the base at the centre: the shoulder turns through ±π), the reachable disc (grey outline), the goal
(red dot) inside its success radius (green disc: the fingertip distance whose reward
reaches ``success_reward``), the links (dark blue), the joints (white with a blue rim) and
the fingertip (orange). OpenCV is imported at the first frame, not with the env.
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.sim.planar_arm import forward_kinematics

if TYPE_CHECKING:
    from neuromanip.sim.arm_config import ArmConfig

RENDER_MODES: tuple[str, ...] = ("rgb_array",)
FRAME_PX = 480
"""Default side of a square frame (pixels): a multiple of 16, as video encoders prefer."""

# Colours, RGB.
_BACKGROUND = (250, 250, 247)
_WORKSPACE = (205, 205, 205)
_SUCCESS = (190, 235, 190)
_GOAL = (215, 40, 40)
_LINK = (30, 60, 140)
_JOINT = (255, 255, 255)
_TIP = (245, 150, 20)
_TEXT = (40, 40, 40)


def check_render_mode(env: str, render_mode: str | None) -> str | None:
    """``render_mode`` if it is None or ``"rgb_array"``; a ``UserError`` naming ``env`` else."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise UserError(
            f"{env}: render_mode={render_mode!r} is not allowed; choose None or 'rgb_array'"
        )
    return render_mode


def render_metadata(control_dt_s: float) -> dict[str, Any]:
    """Gymnasium metadata for an env rendered once per control step of ``control_dt_s`` (s)."""
    return {"render_modes": list(RENDER_MODES), "render_fps": 1.0 / control_dt_s}


def caption(
    frame: NDArray[np.uint8], lines: list[str], *, color: tuple[int, int, int] = _TEXT
) -> NDArray[np.uint8]:
    """Write ``lines`` of text in ``color`` (RGB) at the top left of ``frame`` (in place);
    returns ``frame``."""
    import cv2

    for row, text in enumerate(lines):
        origin = (10, 24 + 22 * row)
        cv2.putText(frame, text, origin, cv2.FONT_HERSHEY_SIMPLEX, 0.55, color, 1, cv2.LINE_AA)
    return frame


def planar_arm_frame(
    config: ArmConfig,
    angles_rad: NDArray[np.float64],
    goal_m: NDArray[np.float64],
    *,
    size_px: int = FRAME_PX,
    text: list[str] | None = None,
) -> NDArray[np.uint8]:
    """One RGB frame (size_px, size_px, 3), uint8, of a planar arm at ``angles_rad`` (n,)
    (relative, from the vertical) reaching for ``goal_m`` (2,) (m, base frame, y up)."""
    import cv2

    reach = config.reach_m
    scale = 0.45 * size_px / reach  # pixels per metre: the reach fills 90 % of a half side
    centre = np.array([size_px / 2.0, size_px / 2.0])

    def px(point_m: NDArray[np.float64]) -> tuple[int, int]:
        x, y = centre + np.array([point_m[0], -point_m[1]]) * scale
        return round(float(x)), round(float(y))

    frame = np.empty((size_px, size_px, 3), dtype=np.uint8)
    frame[:] = _BACKGROUND
    origin = px(np.zeros(2))
    cv2.circle(frame, origin, round(reach * scale), _WORKSPACE, 1, cv2.LINE_AA)
    cv2.line(frame, (0, origin[1]), (size_px - 1, origin[1]), _WORKSPACE, 1, cv2.LINE_AA)
    goal = px(goal_m)
    radius_px = max(2, round(config.success_distance_m * scale))
    cv2.circle(frame, goal, radius_px, _SUCCESS, -1, cv2.LINE_AA)
    cv2.circle(frame, goal, max(3, size_px // 80), _GOAL, -1, cv2.LINE_AA)
    points = forward_kinematics(np.asarray(angles_rad, dtype=np.float64), config.link_lengths_m)
    pixels = [px(p) for p in points]
    width = max(2, size_px // 60)
    for a, b in itertools.pairwise(pixels):
        cv2.line(frame, a, b, _LINK, width, cv2.LINE_AA)
    base = size_px // 40
    cv2.rectangle(
        frame, (origin[0] - base, origin[1]), (origin[0] + base, origin[1] + base), _LINK, -1
    )
    for joint in pixels[:-1]:
        cv2.circle(frame, joint, width + 2, _JOINT, -1, cv2.LINE_AA)
        cv2.circle(frame, joint, width + 2, _LINK, 2, cv2.LINE_AA)
    cv2.circle(frame, pixels[-1], width + 2, _TIP, -1, cv2.LINE_AA)
    if text:
        caption(frame, text)
    return frame
