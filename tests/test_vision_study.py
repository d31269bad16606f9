"""The camera study and its command: results.json keys, the figures, the copper hand's
failure, bad options; the camera as a controller's ``measure_angles``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import neuromanip.cli
from neuromanip.cli.camera import app as camera_app
from neuromanip.control.pwm import DEG, PWMController, Segment, run_control
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import SMAHand
from neuromanip.studies.camera import (
    CONDITIONS,
    SOURCES,
    CameraStudyConfig,
    ClosedLoopConfig,
    condition_setup,
    evaluate,
    random_poses,
    run,
    run_closed_loop,
)
from neuromanip.studies.camera.loop import protocol_segments
from neuromanip.vision.angles import ESTIMATED_INDEX, JointAngleEstimator
from neuromanip.vision.angles.fusion import FusedEstimator
from neuromanip.vision.camera import HandCamera, RenderingUnavailable
from neuromanip.vision.feedback import CameraAngles, CameraMeasure, simulator_angles
from neuromanip.vision.views import HandCameras


@pytest.fixture(scope="module", autouse=True)
def _needs_gl() -> None:
    try:
        HandCamera().close()
    except RenderingUnavailable as exc:
        pytest.skip(f"no OpenGL context: {exc}")


def test_study_writes_results_and_figures(tmp_path: Path) -> None:
    config = CameraStudyConfig(
        poses=4, speed_frames=4, conditions=("box", "copper"), closed_loop=False
    )
    returned = run(config, tmp_path)
    results = json.loads((tmp_path / "results.json").read_text())
    assert returned == results
    for key in ("median_error_deg", "max_error_deg", "missing_rate", "conditions"):
        assert key in results
    # the fused views beside the seed's view alone
    assert results["views"] == ["hand_cam", "side_cam"] and results["fusion"] == "agree"
    for key in ("missing_rate", "wrong_reading_fraction", "median_error_deg"):
        assert f"{key}_single_view" in results
    box, lone = results["conditions"]["box"], results["conditions_single_view"]["box"]
    # every joint the seed's view reads is read fused, unless the side view disagrees
    assert box["measured"] + box["missing_by_reason"].get("disagree", 0) >= lone["measured"]
    assert results["segment_fps_slowest_view"] > 0 and results["fused_segment_fps"] > 0
    assert (tmp_path / "figures" / "views.png").stat().st_size > 0
    assert set(results["views_picture"]) >= {"hand_cam", "side_cam", "fused_angles_measured"}
    assert results["segment_fps"] > 0 and results["render_fps"] > 0
    assert set(results["conditions"]) == {"box", "copper"}
    # the bare copper hand is red all over: no marker stands out
    assert results["conditions"]["copper"]["missing_rate"] == 1.0
    assert results["sequence"]["copper_hand"]["red_blobs"] == 0
    assert results["sequence"]["fig17_saturation_255"]["angles_measured"] == 12
    for stem in (
        "fig13_normal",
        "fig14_green_box",
        "fig16_brightness_16",
        "fig17_saturation_255",
        "fig18_recognised",
    ):
        assert (tmp_path / "figures" / f"{stem}.png").stat().st_size > 0
    assert json.loads((tmp_path / "config.json").read_text())["camera_study"]["poses"] == 4
    assert (tmp_path / "phases" / "sequence.json").exists()


def test_random_poses_are_seeded_and_within_limits() -> None:
    a = random_poses(5, np.random.default_rng(2))
    b = random_poses(5, np.random.default_rng(2))
    np.testing.assert_array_equal(a, b)
    single = random_poses(20, np.random.default_rng(2), one_finger=True)
    flexed = (single[:, ESTIMATED_INDEX].reshape(20, 4, 3) != 0).any(-1)
    assert (flexed.sum(1) == 1).all()


def test_bad_study_options() -> None:
    with pytest.raises(UserError, match="unknown condition"):
        CameraStudyConfig(conditions=("box", "fog"))
    with pytest.raises(UserError, match="must include 'box'"):
        CameraStudyConfig(conditions=("copper",))
    with pytest.raises(UserError, match="poses"):
        CameraStudyConfig(poses=0)


def test_scales_are_what_reproduce_ran() -> None:
    assert CameraStudyConfig.smoke() == CameraStudyConfig(
        poses=2, speed_frames=5, loop_hands=1, loop_train_trials=0, loop_step_s=0.5,
        loop_rest_s=0.2,
    )  # fmt: skip
    assert CameraStudyConfig.quick() == CameraStudyConfig(
        poses=20, speed_frames=100, loop_hands=1, loop_train_trials=3
    )
    assert CameraStudyConfig.paper() == CameraStudyConfig(poses=500, speed_frames=300)
    with pytest.raises(UserError, match="loop_step_s"):
        CameraStudyConfig(loop_step_s=0.0)  # refused before anything runs


def test_a_finished_run_is_kept_resumed_or_forced(tmp_path: Path) -> None:
    config = CameraStudyConfig(poses=2, speed_frames=2, conditions=("box",), closed_loop=False)
    first = run(config, tmp_path)
    assert (tmp_path / "phases" / "condition_box.json").exists()
    with pytest.raises(UserError, match="--force"):
        run(config, tmp_path)
    assert run(config, tmp_path, resume=True) == first  # reused as it is
    with pytest.raises(UserError, match="poses"):
        run(CameraStudyConfig(poses=3, conditions=("box",)), tmp_path, resume=True)
    (tmp_path / "results.json").unlink()  # interrupted before the results: phases reused
    again = run(config, tmp_path, resume=True)
    assert again["conditions"] == first["conditions"]
    forced = run(CameraStudyConfig(poses=3, speed_frames=2, conditions=("box",),
                                   closed_loop=False), tmp_path, force=True)  # fmt: skip
    assert forced["poses"] == 3


def test_camera_command(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["camera", "--out", str(out), "--scale", "smoke", "--poses", "2", "--quiet"]
    result = CliRunner().invoke(
        neuromanip.cli.app,
        [*args, "--speed-frames", "2", "--condition", "box", "--no-closed-loop"],
    )
    assert result.exit_code == 0, result.output
    assert "median error" in result.output
    assert set(json.loads((out / "results.json").read_text())["conditions"]) == {"box"}
    again = CliRunner().invoke(camera_app, args[1:])
    assert again.exit_code == 2 and "--force" in again.output
    bad = CliRunner().invoke(camera_app, ["--out", str(out), "--condition", "fog"])
    assert bad.exit_code == 2 and "unknown condition 'fog'" in bad.output
    bad = CliRunner().invoke(camera_app, ["--out", str(out), "--set", "fog=1"])
    assert bad.exit_code == 2 and "unknown key 'fog'" in bad.output
    bad = CliRunner().invoke(camera_app, ["--out", str(out), "--scale", "huge"])
    assert bad.exit_code == 2


def test_camera_as_measure_angles() -> None:
    hand = SMAHand(batch=2)
    sensor = CameraAngles()
    try:
        with pytest.raises(UserError, match="prepare"):
            sensor(hand)
        sensor.prepare(hand)
        hand.advance(np.array([0.0, 0.3] * 4), 20.0, 300)  # distal units pulled a little
        measured = sensor(hand)
        truth = simulator_angles(hand)
        assert measured.shape == truth.shape == (2, 8)
        seen = ~np.isnan(measured)
        assert seen.sum() >= 8
        np.testing.assert_allclose(measured[seen], truth[seen], atol=np.radians(1.5))
        assert sensor.frames == 2
    finally:
        sensor.close()


def test_camera_measure_takes_frames_at_its_rate_and_checks_its_hand() -> None:
    hand = SMAHand(batch=1)
    sensor = CameraAngles()
    try:
        camera = CameraMeasure(hand, sensor, rate_hz=10.0)  # prepares the hand
        hand.advance(np.array([0.6] * 8), 20.0, 1400)  # every wire heated: 6-13 deg
        assert np.degrees(hand.actuated_angles_rad).min() > 5.0
        controller = PWMController(
            batch=1,
            n_actuators=hand.n_actuators,
            limits_rad=hand.actuated_limits_rad,
            actuator_names=hand.actuator_names,
        )
        trace = run_control(
            controller, hand, [Segment(0.5, 40 * DEG)], 20.0, record=True, measure=camera
        )
        # ticks at t = 0, 0.02, ..., 0.48 s: frames at 0, 0.1, 0.2, 0.3, 0.4 s
        assert camera.frames == 5 and sensor.frames == 5
        seen = trace.measured_rad  # what the controller was given, tick by tick
        np.testing.assert_array_equal(seen[1:5], np.repeat(seen[:1], 4, axis=0))
        assert 0.0 <= camera.missing_rate <= 1.0
        # the frame at 0.4 s shows the pose of then, to the estimator's accuracy
        true_then = trace.angle_rad[19]  # the angle at the end of tick 19 = t 0.40 s
        last = seen[20]
        ok = ~np.isnan(camera._last[0])
        # within the goal for a measured angle (3 deg): at this pose the PIP-driven distal
        # unit reads 1.66 deg off, the estimator's own error (the same reading by a lone
        # HandCamera + JointAngleEstimator)
        np.testing.assert_allclose(last[ok], true_then[ok], atol=np.radians(3.0))
        with pytest.raises(UserError, match="not its hand"):
            camera(hand.actuated_angles_rad + 0.1, 1.0)
        with pytest.raises(UserError, match="rate_hz"):
            CameraMeasure(hand, sensor, rate_hz=0.0)
    finally:
        sensor.close()


def test_closed_loop_both_ways_on_a_short_staircase() -> None:
    config = ClosedLoopConfig(hands=1, train_hands=1, train_trials=1, step_s=0.5, rest_s=0.2)
    loop = run_closed_loop(config)
    for protocol in ("all_fingers", "one_finger"):
        assert set(loop[protocol]) == set(SOURCES)
        for source in SOURCES:
            run = loop[protocol][source]
            table = run["table"]
            assert [row["desired_deg"] for row in table] == list(range(10, 100, 10))
            assert all(row["min_deg"] <= row["max_deg"] for row in table)
            assert run["max_abs_error_deg"] == max(r["max_abs_error_deg"] for r in table)
        camera = loop[protocol]["camera"]
        assert camera["pictures"] == round((0.2 + 9 * 0.5) * 50)  # one per 50 Hz tick
        truth = loop[protocol]["truth"]  # watched by both cameras, not fed back
        for view in ("fused", "single_view"):
            assert 0.0 <= truth[f"watched_missing_rate_moving_{view}"] <= 1.0
        assert 0.0 <= camera["missing_rate"] <= 1.0
        assert set(camera["missing_rate_by_actuator"]) == set(SMAHand().actuator_names)
    # all fingers: 8 actuators per step; one finger: the two of finger 0 (the index)
    assert loop["all_fingers"]["truth"]["measurements_per_step"] == 8
    assert loop["one_finger"]["truth"]["measurements_per_step"] == 2


def test_one_finger_protocol_moves_finger_b_mod_4_of_hand_b() -> None:
    segments = protocol_segments("one_finger", 5, 1.0, 0.5)
    assert not np.any(segments[0].reference_rad)  # the rest
    ref = np.asarray(segments[1].reference_rad)  # desired 10 deg
    expected = np.zeros((5, 8))
    for b, f in enumerate((0, 1, 2, 3, 0)):
        expected[b, 2 * f : 2 * f + 2] = np.radians(10.0)
    np.testing.assert_allclose(ref, expected)
    with pytest.raises(UserError, match="unknown protocol"):
        ClosedLoopConfig(protocols=("both_hands",))


@pytest.mark.slow
def test_camera_part_smoke_report(tmp_path: Path) -> None:
    from neuromanip.executors import LocalExecutor
    from neuromanip.studies.camera import part as camera_part

    assert camera_part.PART.runner is not None
    report = camera_part.PART.runner(tmp_path, "smoke", LocalExecutor(workers=1))
    quantities = [row.quantity for row in report.rows]
    assert "green box: median joint-angle error, fused (deg)" in quantities
    for source in ("camera", "noisy_truth", "camera_tolerant", "noisy_truth_tolerant"):
        assert sum(f"via {source}:" in q for q in quantities) == 18  # 9 steps x 2 protocols
    assert {f.png.name for f in report.figures} >= {"sequence.png", "fig11_closed_loop.png"}
    assert report.results["camera_closed_loop_hands"] == 1


@pytest.mark.slow
def test_red_objects_give_missing_never_wrong_angles() -> None:
    # the study's first 260 poses with red objects (seed 0), the 259th of which once gave
    # a 24 deg wrong PIP angle (a lone PIP candidate took another finger's blob)
    config = CameraStudyConfig(poses=500)
    poses = random_poses(500, np.random.default_rng(config.seed))[:260]
    scene, settings = condition_setup("red_objects", config)
    with HandCameras(scene, views=()) as camera:  # the seed's view alone
        estimator = JointAngleEstimator(camera.cameras[0], geometry=camera.world.geometry)
        rng = np.random.default_rng([config.seed, CONDITIONS.index("red_objects")])
        errors = evaluate(camera, FusedEstimator([estimator]), settings, poses, rng)["errors"]
    measured = errors[~np.isnan(errors)]
    assert measured.size > 20
    assert measured.max() <= 3.0
