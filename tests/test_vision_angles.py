"""Joint angles from marker blobs: exact recovery from exact blobs, missing and merged
markers reported as missing, the matching rules on hand-made chains, the rendered
pipeline never wrong on random poses, ``estimate_joint_angles`` and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from neuromanip.errors import UserError
from neuromanip.sim.sma.mjcf import forward_kinematics
from neuromanip.studies.camera.study import demo_pose, random_poses
from neuromanip.vision import estimate_joint_angles
from neuromanip.vision.angles import (
    ESTIMATED_INDEX,
    ESTIMATED_JOINTS,
    JointAngleEstimator,
    default_estimator,
)
from neuromanip.vision.angles.calibration import _bias_table
from neuromanip.vision.angles.matching import _accepted, _resolve
from neuromanip.vision.camera import TUNED_SETTINGS, HandCamera, RenderingUnavailable
from neuromanip.vision.segment import Blobs


@pytest.fixture(scope="module")
def estimator() -> JointAngleEstimator:
    return default_estimator()


@pytest.fixture(scope="module")
def hand_camera() -> HandCamera:
    try:
        cam = HandCamera()
    except RenderingUnavailable as exc:
        pytest.skip(f"no OpenGL context: {exc}")
    yield cam
    cam.close()


def _exact_blobs(est: JointAngleEstimator, pose: np.ndarray) -> Blobs:
    """The blobs a perfect camera would give: each marker's projected centre moved by its
    modelled self-occlusion, with the area and size of an unoccluded marker."""
    theta = pose[ESTIMATED_INDEX].reshape(4, 3)
    shift, visible = est._self_occlusion(theta, np.ones((4, 3), dtype=bool))
    uv, z = est.camera.project(forward_kinematics(est.geometry, pose))
    radius = est._focal * est.geometry.marker_radius_m / z[1:, 1:]
    centroids = (uv[1:, 1:] + shift).reshape(12, 2)
    areas = np.rint(0.85 * math.pi * radius**2 * visible).astype(np.int64).reshape(12)
    sizes = np.floor(1.8 * radius).astype(np.int64).reshape(12)
    return Blobs(centroids, areas, np.stack([sizes, sizes], 1))


def test_exact_blobs_give_the_exact_angles(estimator: JointAngleEstimator) -> None:
    pose = demo_pose()
    result = estimator.estimate_from_blobs(_exact_blobs(estimator, pose))
    assert result.reasons == ("",) * 12
    # 3e-4 rad = 0.02 deg: the self-occlusion offset is modelled once, at the first fit
    np.testing.assert_allclose(result.angles_rad, pose[ESTIMATED_INDEX], atol=3e-4)
    uv, _ = estimator.camera.project(forward_kinematics(estimator.geometry, pose))
    np.testing.assert_allclose(result.markers_px, uv[1:, 1:], atol=0.02)


def test_blob_order_does_not_matter(estimator: JointAngleEstimator) -> None:
    blobs = _exact_blobs(estimator, demo_pose())
    perm = np.random.default_rng(1).permutation(12)
    shuffled = Blobs(blobs.centroids[perm], blobs.areas[perm], blobs.sizes[perm])
    a = estimator.estimate_from_blobs(blobs).angles_rad
    b = estimator.estimate_from_blobs(shuffled).angles_rad
    np.testing.assert_allclose(a, b, atol=1e-12)


def test_a_missing_dip_marker_drops_its_finger(estimator: JointAngleEstimator) -> None:
    pose = demo_pose()
    blobs = _exact_blobs(estimator, pose)
    keep = np.ones(12, dtype=bool)
    keep[1] = False  # the index finger's DIP marker is hidden
    result = estimator.estimate_from_blobs(
        Blobs(blobs.centroids[keep], blobs.areas[keep], blobs.sizes[keep])
    )
    measured = result.as_dict()
    # a lone PIP marker does not say which marker it is: all three index angles missing
    assert [measured[f"index.{j}"] for j in ("mcp", "pip", "dip")] == [None] * 3
    assert result.reasons[:3] == ("ambiguous",) * 3
    others = result.angles_rad[3:]
    np.testing.assert_allclose(others, pose[ESTIMATED_INDEX][3:], atol=3e-4)


def test_a_merged_tip_blob_drops_only_that_angle(estimator: JointAngleEstimator) -> None:
    pose = demo_pose()
    blobs = _exact_blobs(estimator, pose)
    areas = blobs.areas.copy()
    areas[2] *= 2  # the index fingertip's blob is two markers merged
    result = estimator.estimate_from_blobs(Blobs(blobs.centroids, areas, blobs.sizes))
    assert result.reasons[:3] == ("", "", "area")
    assert np.isnan(result.angles_rad[2]) and not np.isnan(result.angles_rad[:2]).any()


def test_no_blobs_all_missing(estimator: JointAngleEstimator) -> None:
    empty = Blobs(np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros((0, 2), np.int64))
    result = estimator.estimate_from_blobs(empty)
    assert result.as_dict() == dict.fromkeys(ESTIMATED_JOINTS)
    assert set(result.reasons) == {"not_found"}


def test_matching_rules_on_hand_made_chains() -> None:
    # the longest chain wins; a marker is taken only where the longest chains agree
    assert _accepted([(1, 2, 3), (6,)]) == ((1, 2, 3), "not_found")
    assert _accepted([(1, 2, 3), (1, 2, 4)]) == ((1, 2), "ambiguous")
    assert _accepted([(1, -1, -1)]) == ((1,), "ambiguous")  # -1: a blob may be displaced
    assert _accepted([()]) == ((), "not_found")
    # a blob that one finger takes for certain leaves the other fingers' chains
    assert _resolve([[(1, 2, 3)], [(2, 5), (7, 8)], [()], [()]], exclusive=False)[1] == (
        (7, 8),
        "not_found",
    )
    # a blob that two fingers could take is used by neither
    result = _resolve([[(1, 2, 3)], [(1, 5)], [()], [()]])
    assert result[0] == ((), "ambiguous") and result[1] == ((), "ambiguous")


def test_a_lone_pip_candidate_takes_no_blob_from_another_finger() -> None:
    # The chains of a rendered picture with red objects (seed 0, pose 258 of the study):
    # the index finger's lone PIP candidate 3 is in truth its PIP and the ring's DIP merged;
    # blob 4 is the middle finger's PIP. Had the lone candidate taken blob 3, the ring would
    # have been left with (7, 4): a 24 deg wrong PIP angle. The ring must stay unsure.
    trees = [[(3,)], [(-1, -1, -1), (4,)], [(7, 3), (7, 4)], [(10, 9, 11)]]
    assert _resolve(trees) == [
        ((), "ambiguous"),
        ((), "ambiguous"),
        ((7,), "ambiguous"),
        ((10, 9, 11), "not_found"),
    ]
    # a lone candidate never takes a blob, even without the exclusive rule
    assert _resolve(trees, exclusive=False)[2] == ((7,), "ambiguous")


def test_self_occlusion_table() -> None:
    tilt, bias, visible = _bias_table(0.375)
    assert tilt[0] == 0.0 and abs(bias[0]) < 0.02 and visible[0] > 0.97
    # a link leaning towards the camera hides more of the sphere, on its own side
    assert np.all(np.diff(bias[:80:10]) < 0) and np.all(np.diff(visible[:80:10]) < 0)
    assert -0.2 < bias[60] < -0.05


def test_rendered_random_poses_are_measured_or_missing_never_wrong(
    hand_camera: HandCamera,
) -> None:
    est = JointAngleEstimator(hand_camera.camera, geometry=hand_camera.world.geometry)
    poses = random_poses(25, np.random.default_rng(5))
    errors = []
    for pose in poses:
        result = est.estimate(hand_camera.capture(pose, TUNED_SETTINGS))
        err = np.degrees(np.abs(result.angles_rad - pose[ESTIMATED_INDEX]))
        errors.extend(err[~result.missing])
    errors_deg = np.array(errors)
    assert errors_deg.size > 60  # of 300 angles
    assert np.median(errors_deg) <= 1.0
    assert errors_deg.max() <= 3.0


def test_estimate_joint_angles_on_a_rendered_picture(hand_camera: HandCamera) -> None:
    pose = demo_pose()
    angles = estimate_joint_angles(hand_camera.capture(pose, TUNED_SETTINGS))
    assert list(angles) == list(ESTIMATED_JOINTS)
    truth = dict(zip(ESTIMATED_JOINTS, pose[ESTIMATED_INDEX], strict=True))
    for name, value in angles.items():
        assert value is not None
        assert abs(math.degrees(value - truth[name])) < 1.5, name


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((120, 160, 3), np.float64), "dtype uint8"),
        (np.zeros((240, 320, 3), np.uint8), "calibrated for 160 x 120"),
        (np.zeros((120, 160, 4), np.uint8), "shape"),
        (np.zeros((0, 160, 3), np.uint8), "empty"),
    ],
)
def test_bad_pictures_are_user_errors(image: np.ndarray, message: str) -> None:
    with pytest.raises(UserError, match=message):
        estimate_joint_angles(image)


def test_bad_passive_pose(estimator: JointAngleEstimator) -> None:
    with pytest.raises(UserError, match="passive_pose"):
        JointAngleEstimator(estimator.camera, passive_pose=np.zeros(5))


def test_the_packages_name_every_public_object() -> None:
    """``neuromanip.vision`` and ``neuromanip.vision.angles`` resolve every name of their
    lazy ``__all__``; the configs import without OpenCV or MuJoCo."""
    import subprocess
    import sys

    import neuromanip.vision
    import neuromanip.vision.angles

    for package in (neuromanip.vision, neuromanip.vision.angles):
        for name in package.__all__:
            assert getattr(package, name) is not None, name
    code = (
        "import sys; import neuromanip.vision.angles.config, neuromanip.vision.image, "
        "neuromanip.vision.segment_config; "
        "print(sorted({'cv2', 'mujoco', 'torch'} & set(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
