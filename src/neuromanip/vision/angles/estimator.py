"""The joint-angle estimator: segmentation, then steps 2-4 of the package notes for one
picture (``JointAngleEstimator``), and the calibrated default estimator."""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.sim.sma.mjcf import HandGeometry, HandScene, SceneConfig
from neuromanip.vision.angles.config import EstimatorConfig
from neuromanip.vision.angles.fit import Fitting
from neuromanip.vision.angles.matching import Matching
from neuromanip.vision.angles.occlusion import Occlusion
from neuromanip.vision.angles.result import ESTIMATED_INDEX, AngleEstimate
from neuromanip.vision.camera import camera_from_mujoco
from neuromanip.vision.image import Image, check_image
from neuromanip.vision.segment import Blobs
from neuromanip.vision.segment_config import SegmentConfig

FloatArray = NDArray[np.float64]


class JointAngleEstimator(Matching, Fitting, Occlusion):
    """Marker blobs → flexion angles for one calibrated camera and hand (see the notes of
    ``neuromanip.vision.angles``); built by ``Calibration.__init__`` from the camera, the
    hand's geometry, the passive pose and the tolerances."""

    def estimate(self, image: Image) -> AngleEstimate:
        """Angles from an RGB picture of the calibrated size."""
        check_image(image, width=self.camera.width, height=self.camera.height)
        return self.estimate_from_blobs(self.segmenter.blobs(image))

    def estimate_from_blobs(self, blobs: Blobs) -> AngleEstimate:
        """Angles from already segmented blobs.

        Per picture the work is a dozen blobs and at most twelve markers, so steps 2-4 run
        as plain Python on floats, finger by finger (numpy's per-call cost on arrays this
        small is larger than the arithmetic)."""
        chains: list[tuple[int, ...]] = [()] * 4
        reasons = [["not_found"] * 3 for _ in range(4)]
        if len(blobs):
            chains, reasons = self._match(blobs)
        centroids = blobs.centroids.tolist()
        theta: list[list[float]] = [[0.0, 0.0, 0.0] for _ in range(4)]
        visible: list[list[float]] = [[1.0, 1.0, 1.0] for _ in range(4)]
        points: list[list[tuple[float, float, float]]] = [[] for _ in range(4)]
        for f, chain in enumerate(chains):
            if chain:
                # 3. Fit, with each marker's centroid less its self-occlusion offset.
                target = [centroids[b] for b in chain]
                theta[f] = self._sequential_finger(f, target)
                shift, visible[f] = self._occlusion_finger(f, theta[f], len(chain))
                target = [[t[0] - s[0], t[1] - s[1]] for t, s in zip(target, shift, strict=False)]
                for _ in range(2):
                    theta[f] = self._gauss_newton_finger(f, theta[f], target)
            points[f] = self._image_points(f, theta[f], len(chain))
        # 4. Checks.
        why = self._reject(blobs, chains, points, visible)
        out: list[str] = []
        for f in range(4):
            for j in range(3):
                if not reasons[f][j]:
                    bad = [why[f][k] for k in range(j + 1) if why[f][k]]
                    reasons[f][j] = bad[0] if bad else ""
            if not reasons[f][0] and reasons[f][1]:
                reasons[f][0] = reasons[f][1]  # the PIP marker needs the DIP's confirmation
            out.extend(reasons[f])
        nan = math.nan
        angles = [theta[k // 3][k % 3] if not out[k] else nan for k in range(12)]
        markers = [  # the measured ones are a prefix of each finger's markers
            points[k // 3][k % 3 + 1][:2] if not out[k] else (nan, nan) for k in range(12)
        ]
        return AngleEstimate(
            angles_rad=np.array(angles),
            markers_px=np.array(markers).reshape(4, 3, 2),
            reasons=tuple(out),
        )

    def pose_from_angles(self, angles_rad: ArrayLike) -> FloatArray:
        """The 20-DOF pose (rad) of twelve flexion angles (NaN → 0) and the passive pose."""
        pose = self.passive_pose.copy()
        pose[ESTIMATED_INDEX] = np.nan_to_num(np.asarray(angles_rad, dtype=np.float64).ravel())
        return pose


def estimator_for(
    scene: SceneConfig | None = None,
    geometry: HandGeometry | None = None,
    *,
    config: EstimatorConfig | None = None,
    segment: SegmentConfig | None = None,
) -> JointAngleEstimator:
    """An estimator calibrated from the MuJoCo camera of ``scene`` (no GL needed)."""
    world = HandScene(geometry, scene)
    camera = camera_from_mujoco(
        world.model,
        world.data,
        "hand_cam",
        width=world.scene.width_px,
        height=world.scene.height_px,
    )
    return JointAngleEstimator(camera, geometry=world.geometry, config=config, segment=segment)


@functools.cache
def default_estimator() -> JointAngleEstimator:
    """The estimator of the default scene (``SceneConfig()``), calibrated once."""
    return estimator_for()


def estimate_joint_angles(image: Image) -> dict[str, float | None]:
    """Flexion angles (rad) of the four fingers, by joint name (``ESTIMATED_JOINTS``),
    from a 160 × 120 RGB picture (uint8) of the default scene; ``None`` where a marker is
    missing, occluded or ambiguous."""
    return default_estimator().estimate(image).as_dict()
