"""Where the slave's controller gets its measured angles: the simulator's ground truth or
the camera (seed 002, section 7: the camera closes the loop), ``--feedback truth|camera``.

``TruthFeedback``
    The pulled joints' simulated angles, exact and without delay.

``CameraFeedback``
    ``vision.feedback.CameraAngles``: the hand rendered by the scene's camera and the added
    views (``views``: by default ``vision.views.DEFAULT_VIEWS``, the side camera), through
    the image model, segmented, the pulled joints' angles read from the red markers of each
    view and fused (issue 17: one view alone misses half the readings with the fingers
    flexed alike; ``views=()`` is the seed's single camera). It runs in
    a process of its own (a camera is a device of its own: its GL context, and its Python
    work does not compete with the server's event loop for the interpreter), on a copy of
    the pose sent over a pipe, so the server never waits for a render:

    * the picture taken at one control tick is used at the next one — one control period
      (20 ms at 50 Hz) of camera latency, like a camera read out while it exposes the next
      frame; the first tick uses a picture taken when the feedback was opened. A picture
      not ready by then (a busy machine) is waited for with ``wait=True`` (deterministic:
      the tests), and otherwise skipped: the controller keeps the last measurement, the
      next picture starts when the camera is free, and ``late`` counts the skipped ticks
      (the server must keep real time);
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
import multiprocessing
import typing
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import SMAHand
from neuromanip.tele.config import FEEDBACK_KINDS as FEEDBACK_KINDS
from neuromanip.tele.config import FeedbackKind as FeedbackKind
from neuromanip.tele.config import check_feedback_kind as check_feedback_kind

FloatArray = NDArray[np.float64]
FRAME_TIMEOUT_S = 30.0  # the first picture compiles shaders; later ones take milliseconds
#: The added camera views of the camera feedback by default (``sim.sma.mjcf.VIEWS``).
DEFAULT_VIEW_NAMES: tuple[str, ...] = ("side_cam",)


class TruthFeedback:
    """The simulator's pulled-joint angles (rad)."""

    mode: str = "truth"

    def __init__(self, status: str = "truth") -> None:
        self.status = status
        self.frames = 0
        self.missing = 0
        self.late = 0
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


def _camera_process(conn: Connection, seed: int, views: tuple[str, ...]) -> None:
    """The camera's own process: open ``CameraAngles`` with the added ``views`` (names),
    then answer every pose with the pulled joints' measured angles (NaN where unseen)
    until told to stop (``None``)."""
    try:
        from neuromanip.vision.feedback import CameraAngles
        from neuromanip.vision.views import views_by_name

        camera = CameraAngles(seed=seed, views=views_by_name(views))
    except BaseException as exc:  # reported to the slave, which falls back to the truth
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ok", camera.estimator.passive_pose))
    try:
        while (fields := conn.recv()) is not None:
            view = _PoseView(**fields)
            conn.send(np.asarray(camera(typing.cast(SMAHand, view))[0], dtype=np.float64))
    except (EOFError, OSError):  # the slave is gone
        pass
    finally:
        camera.close()


class CameraFeedback:
    """The pulled joints' angles from the camera (module notes), rendered and read in a
    process of its own (its GL context, and no contention with the server's event loop
    for the interpreter); ``RuntimeError`` if the camera cannot be opened."""

    mode: str = "camera"

    def __init__(
        self,
        hand: SMAHand,
        *,
        seed: int = 0,
        wait: bool = False,
        views: tuple[str, ...] = DEFAULT_VIEW_NAMES,
    ) -> None:
        self.wait = wait
        self.views = ("hand_cam", *views)
        ctx = multiprocessing.get_context("spawn")  # no fork of a threaded, GL-using parent
        self._conn, child = ctx.Pipe()
        self._process = ctx.Process(
            target=_camera_process,
            args=(child, seed, tuple(views)),
            name="tele-camera",
            daemon=True,
        )
        self._process.start()
        child.close()
        self._busy = False
        try:
            status, payload = self._receive()
            if status != "ok":
                raise RuntimeError(str(payload))
            self.pinned_pose_rad: FloatArray | None = np.asarray(payload, dtype=np.float64)
            hand.set_passive_pose(self.pinned_pose_rad)  # the scene's undriven joints
            # the first picture (shader compilation, ~0.1 s) is taken now, not in the loop
            self._request(hand)
            self._first = self._receive()
        except BaseException:
            self.close()
            raise
        self.status = "camera"
        self.last_rad: FloatArray | None = None
        self._held = np.zeros(hand.n_actuators)
        self.frames = 0
        self.missing = 0
        self.late = 0

    def _request(self, hand: SMAHand) -> None:
        self._conn.send(dataclasses.asdict(_PoseView.of(hand)))
        self._busy = True

    def _receive(self) -> Any:
        if not self._conn.poll(FRAME_TIMEOUT_S):
            raise RuntimeError(f"the camera process gave no answer in {FRAME_TIMEOUT_S:g} s")
        try:
            answer = self._conn.recv()
        except (EOFError, OSError):
            self._process.join(1.0)
            raise RuntimeError(
                f"the camera process stopped (exit code {self._process.exitcode}; its error "
                "is on stderr)"
            ) from None
        self._busy = False
        return answer

    def measure(self, hand: SMAHand) -> FloatArray:
        """The angles of the picture taken at the previous call (the first call: at
        construction), missing joints held; then the picture of now is started."""
        if self._first is not None:
            raw, self._first = self._first, None
        elif self.wait or self._conn.poll(0):
            raw = self._receive()
        else:  # the picture is not ready: keep the last measurement
            self.late += 1
            self.last_rad = self._held.copy()
            return self.last_rad
        self._request(hand)
        raw = np.asarray(raw, dtype=np.float64)
        seen = np.isfinite(raw)
        self.frames += 1
        self.missing += int((~seen).sum())
        self._held = np.where(seen, raw, self._held)
        self.last_rad = self._held.copy()
        return self.last_rad

    def close(self) -> None:
        """Stop the camera process (it frees its GL context)."""
        with contextlib.suppress(Exception):
            if self._busy:
                self._receive()
            self._conn.send(None)
        self._process.join(5.0)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(5.0)
        self._conn.close()


Feedback = TruthFeedback | CameraFeedback


def open_feedback(
    kind: str,
    hand: SMAHand,
    *,
    seed: int = 0,
    wait: bool = False,
    views: tuple[str, ...] = DEFAULT_VIEW_NAMES,
) -> Feedback:
    """The feedback ``kind`` asks for; the truth (saying why in ``status``) when the camera
    cannot be opened. ``wait``: wait for every picture; ``views``: the added camera views
    (``CameraFeedback``)."""
    if check_feedback_kind(kind) == "truth":
        return TruthFeedback()
    try:
        return CameraFeedback(hand, seed=seed, wait=wait, views=views)
    except (UserError, RuntimeError, OSError) as exc:
        return TruthFeedback(status=f"truth (camera unavailable: {str(exc).splitlines()[0]})")
