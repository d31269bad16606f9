"""The slave's controller (the seed's PWM controller behind the DutyController interface)
and its measured angles (ground truth or the camera, missing markers held)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from neuromanip.control.pwm import PWMConfig, PWMController
from neuromanip.errors import UserError
from neuromanip.runs import save_checkpoint, to_jsonable
from neuromanip.sim.sma.hand import JOINT_NAMES, SMAHand
from neuromanip.tele.controller import (
    SMA_CHECKPOINT_KIND,
    PWMAdapterConfig,
    PWMDutyController,
)
from neuromanip.tele.feedback import CameraFeedback, TruthFeedback
from neuromanip.tele.glove import demo_recording
from neuromanip.tele.slave import PIDutyController, SlaveConfig, SlaveHand, make_controller

DEG = math.pi / 180.0


def _pwm(hand: SMAHand, config: PWMConfig | None = None) -> PWMController:
    return PWMController(
        config,
        batch=1,
        n_actuators=hand.n_actuators,
        limits_rad=hand.actuated_limits_rad,
        actuator_names=hand.actuator_names,
    )


# ---------------------------------------------------------------------------- the adapter
def test_adapter_is_the_pwm_controller_on_a_reference_stream() -> None:
    """No deadband, no interval: every changed reference is a move, exactly as
    PWMController."""
    hand = SMAHand()
    adapter = PWMDutyController(hand, adapter=PWMAdapterConfig(min_interval_s=0.0))
    direct = _pwm(hand)
    rng = np.random.default_rng(3)
    last = np.zeros(hand.n_actuators)
    for k in range(80):
        ref = np.where(rng.random(hand.n_actuators) < 0.3, rng.uniform(0, 1.6, 8), last)
        if k % 40 == 0:
            ref[:4] = 0.0  # back to rest: the wires switch off
        meas = np.clip(last + rng.normal(0, 0.02, 8), 0.0, 1.7)
        got = adapter.duty(ref, meas, ambient_c=20.0, dt_s=0.02)
        if np.any(ref != last):
            direct.set_reference(ref[None, :], meas[None, :])
        want = direct.step(meas[None, :])[0]
        np.testing.assert_array_equal(got, want)
        last = ref
    assert adapter.moves == int(direct.moves.sum()) > 25
    assert adapter.name == "sma-pwm (generalised, prior)"
    with pytest.raises(UserError, match=r"every 0\.02 s"):
        adapter.duty(last, last, ambient_c=20.0, dt_s=0.01)


def test_adapter_deadband_steady_and_rest() -> None:
    hand = SMAHand()
    config = PWMAdapterConfig(min_change_deg=2.0, steady_s=0.1, min_interval_s=0.0)
    adapter = PWMDutyController(hand, adapter=config)
    zeros = np.zeros(8)

    def tick(deg: float) -> float:
        ref = zeros.copy()
        ref[0] = deg * DEG
        adapter.duty(ref, zeros, ambient_c=20.0, dt_s=0.02)
        return float(np.degrees(adapter.pwm.reference_rad[0, 0]))

    assert tick(30.0) == pytest.approx(30.0)  # a 30 deg change: a move at once
    assert tick(31.0) == pytest.approx(30.0)  # 1 deg < 2: waits
    # unchanged for 0.1 s (5 more ticks at 50 Hz): passed on at the 5th
    assert [round(tick(31.0), 6) for _ in range(5)] == [30.0] * 4 + [31.0]
    assert tick(33.5) == pytest.approx(33.5)
    assert tick(0.0) == 0.0  # the rest reference is passed at once: wire off
    assert adapter.pwm.moves[0, 0] == 3


def test_adapter_spaces_moves_by_min_interval() -> None:
    """The default: at most one move per joint every 0.1 s (5 ticks at 50 Hz); the latest
    reference is the one passed on; the rest is passed at once."""
    assert PWMAdapterConfig().min_interval_s == 0.1
    hand = SMAHand()
    adapter = PWMDutyController(hand)
    zeros = np.zeros(8)
    passed = []
    for k in range(12):  # a reference that changes every tick: 10, 11, ... deg
        ref = zeros.copy()
        ref[1] = math.radians(10.0 + k)
        adapter.duty(ref, zeros, ambient_c=20.0, dt_s=0.02)
        passed.append(round(float(np.degrees(adapter.pwm.reference_rad[0, 1])), 6))
    assert passed == [10.0] * 5 + [15.0] * 5 + [20.0] * 2
    assert adapter.pwm.moves[0, 1] == 3
    adapter.duty(zeros, zeros, ambient_c=20.0, dt_s=0.02)  # rest, one tick after a move
    assert adapter.pwm.reference_rad[0, 1] == 0.0


def test_prior_pwm_tracks_the_glove_wave_better_than_pi() -> None:
    """The scripted operator session (a 0.2 Hz closing/opening wave, 50 Hz samples), run
    offline: the PWM controller from its prior tracks it better than the PI baseline."""
    torch.set_num_threads(1)
    rec = demo_recording(4.0, 50.0)

    def rmse(kind: str) -> float:
        slave = SlaveHand(SlaveConfig(controller=kind))
        driven = [j for j in slave.pulled if j in rec.joints]
        errors, i = [], 0
        while slave.time_s < rec.t_s[-1] + 0.5:
            while i < len(rec.t_s) and rec.t_s[i] <= slave.time_s + 1e-9:
                slave.set_reference(rec.sample(i).angles_rad)
                i += 1
            slave.advance_steps(20)
            errors.append(slave.reference_rad[driven] - slave.measured_rad()[driven])
        return float(np.degrees(np.sqrt(np.mean(np.square(errors)))))

    pwm, pi = rmse("pwm"), rmse("pi")
    assert pwm < 0.8 * pi, (pwm, pi)
    assert pwm < 12.0


# ---------------------------------------------------------------------------- networks
def _checkpoint(path: Path, config: PWMConfig, **meta_extra: object) -> PWMController:
    hand = SMAHand()
    ctl = _pwm(hand, config)
    with torch.no_grad():
        for k, p in enumerate(ctl.timing_network.parameters()):
            p.add_(0.001 * (k + 1))  # not the prior any more
    meta = {"config": {**to_jsonable(config), **meta_extra}}
    save_checkpoint(path, ctl.state_dict(), meta, kind=SMA_CHECKPOINT_KIND)
    return ctl


def test_controller_state_from_an_sma_checkpoint(tmp_path: Path) -> None:
    config = PWMConfig(angle_knots=6, seed=4)  # not the default shape: read from the file
    saved = _checkpoint(tmp_path / "train.safetensors", config)
    hand = SMAHand()
    ctl = make_controller(hand, "pwm", state_path=str(tmp_path / "train.safetensors"))
    assert isinstance(ctl, PWMDutyController)
    assert ctl.pwm.config == dataclasses.replace(config, control_period_s=0.02)
    assert ctl.name == "sma-pwm (generalised, state train.safetensors)"
    want, got = saved.state_dict(), ctl.pwm.state_dict()
    assert want.keys() == got.keys()
    for key in want:
        assert torch.equal(want[key], got[key]), key
    prior = PWMDutyController(hand, config=config)
    assert not torch.equal(prior.pwm.state_dict()["timing.layers.0.consequents"],
                           got["timing.layers.0.consequents"])  # fmt: skip
    # a 25 Hz slave: the stored controller at the slave's period
    slow = PWMDutyController(hand, control_hz=25.0, state_path=tmp_path / "train.safetensors")
    assert slow.pwm.config.control_period_s == pytest.approx(0.04)
    # camera feedback: the stored controller with the noisy-sensor settings on top
    seen = make_controller(hand, state_path=str(tmp_path / "train.safetensors"), noisy_sensor=True)
    assert isinstance(seen, PWMDutyController)
    assert seen.pwm.config == dataclasses.replace(
        config,
        control_period_s=0.02,
        reading_median_ticks=3,
        onset_deg=1.0,
        drift_deg=1.0,
        sensor_delay_s=0.02,  # one tick: the picture is used one tick late
    )


def test_controller_choices_and_bad_states(tmp_path: Path) -> None:
    hand = SMAHand()
    assert isinstance(make_controller(hand, "pi"), PIDutyController)
    assert make_controller(hand).name.startswith("sma-pwm")
    with pytest.raises(UserError, match=r"--controller 'pid' is not allowed; choose one of"):
        make_controller(hand, "pid")
    with pytest.raises(UserError, match="--controller 'x'"):
        SlaveConfig(controller="x")
    with pytest.raises(UserError, match="--feedback 'eyes'"):
        SlaveConfig(feedback="eyes")
    with pytest.raises(UserError, match="only used with --controller pwm"):
        SlaveConfig(controller="pi", controller_state="x.safetensors")
    with pytest.raises(UserError, match="does not exist"):
        make_controller(hand, state_path=str(tmp_path / "missing.safetensors"))
    save_checkpoint(tmp_path / "other.safetensors", {"w": torch.zeros(2)}, {}, kind="grasp-data")
    with pytest.raises(UserError, match="expected 'sma-pwm-controller'"):
        make_controller(hand, state_path=str(tmp_path / "other.safetensors"))
    _checkpoint(tmp_path / "odd.safetensors", PWMConfig(), flux_capacitor=1)
    with pytest.raises(UserError, match=r"unknown PWMConfig field.*flux_capacitor"):
        make_controller(hand, state_path=str(tmp_path / "odd.safetensors"))


# ---------------------------------------------------------------------------- feedback
def test_truth_feedback_in_the_state() -> None:
    slave = SlaveHand(SlaveConfig(controller="pi"))
    assert isinstance(slave.feedback, TruthFeedback)
    slave.set_reference({JOINT_NAMES.index("index.mcp"): 1.0})
    slave.advance_steps(1500)
    now = slave.hand.actuated_angles_rad[0]
    slave.advance_steps(1)  # a control tick: it measures the angles of now
    state = slave.snapshot()
    assert state["feedback"] == "truth" and state["feedback_missing"] == 0
    assert state["feedback_rad"] == pytest.approx(now, abs=1e-6)
    a = list(slave.hand.actuator_names).index("index.mcp")
    assert state["feedback_rad"][a] > 0.3  # the index knuckle moved
    assert slave.describe()["feedback"] == "truth"


def _pose(hand: SMAHand, mcp_deg: float, pip_deg: float, dip_deg: float) -> None:
    """Put every long finger of ``hand`` at (mcp, pip, dip) (test setup of the state)."""
    n = hand.n_actuators
    for a, j in enumerate(hand.pulled_joint_index):
        hand.angle_rad[0, a] = math.radians(mcp_deg if JOINT_NAMES[j].endswith("mcp") else dip_deg)
    hand.angle_rad[0, n:] = math.radians(pip_deg)


def test_camera_feedback_late_held_and_pinned() -> None:
    """Through the camera (its own process; one test, one start-up): each picture is used
    one control tick after it was taken, a missing marker's angle is held, and the
    undriven joints stay in the camera scene's pose."""
    slave = SlaveHand(SlaveConfig(controller="pi", feedback="camera", camera_wait=True))
    try:
        fb = slave.feedback
        if not isinstance(fb, CameraFeedback):
            pytest.skip(fb.status)
        hand = slave.hand
        is_mcp = np.array([JOINT_NAMES[j].endswith("mcp") for j in hand.pulled_joint_index])
        rest = fb.measure(hand)  # the picture taken at opening: the rest pose
        np.testing.assert_allclose(rest, 0.0, atol=2.5 * DEG)
        _pose(hand, 20.0, 10.0, 10.0)
        np.testing.assert_allclose(fb.measure(hand), 0.0, atol=2.5 * DEG)  # still rest
        _pose(hand, 45.0, 20.0, 30.0)  # fingers half closed: the markers hide each other
        before = fb.missing
        seen20 = fb.measure(hand)  # the (20, 10, 10) picture
        want = np.where(is_mcp, 20.0, 10.0) * DEG
        held = np.abs(seen20 - want) > 2.5 * DEG
        assert held.sum() == fb.missing - before <= 2  # a missing one is the rest angle
        np.testing.assert_allclose(seen20[held], rest[held])
        before = fb.missing
        blind = fb.measure(hand)  # the half-closed picture: the seed's view loses them all
        lost = fb.missing - before
        held = blind == seen20  # a lost one keeps the previous reading, bit for bit ...
        assert 1 <= lost <= 8 and int(held.sum()) == lost
        half = np.where(is_mcp, 45.0, 30.0) * DEG  # ... and what the side view reads is right
        np.testing.assert_allclose(blind[~held], half[~held], atol=2.5 * DEG)
        assert fb.frames == 4
        # the slave: references of undriven joints are kept and shown, not applied
        _pose(hand, 0.0, 0.0, 0.0)
        abd = JOINT_NAMES.index("index.abd")
        scene = float(slave.measured_rad()[abd])
        slave.set_reference({abd: scene + 0.2, JOINT_NAMES.index("index.mcp"): 0.8})
        assert slave.reference_rad[abd] == pytest.approx(scene + 0.2)
        slave.advance_steps(200)  # 10 camera frames at 50 Hz
        assert slave.measured_rad()[abd] == scene
        state = slave.snapshot()
        assert state["feedback"] == "camera" and state["feedback_frames"] == 14
        assert slave.describe()["feedback"] == "camera" and state["feedback_late"] == 0
    finally:
        slave.close()


def test_camera_feedback_falls_back_to_the_truth_without_gl(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """No usable GL in the camera's process (an unknown MUJOCO_GL backend there): the slave
    runs on the true angles and says why."""
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")  # read by the spawned process only
    slave = SlaveHand(SlaveConfig(controller="pi", feedback="camera"))
    try:
        assert isinstance(slave.feedback, TruthFeedback)
        status = slave.describe()["feedback"]
        # the child fails opening mujoco and says why (had it died importing it, before it
        # could answer, its traceback would be on stderr)
        assert status in (
            "truth (camera unavailable: RuntimeError: invalid value for environment variable "
            "MUJOCO_GL: no-such-backend)",
            "truth (camera unavailable: the camera process stopped (exit code 1; its error "
            "is on stderr))",
        )
        assert slave.snapshot()["feedback"] == "truth"
        assert slave.feedback.pinned_pose_rad is None  # nothing pinned: no camera scene
    finally:
        slave.close()
