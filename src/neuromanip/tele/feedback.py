"""Where the slave's controller gets its measured angles: the simulator's ground truth or
the camera (seed 002, section 7: the camera closes the loop), ``--feedback truth|camera``.

``TruthFeedback``
    The pulled joints' simulated angles, exact and without delay.

``CameraFeedback``
    ``vision.feedback.CameraAngles``: the hand rendered by the scene's camera, through the
    image model, segmented, the pulled joints' angles read from the red markers. It runs in
    one worker thread, which owns the GL context (a context stays on the thread that made
    it), on a copy of the pose, so the server's event loop never waits for a render:

    * the picture taken at one control tick is used at the next one — one control period
      (20 ms at 50 Hz) of camera latency, like a camera read out while it exposes the next
      frame; the first tick uses a picture taken when the feedback was opened;
    * a joint the picture does not show (occluded, ambiguous marker: NaN) keeps its last
      valid measurement; a joint never seen yet is taken at 0, the rest pose every session
      starts in. ``missing`` counts the joint readings so held, ``frames`` the pictures;
    * the camera scene's estimator assumes the undriven joints (sideways joints, thumb) in
      the scene's pose, so the slave pins them there (``pinned_pose_rad``) while the camera
      measures: their references are kept and shown, not applied.

``open_feedback`` picks one; when the camera cannot be opened (no headless GL) it falls back
to the truth and says why in ``status``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import typing
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.sim.sma_hand import SMAHand

FloatArray = NDArray[np.float64]
FeedbackKind = Literal["truth", "camera"]
FEEDBACK_KINDS: tuple[str, ...] = ("truth", "camera")
FRAME_TIMEOUT_S = 30.0  # the first picture compiles shaders; later ones take milliseconds


def check_feedback_kind(kind: str) -> FeedbackKind:
    """``kind`` if it is a known feedback, else ``UserError`` naming ``--feedback``."""
    if kind not in FEEDBACK_KINDS:
        allowed = ", ".join(FEEDBACK_KINDS)
        raise UserError(f"--feedback {kind!r} is not allowed; choose one of {allowed}")
    return typing.cast(FeedbackKind, kind)


class TruthFeedback:
    """The simulator's pulled-joint angles (rad)."""

    mode: str = "truth"

    def __init__(self, status: str = "truth") -> None:
        self.status = status
        self.frames = 0
        self.missing = 0
        self.last_rad: FloatArray | None = None
        self.pinned_pose_rad: FloatArray | None = None

    def measure(self, hand: SMAHand) -> FloatArray:
        """The angles the controller uses now, (n_actuators,)."""
        self.last_rad = np.array(hand.actuated_angles_rad[0])
        return self.last_rad

    def close(self) -> None:
        """Nothing to free."""


@dataclasses.dataclass(frozen=True)
class _PoseView:
    """A copy of what ``CameraAngles`` reads from an ``SMAHand``, for the worker thread."""

    batch: int
    n_actuators: int
    pulled_joint_index: NDArray[np.int64]
    follower_joint_index: NDArray[np.int64]
    passive_pose_rad: FloatArray
    joint_angles_rad: FloatArray

    @classmethod
    def of(cls, hand: SMAHand) -> _PoseView:
        return cls(
            batch=1,
            n_actuators=hand.n_actuators,
            pulled_joint_index=hand.pulled_joint_index.copy(),
            follower_joint_index=hand.follower_joint_index.copy(),
            passive_pose_rad=np.array(hand.passive_pose_rad[:1]),
            joint_angles_rad=np.array(hand.joint_angles_rad[:1]),
        )


class CameraFeedback:
    """The pulled joints' angles from the camera (module notes); ``UserError`` (or the GL
    error) if the camera cannot be opened."""

    mode: str = "camera"

    def __init__(self, hand: SMAHand, *, seed: int = 0) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="tele-feedback")
        try:
            self._angles: Any = self._pool.submit(self._open, seed).result(FRAME_TIMEOUT_S)
        except BaseException:
            self._pool.shutdown(wait=False)
            raise
        self.pinned_pose_rad: FloatArray | None = np.array(self._angles.estimator.passive_pose)
        self._angles.prepare(hand)
        self.status = "camera"
        self.last_rad: FloatArray | None = None
        self._held = np.zeros(hand.n_actuators)
        self.frames = 0
        self.missing = 0
        # the first picture (shader compilation, ~0.1 s) is taken now, not in the loop
        self._pending: Future[FloatArray] | None = self._pool.submit(
            self._capture, _PoseView.of(hand)
        )
        try:
            self._pending.result(FRAME_TIMEOUT_S)
        except BaseException:
            self.close()
            raise

    @staticmethod
    def _open(seed: int) -> Any:
        from neuromanip.vision.feedback import CameraAngles

        return CameraAngles(seed=seed)

    def _capture(self, view: _PoseView) -> FloatArray:
        out = self._angles(typing.cast(SMAHand, view))
        return np.asarray(out[0], dtype=np.float64)

    def measure(self, hand: SMAHand) -> FloatArray:
        """The angles of the picture taken at the previous call (the first call: at
        construction), missing joints held; then the picture of now is started."""
        if self._pending is None:
            self._pending = self._pool.submit(self._capture, _PoseView.of(hand))
        raw = self._pending.result(FRAME_TIMEOUT_S)
        self._pending = self._pool.submit(self._capture, _PoseView.of(hand))
        seen = np.isfinite(raw)
        self.frames += 1
        self.missing += int((~seen).sum())
        self._held = np.where(seen, raw, self._held)
        self.last_rad = self._held.copy()
        return self.last_rad

    def close(self) -> None:
        """Wait for the last picture and free the GL context on its thread."""
        pending, self._pending = self._pending, None
        if pending is not None:
            with contextlib.suppress(Exception):  # a frame failing now changes nothing
                pending.result(FRAME_TIMEOUT_S)
        with contextlib.suppress(Exception):  # a GL context that may already be gone
            self._pool.submit(self._angles.close).result(5.0)
        self._pool.shutdown(wait=False)


Feedback = TruthFeedback | CameraFeedback


def open_feedback(kind: str, hand: SMAHand, *, seed: int = 0) -> Feedback:
    """The feedback ``kind`` asks for; the truth (saying why in ``status``) when the camera
    cannot be opened."""
    if check_feedback_kind(kind) == "truth":
        return TruthFeedback()
    try:
        return CameraFeedback(hand, seed=seed)
    except (UserError, ImportError, RuntimeError, OSError) as exc:
        return TruthFeedback(status=f"truth (camera unavailable: {str(exc).splitlines()[0]})")
