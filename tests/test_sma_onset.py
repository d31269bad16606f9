"""The onset scheme of the PWM controller (issue 17 parts 1-2, 4): exact duties of its three
stages with hand-set networks, the onset lag derived from the observer and the sensor's
delay, Eq. 10 on the rest of a move, and the ablation switches."""

import copy
import dataclasses
import math

import numpy as np
import pytest
import torch

from neuromanip.control.pwm import (
    COLD,
    DEG,
    HEAT_DOWN,
    HEAT_UP,
    N_KINDS,
    UD,
    PWMConfig,
    PWMController,
)
from neuromanip.control.pwm.config import onset_delay_s
from neuromanip.control.pwm.observer import derived_onset_lag, observer_args
from neuromanip.errors import UserError
from neuromanip.nets.generalised import GeneralisedNetwork, eq10_update
from neuromanip.sim.sma.hand import SMAHand

R, TAU, SPAN = 0.2, 1.74, 105.0 * DEG


def _controller(**overrides: object) -> PWMController:
    hand = SMAHand(batch=1)
    return PWMController(
        PWMConfig(**overrides),  # type: ignore[arg-type]
        batch=1,
        limits_rad=hand.actuated_limits_rad,
        actuator_names=hand.actuator_names,
    )


def _constant_networks(ctrl: PWMController, rest_s: float, heat: float, cool: float) -> None:
    """Timing network ≡ ``rest_s`` for every kind; edges ≡ heat / cool at every angle."""
    with torch.no_grad():
        t = ctrl.timing_network.layer(0).consequents  # type: ignore[operator]
        t.zero_()
        t[0] = rest_s
        e = ctrl.edge_network.layer(0).consequents  # type: ignore[operator]
        e.zero_()
        for a in range(ctrl.n_actuators):
            e[0, a * 4 : a * 4 + 2] = heat
            e[0, a * 4 + 2 : a * 4 + 4] = cool


def _xi(angle_rad: float) -> float:
    return 1.0 - min(max(angle_rad / SPAN, 0.0), 1.0)


def test_onset_scheme_duties_are_exact_in_all_three_stages() -> None:
    # from rest (cold wire, 0 deg) to 50 deg, edges 0.4 / 0.2, the rest of the move 0.05 s
    ctrl = _controller(move_duty=0.9, time_constant_s=TAU, approach_margin=0.08)
    _constant_networks(ctrl, 0.05, heat=0.4, cool=0.2)
    ctrl.use_networks(learning=False)
    zero = np.zeros((1, 8))
    ctrl.set_reference(np.full((1, 8), 50 * DEG), zero)
    assert np.all(ctrl.kind == COLD) and np.all(ctrl.stage == 1)
    # stage 1 at the move duty until z >= 0.4 - 0.08; stage 2 heads for 0.4 + 0.15
    alpha = 1.0 - math.exp(-0.02 / TAU)
    approach = (0.4 + 0.15) * (1.0 - R * 1.0)
    z, expected = 0.0, []
    for _ in range(40):
        d = 0.9 if z < 0.32 else approach
        expected.append(d)
        z = z + alpha * (d / (1.0 - R) - z)
    duties = [ctrl.step(zero)[0, 0] for _ in range(40)]
    np.testing.assert_allclose(duties, expected, rtol=1e-12)
    assert expected.count(0.9) == 30 and np.all(ctrl.stage == 2)
    np.testing.assert_allclose(ctrl.z, z, rtol=1e-12)
    # the joint moves 1 deg: the onset; the edge = z - the derived lag (the heat of 1 deg
    # of transformation plus the approach's heating over the joint's 10 ms lag)
    one = np.full((1, 8), 1.0 * DEG)
    lag = 1.0 * DEG * (0.061 + 0.177) / SPAN + (approach / (1 - R * _xi(DEG)) - z) / TAU * 0.01
    edge = z - lag
    rest_duty = (edge + 0.15) * (1.0 - R * _xi(DEG))
    hold = 0.3 * (1.0 - R * _xi(50 * DEG))
    duties = [ctrl.step(one)[0, 0] for _ in range(4)]
    np.testing.assert_allclose(ctrl.onset_drive, lag, rtol=1e-12)
    np.testing.assert_allclose(ctrl.onset_angle_rad, DEG, rtol=1e-12)
    assert np.all(ctrl.stage == 3)
    # the rest: 0.05 s = 2.5 periods at the rest duty, then the hold duty
    np.testing.assert_allclose(duties[:2], rest_duty, rtol=1e-12)
    np.testing.assert_allclose(duties[2], 0.5 * rest_duty + 0.5 * hold, rtol=1e-12)
    np.testing.assert_allclose(duties[3], hold, rtol=1e-12)
    assert ctrl.network_evaluations == 8  # once per wire, at the onset


def test_a_down_move_cools_off_then_approaches_from_above() -> None:
    ctrl = _controller(approach_margin=0.08)
    _constant_networks(ctrl, 0.05, heat=0.4, cool=0.2)
    ctrl.use_networks(learning=False)
    at = np.full((1, 8), 50 * DEG)
    ctrl.z[:] = 0.3
    ctrl.arrival[:] = 1
    ctrl.set_reference(np.full((1, 8), 30 * DEG), at)
    np.testing.assert_allclose(ctrl.approach_z, 0.2 + 0.08)
    np.testing.assert_allclose(ctrl.approach_duty, (0.2 - 0.15) * (1 - R * _xi(50 * DEG)))
    assert float(ctrl.step(at).max()) == 0.0  # off while z > 0.28
    for _ in range(20):
        duty = ctrl.step(at)
    np.testing.assert_allclose(duty, ctrl.approach_duty, rtol=1e-12)


def test_the_onset_lag_is_derived_from_the_delays_and_the_observer() -> None:
    cfg = PWMConfig(sensor_delay_s=0.04, reading_median_ticks=3, joint_lag_s=0.01)
    assert onset_delay_s(cfg) == pytest.approx(0.01 + 0.04 + 0.02, abs=1e-15)
    z, duty, angle = np.array([0.35]), np.array([0.44]), np.array([20 * DEG])
    rate = (0.44 / (1 - R * _xi(20 * DEG)) - 0.35) / cfg.time_constant_s
    travel = 1.5 * DEG
    expected = travel * (0.061 + 0.177) / SPAN + rate * 0.07
    got = derived_onset_lag(cfg, z, duty, angle, travel)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    # a later sensor sees the onset later: the lag grows by the rate times the extra delay
    later = derived_onset_lag(dataclasses.replace(cfg, sensor_delay_s=0.08), z, duty, angle, travel)
    np.testing.assert_allclose(later - got, rate * 0.04, rtol=1e-9)
    # a number in onset_lag overrides the derivation
    fixed = dataclasses.replace(cfg, onset_lag=0.03)
    np.testing.assert_array_equal(derived_onset_lag(fixed, z, duty, angle, travel), 0.03)


def test_the_rest_of_a_move_trains_the_timing_network_by_eq10() -> None:
    ctrl = _controller(settle_s=0.04)
    _constant_networks(ctrl, 0.05, heat=0.4, cool=0.2)
    before = copy.deepcopy(ctrl.timing_network)
    start = np.full((1, 8), 30 * DEG)
    ctrl.arrival[:] = -1  # arrived from above, wire warm: an "up after down" move
    ctrl.z[:] = 0.33
    ctrl.set_reference(np.full((1, 8), 40 * DEG), start)
    ctrl.step(start)
    assert np.all(ctrl.kind == UD) and np.all(ctrl.stage == 2)
    onset = np.full((1, 8), 31 * DEG)
    ctrl.step(onset)
    u = ctrl.onset_drive.copy()
    achieved = np.full((1, 8), 37 * DEG)
    for _ in range(6):
        ctrl.step(achieved)
    assert ctrl.learned.all()
    np.testing.assert_allclose(ctrl.pulse_s - ctrl.onset_pulse_s, 0.05, atol=1e-15)
    # the same step by hand: (onset angle, achieved, u) -> the rest used, one Eq. 10 update
    x = torch.as_tensor(np.stack([onset[0], achieved[0], u[0]], axis=1))
    with torch.no_grad():
        target = before(x)
    cols = np.arange(8) * N_KINDS + UD
    target[np.arange(8), cols] = torch.as_tensor((ctrl.pulse_s - ctrl.onset_pulse_s)[0])
    eq10_update(before, x, target, PWMConfig().learning_rate)
    for p, q in zip(before.parameters(), ctrl.timing_network.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=1e-14)


def test_ablation_switches() -> None:
    # physical prior off: the timing consequents start at zero, in both schemes
    for scheme in ("onset", "timed"):
        ctrl = _controller(physical_prior=False, move_scheme=scheme)
        assert float(ctrl.timing_network.layer(0).consequents.detach().abs().max()) == 0.0  # type: ignore[operator]
    assert float(_controller().timing_network.layer(0).consequents.detach().abs().max()) > 0.1  # type: ignore[operator]
    # observer off: z is the steady state of the duty applied (alpha 1, no latent heat)
    cfg = PWMConfig(observer=False)
    assert observer_args(cfg) == (1.0, cfg.resistance_drop, 0.0, SPAN)
    ctrl = _controller(observer=False)
    ctrl.set_reference(np.full((1, 8), 50 * DEG), np.zeros((1, 8)))
    duty = ctrl.step(np.zeros((1, 8)))
    np.testing.assert_allclose(ctrl.z, duty / (1 - R), rtol=1e-12)
    # edges frozen: an onset teaches the edge network nothing
    for learn, changes in ((True, True), (False, False)):
        ctrl = _controller(learn_edges=learn)
        edges = ctrl.edges(0.0).copy()
        ctrl.z[:] = 0.5
        ctrl.arrival[:] = -1
        ctrl.set_reference(np.full((1, 8), 20 * DEG), np.zeros((1, 8)))
        ctrl.step(np.full((1, 8), 2 * DEG))
        assert ctrl.onset_seen.all()
        moved = not np.allclose(ctrl.edges(0.0)[..., HEAT_DOWN], edges[..., HEAT_DOWN])
        assert moved == changes
        np.testing.assert_allclose(ctrl.edges(0.0)[..., HEAT_UP] != edges[..., HEAT_UP], changes)


def test_the_multilayer_timing_network_is_the_seeds_and_learns_by_eq9_10() -> None:
    ctrl = _controller(timing_hidden=3)
    net = ctrl.timing_network
    assert isinstance(net, GeneralisedNetwork) and net.sizes == (3, 3, 8 * N_KINDS)
    assert ctrl._rate() == PWMConfig().multilayer_learning_rate
    # fitted to the one-layer prior: the rest of a 10 deg move at the approach drive
    one_layer = _controller().timing_network
    x = torch.tensor([[20 * DEG, 30 * DEG, 0.0], [50 * DEG, 60 * DEG, 0.01]], dtype=torch.float64)
    with torch.no_grad():
        np.testing.assert_allclose(net(x).numpy(), one_layer(x).numpy(), atol=0.05)
    with pytest.raises(UserError, match=r"timing_hidden=3 needs network='generalised'"):
        PWMConfig(timing_hidden=3, network="mlp")
