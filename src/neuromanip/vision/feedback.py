"""Measured angles for a controller: from the simulator's ground truth or from the camera.

A controller that closes its loop through ``measure_angles(hand) -> (batch, n_actuators)``
(rad, the pulled joints of ``SMAHand``, NaN where nothing was measured) can take either of

* ``simulator_angles``: the simulator's state, exact;
* ``CameraAngles``: the hand rendered by the scene's camera (``HandCamera``) at its
  current pose, through the image model, segmented, and the pulled joints' angles read
  from the markers (``JointAngleEstimator``). A joint the camera cannot see (occluded,
  ambiguous, or a thumb actuator) is NaN: the controller must hold its last estimate.
  With ``views`` (e.g. ``vision.views.DEFAULT_VIEWS``: the side camera) every view is
  rendered from the same pose (``HandCameras``) and read by its own calibrated estimator,
  and the readings are fused (``angles.fusion.FusedEstimator``, ``rule``).

The camera scene holds the undriven joints at ``passive_pose_rad()`` (fingers fanned):
``CameraAngles`` sets that pose on the hand it is given, so that picture and estimator
agree.

``CameraMeasure`` is the same camera as the ``measure(angles_true_rad, t_s)`` hook of
``control.pwm.run_control``: a video camera delivers frames at ``rate_hz`` (25 frames/s:
the seed's Sony Handycam through a TV card, PAL video), so a new picture is taken at the
first control tick at or after each frame time and its angles are given to the controller
until the next one; a joint not measured in a frame is NaN, which ``run_control`` replaces
by the last valid measurement (held). With ``truth_where_seen`` it gives the true angle
wherever the camera read one (NaN elsewhere): the loop then differs from the truth only by
the camera's missing readings, not by its angle errors.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import JOINT_NAMES, SMAHand
from neuromanip.sim.sma.mjcf import CameraView, SceneConfig
from neuromanip.vision.angles.config import EstimatorConfig
from neuromanip.vision.angles.result import ESTIMATED_JOINTS
from neuromanip.vision.image import TUNED_SETTINGS, ImageModel
from neuromanip.vision.views import HandCameras, fused_estimator

FloatArray = NDArray[np.float64]
MeasureAngles = Callable[[SMAHand], FloatArray]


def simulator_angles(hand: SMAHand) -> FloatArray:
    """The pulled joints' true angles (rad), (batch, n_actuators)."""
    return hand.actuated_angles_rad


class CameraAngles:
    """``measure_angles`` through the cameras: render every view, image model, segment,
    estimate per view, fuse (one view: that view's reading)."""

    def __init__(
        self,
        scene: SceneConfig | None = None,
        *,
        settings: ImageModel = TUNED_SETTINGS,
        estimator: EstimatorConfig | None = None,
        seed: int = 0,
        views: tuple[CameraView, ...] = (),
        rule: str = "agree",
    ) -> None:
        self.camera = HandCameras(scene, views)
        self.settings = settings
        self.estimator = fused_estimator(self.camera, rule=rule, config=estimator)
        self.rng = np.random.default_rng(seed)
        self.frames = 0
        self.missed = 0

    def prepare(self, hand: SMAHand) -> None:
        """Give ``hand`` the scene's pose of the undriven joints."""
        hand.set_passive_pose(self.estimator.passive_pose)

    def _columns(self, hand: SMAHand) -> NDArray[np.int64]:
        names = [JOINT_NAMES[j] for j in hand.pulled_joint_index]
        return np.array(
            [ESTIMATED_JOINTS.index(n) if n in ESTIMATED_JOINTS else -1 for n in names],
            dtype=np.int64,
        )

    def __call__(self, hand: SMAHand) -> FloatArray:
        """Measured pulled-joint angles (rad), (batch, n_actuators), NaN where unseen."""
        passive = hand.passive_pose_rad.copy()
        undriven = np.ones(20, dtype=bool)
        undriven[hand.pulled_joint_index] = False
        undriven[hand.follower_joint_index[hand.follower_joint_index >= 0]] = False
        if not np.allclose(passive[:, undriven], self.estimator.passive_pose[undriven]):
            raise UserError(
                "the hand's undriven joints are not in the camera scene's pose; call "
                "CameraAngles.prepare(hand) first"
            )
        columns = self._columns(hand)
        out = np.full((hand.batch, hand.n_actuators), np.nan)
        for b, pose in enumerate(hand.joint_angles_rad):
            images = self.camera.capture(pose, self.settings, self.rng)
            angles = self.estimator.estimate(images).angles_rad
            seen = columns >= 0
            out[b, seen] = angles[columns[seen]]
            self.frames += 1
            self.missed += int(np.isnan(out[b]).sum())
        return out

    def close(self) -> None:
        """Free the camera's GL context."""
        self.camera.close()


class CameraMeasure:
    """``measure(angles_true_rad, t_s)`` for ``run_control``: ``hand`` seen by the camera
    at ``rate_hz`` frames per second (see the module notes).

    ``frames`` counts the frame times (each a picture of every hand of the batch),
    ``missing_frames`` (n_actuators,) the pictures in which each actuator's angle was not
    measured (summed over the batch)."""

    def __init__(
        self,
        hand: SMAHand,
        sensor: CameraAngles,
        *,
        rate_hz: float = 25.0,
        truth_where_seen: bool = False,
    ) -> None:
        if not (math.isfinite(rate_hz) and 0.0 < rate_hz <= 1000.0):
            raise UserError(f"rate_hz={rate_hz!r}: the camera's frame rate must be in (0, 1000]")
        self.hand = hand
        self.sensor = sensor
        self.truth_where_seen = truth_where_seen
        self.period_s = 1.0 / rate_hz
        sensor.prepare(hand)
        self.frames = 0
        self.missing_frames = np.zeros(hand.n_actuators, dtype=np.int64)
        self._start_s: float | None = None
        self._frame = -1
        self._last = np.full((hand.batch, hand.n_actuators), np.nan)
        #: per (hand, actuator): frames in which the reading was missing
        self._moving_missing: NDArray[np.int64] | None = None

    def __call__(self, angles_true_rad: FloatArray, t_s: float) -> FloatArray:
        """The latest frame's angles (rad, (batch, n_actuators), NaN where unseen)."""
        if not np.array_equal(angles_true_rad, self.hand.actuated_angles_rad):
            raise UserError(
                "CameraMeasure was called with angles that are not its hand's: pass the hand "
                "it was made for to run_control"
            )
        if self._start_s is None:
            self._start_s = t_s
        frame = math.floor((t_s - self._start_s) / self.period_s + 1e-6)  # frame k at start + kT
        if frame > self._frame:
            self._frame = frame
            self._last = self.sensor(self.hand)
            if self.truth_where_seen:
                self._last = np.where(np.isnan(self._last), np.nan, angles_true_rad)
            self.frames += 1
            missing = np.isnan(self._last)
            self.missing_frames += missing.sum(axis=0)
            if self._moving_missing is None:
                self._moving_missing = np.zeros(missing.shape, dtype=np.int64)
            self._moving_missing += missing
        return self._last.copy()

    def delay_s(self, control_period_s: float) -> float:
        """The mean age (s) of the reading a controller ticking every ``control_period_s``
        gets: a picture shows the pose of the tick it is taken at, and is used until the
        next frame, so (frame period − control period) / 2, 0 when a frame comes every
        tick (the controller's ``PWMConfig.sensor_delay_s``)."""
        return max(0.0, self.period_s - control_period_s) / 2.0

    def missing_frames_moving(self, moving: NDArray[np.bool_]) -> int:
        """Readings missing over the frames on the ``moving`` (batch, n_actuators)
        actuators only."""
        if self._moving_missing is None:
            return 0
        return int((self._moving_missing * moving).sum())

    @property
    def missing_rate(self) -> float:
        """Fraction of (frame, hand, actuator) readings without a measurement."""
        total = self.frames * self.hand.batch * self.hand.n_actuators
        return float(self.missing_frames.sum() / total) if total else 0.0
