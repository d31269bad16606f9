"""The added camera views (issue 17 part 3): the side camera's MJCF pose and calibration,
its rendered picture, the seed's view unchanged beside it, the fusion rules' exact answers,
the fused camera as a controller's measurement, and bad input."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator

import numpy as np
import pytest

from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import SMAHand
from neuromanip.sim.sma.mjcf import (
    SIDE_VIEW,
    CameraView,
    HandScene,
    SceneConfig,
    forward_kinematics,
    passive_pose_rad,
)
from neuromanip.studies.camera.config import FUSION_RULES as STUDY_RULES
from neuromanip.studies.camera.config import VIEW_NAMES, CameraStudyConfig
from neuromanip.vision.angles.fusion import FUSION_RULES, FusedEstimator
from neuromanip.vision.angles.result import ESTIMATED_INDEX, AngleEstimate
from neuromanip.vision.camera import TUNED_SETTINGS, HandCamera, RenderingUnavailable
from neuromanip.vision.feedback import CameraAngles, CameraMeasure, simulator_angles
from neuromanip.vision.segment import Blobs
from neuromanip.vision.views import (
    DEFAULT_VIEWS,
    VIEW_ALONE,
    HandCameras,
    view_estimators,
    views_by_name,
)


@pytest.fixture(scope="module")
def cameras() -> Iterator[HandCameras]:
    try:
        cams = HandCameras()
    except RenderingUnavailable as exc:
        pytest.skip(f"no OpenGL context: {exc}")
    yield cams
    cams.close()


def _estimate(angles_deg: list[float]) -> AngleEstimate:
    angles = np.radians(np.asarray(angles_deg, dtype=np.float64))
    reasons = tuple("" if math.isfinite(a) else "ambiguous" for a in angles)
    return AngleEstimate(angles, np.full((4, 3, 2), np.nan), reasons)


def _no_blobs() -> Blobs:
    return Blobs(np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros((0, 2), np.int64))


# ------------------------------------------------------------------ the side camera
def test_side_camera_is_calibrated_from_its_mjcf_pose() -> None:
    world = HandScene(views=(SIDE_VIEW,))
    assert world.camera_names == ("hand_cam", "side_cam")
    side = view_estimators()[1].camera
    # the pose written into the MJCF: 0.42 m from the target at azimuth -60, elevation -40
    az, el = math.radians(-60.0), math.radians(-40.0)
    target = np.asarray(SceneConfig().camera_target_m)
    towards = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    np.testing.assert_allclose(side.position, target + 0.42 * towards, atol=1e-12)
    np.testing.assert_allclose(side.rotation[2], -towards, atol=1e-12)  # looks at the target
    # intrinsics from the 23.1 deg lens at 160 x 120, pixel-index principal point
    focal = 60.0 / math.tan(math.radians(23.1) / 2)
    assert side.fx == pytest.approx(focal, rel=1e-12) and side.fy == pytest.approx(focal)
    assert (side.cx, side.cy, side.width, side.height) == (79.5, 59.5, 160, 120)
    # a known marker, the straight index finger's tip, projected by hand
    tip = forward_kinematics(world.geometry, passive_pose_rad())[1, 3]
    right, up = SIDE_VIEW.camera_pose(SceneConfig())[1:]
    p = tip - side.position
    z = float(p @ -towards)
    expected = (79.5 + focal * float(p @ right) / z, 59.5 - focal * float(p @ up) / z)
    uv, depth = side.project(tip)
    np.testing.assert_allclose(uv, expected, atol=1e-9)
    assert depth == pytest.approx(z)
    assert 0 < expected[0] < 159 and 0 < expected[1] < 119  # in the picture


def test_side_view_shows_the_markers_where_its_calibration_puts_them(
    cameras: HandCameras,
) -> None:
    pose = passive_pose_rad()
    seed_view, side_view = cameras.capture(pose, TUNED_SETTINGS)
    assert seed_view.shape == side_view.shape == (120, 160, 3)
    est = view_estimators()[1]
    blobs = est.segmenter.blobs(side_view)
    uv, _ = cameras.cameras[1].project(forward_kinematics(cameras.world.geometry, pose)[1:, 1:])
    gaps = np.hypot(*(blobs.centroids[None, None] - uv[:, :, None]).transpose(3, 0, 1, 2))
    nearest = gaps.min(-1)  # (4 fingers, 3 markers) px to the nearest blob centroid
    assert (nearest < 1.0).sum() >= 10, nearest
    estimate = est.estimate(side_view)
    measured = ~estimate.missing
    assert measured.sum() >= 4  # 5 of 12 with the fingers straight (measured)
    np.testing.assert_allclose(estimate.angles_rad[measured], 0.0, atol=math.radians(1.5))


def test_the_seed_view_is_unchanged_by_the_added_camera(cameras: HandCameras) -> None:
    pose = passive_pose_rad()
    pose[ESTIMATED_INDEX] = np.radians(np.tile([40.0, 30.0, 20.0], 4))
    try:
        with HandCamera() as alone:
            before = alone.render(pose)
    except RenderingUnavailable as exc:
        pytest.skip(f"no OpenGL context: {exc}")
    np.testing.assert_array_equal(cameras.render(pose)[0], before)


def test_without_a_window_the_box_hides_part_of_the_hand_from_the_side_camera() -> None:
    shut = dataclasses.replace(SIDE_VIEW, box_window=False)
    try:
        with HandCameras(views=(shut,)) as closed, HandCameras() as open_:
            pose = passive_pose_rad()
            walled = closed.capture(pose, TUNED_SETTINGS)[1]
            through = open_.capture(pose, TUNED_SETTINGS)[1]
    except RenderingUnavailable as exc:
        pytest.skip(f"no OpenGL context: {exc}")
    segmenter = view_estimators()[1].segmenter
    # the side camera looks in through the box's open side from below: the bottom wall's
    # front edge hides the thumb and the knuckles (measured: 12 blobs against 15)
    assert len(segmenter.blobs(walled)) + 3 <= len(segmenter.blobs(through))
    assert len(segmenter.blobs(through)) >= 15


# ------------------------------------------------------------------ the fusion rules
def test_a_joint_one_view_reads_is_that_views_reading_exactly() -> None:
    estimators = view_estimators()
    nan = math.nan
    seed = _estimate([nan] * 12)
    side = _estimate([12.5, 7.25, nan, *([nan] * 9)])
    for rule in ("any", "agree"):
        fused = FusedEstimator(estimators, rule=rule).fuse([seed, side], [_no_blobs()] * 2)
        assert fused.angles_rad[0] == side.angles_rad[0]  # bit for bit
        assert fused.angles_rad[1] == side.angles_rad[1]
        assert fused.used.tolist() == [1, 1] + [0] * 10
        assert fused.reasons[:3] == ("", "", "unseen")


def test_two_views_are_averaged_or_missing_when_they_disagree() -> None:
    estimators = view_estimators()
    nan = math.nan
    seed = _estimate([30.0, 20.0, nan, *([nan] * 9)])
    side = _estimate([31.0, 23.0, nan, *([nan] * 9)])
    blobs = [_no_blobs()] * 2
    agree = FusedEstimator(estimators, rule="agree", agree_deg=2.0).fuse([seed, side], blobs)
    assert math.degrees(agree.angles_rad[0]) == pytest.approx(30.5, abs=1e-12)
    assert math.isnan(agree.angles_rad[1]) and agree.reasons[1] == "disagree"  # 3 deg apart
    merged = FusedEstimator(estimators, rule="any").fuse([seed, side], blobs)
    assert math.degrees(merged.angles_rad[1]) == pytest.approx(21.5, abs=1e-12)
    assert merged.used[:2].tolist() == [2, 2]


def test_a_view_gives_alone_only_the_joints_it_is_trusted_with() -> None:
    estimators = view_estimators()
    nan = math.nan
    seed = _estimate([nan, nan, nan, 40.0, 30.0, 20.0, *([nan] * 6)])
    side = _estimate([10.0, 5.0, 15.0, 40.5, 29.0, 20.5, *([nan] * 6)])
    fused = FusedEstimator(estimators, alone=[None, ("mcp",)])
    out = fused.fuse([seed, side], [_no_blobs()] * 2)
    assert out.angles_rad[0] == side.angles_rad[0]  # the side view's MCP stands alone
    assert np.isnan(out.angles_rad[1:3]).all() and out.reasons[1:3] == ("unconfirmed",) * 2
    # beside the seed's view its PIP and DIP count: averaged
    np.testing.assert_allclose(np.degrees(out.angles_rad[3:6]), [40.25, 29.5, 20.25])
    assert VIEW_ALONE == {"side_cam": ("mcp",)}  # what fused_estimator gives the side view
    with pytest.raises(UserError, match="alone must give"):
        FusedEstimator(estimators, alone=[None, ("wrist",)])
    with pytest.raises(UserError, match="alone must give"):
        FusedEstimator(estimators, alone=[None])


def test_checked_rule_drops_a_reading_the_other_view_contradicts() -> None:
    estimators = view_estimators()
    nan = math.nan
    seed = _estimate([20.0, 10.0, nan, *([nan] * 9)])
    none = _estimate([nan] * 12)
    checked = FusedEstimator(estimators, rule="checked")
    # the side view shows no blob where the index's PIP and DIP markers would be
    out = checked.fuse([seed, none], [_no_blobs()] * 2)
    assert np.isnan(out.angles_rad[:2]).all() and out.reasons[:2] == ("contradicted",) * 2
    # blobs exactly where the side camera sees them: the reading stands
    theta = [math.radians(20.0), math.radians(10.0), 0.0]
    points = estimators[1]._image_points(0, theta, 2)[1:]
    there = Blobs(np.array([p[:2] for p in points]), np.array([30, 30]), np.array([[7, 7], [7, 7]]))
    kept = checked.fuse([seed, none], [_no_blobs(), there])
    np.testing.assert_array_equal(kept.angles_rad[:2], seed.angles_rad[:2])


def test_fused_camera_measures_the_hand_to_its_accuracy() -> None:
    hand = SMAHand(batch=1)
    try:
        fused = CameraAngles(views=DEFAULT_VIEWS)
        single = CameraAngles()
    except RenderingUnavailable as exc:
        pytest.skip(f"no OpenGL context: {exc}")
    try:
        fused.prepare(hand)
        hand.advance(np.array([0.6] * 8), 20.0, 1400)  # every wire heated: 6-13 deg
        truth = simulator_angles(hand)
        a, b = fused(hand), single(hand)
        seen = ~np.isnan(a)
        assert seen.sum() >= 4 and (~np.isnan(b)).sum() >= 4
        np.testing.assert_allclose(a[seen], truth[seen], atol=math.radians(1.5))
        # a joint the seed's view reads is read fused unless the side view disagrees
        images = fused.camera.capture(hand.joint_angles_rad[0])
        estimate = fused.estimator.estimate(images)
        kept = ~estimate.views[0].missing & ~estimate.missing
        dropped = ~estimate.views[0].missing & estimate.missing
        assert all(estimate.reasons[k] == "disagree" for k in np.flatnonzero(dropped))
        assert kept.sum() + dropped.sum() == (~estimate.views[0].missing).sum()
        # truth_where_seen: the true angles exactly where the views read one
        measure = CameraMeasure(hand, fused, rate_hz=50.0, truth_where_seen=True)
        given = measure(hand.actuated_angles_rad, 0.0)
        ok = ~np.isnan(given)
        np.testing.assert_array_equal(given[ok], hand.actuated_angles_rad[ok])
        assert ok.sum() == seen.sum()
    finally:
        fused.close()
        single.close()


# ------------------------------------------------------------------ bad input
def test_bad_views_and_rules_are_refused_in_one_line() -> None:
    with pytest.raises(UserError, match="unknown camera view 'fog'; valid: hand_cam, side_cam"):
        views_by_name(["fog"])
    assert views_by_name(["hand_cam", "side_cam"]) == (SIDE_VIEW,)
    with pytest.raises(UserError, match="name='hand_cam'"):
        CameraView(name="hand_cam")
    with pytest.raises(UserError, match="distinct names"):
        HandScene(views=(SIDE_VIEW, SIDE_VIEW))
    with pytest.raises(UserError, match="fusion rule 'best' unknown"):
        FusedEstimator(view_estimators(), rule="best")
    with pytest.raises(UserError, match="1 picture"):
        FusedEstimator(view_estimators()).estimate([np.zeros((120, 160, 3), np.uint8)])
    with pytest.raises(UserError, match="unknown camera view 'top'"):
        CameraStudyConfig(views=("top",))
    with pytest.raises(UserError, match="fusion"):
        CameraStudyConfig(fusion="best")
    assert STUDY_RULES == FUSION_RULES and set(VIEW_NAMES) == {SIDE_VIEW.name}
