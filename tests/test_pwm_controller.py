"""Two-duty PWM controller (seed 002, section 5): the thermal observer against the wire,
the PWM law with hand-set networks (exact duties), Eq. 10 retuning, learning a short
staircase, determinism and round trips, reduced networks, the baselines and bad input."""

import copy
import math

import numpy as np
import pytest
import torch

from neuromanip.config import with_overrides
from neuromanip.control.baselines import PIDConfig, PIDController, mlp_controller
from neuromanip.control.pwm import (
    COOL_DOWN,
    COOL_UP,
    DEG,
    HEAT_DOWN,
    HEAT_UP,
    N_KINDS,
    UD,
    PWMConfig,
    PWMController,
    Segment,
    observer_constants,
    observer_update,
    parameter_count,
    run_control,
    staircase,
)
from neuromanip.control.svd_reduction import reduce_network
from neuromanip.errors import UserError
from neuromanip.nets.generalised import eq10_update
from neuromanip.sim.sma.hand import SMAHand
from neuromanip.sim.sma.wire import WireConfig


def _controller(batch: int = 1, **overrides: object) -> PWMController:
    hand = SMAHand(batch=batch)
    return PWMController(
        PWMConfig(**overrides),  # type: ignore[arg-type]
        batch=batch,
        limits_rad=hand.actuated_limits_rad,
        actuator_names=hand.actuator_names,
    )


def _set_constant_networks(
    ctrl: PWMController, pulse_s: float, heat: float = 0.4, cool: float = 0.2
) -> None:
    """Timing network ≡ ``pulse_s`` for every kind; edges ≡ heat / cool everywhere."""
    with torch.no_grad():
        t = ctrl.timing_network.layer(0).consequents  # type: ignore[operator]
        t.zero_()
        t[0] = pulse_s
        e = ctrl.edge_network.layer(0).consequents  # type: ignore[operator]
        e.zero_()
        for a in range(ctrl.n_actuators):
            e[0, a * 4 + HEAT_UP] = e[0, a * 4 + HEAT_DOWN] = heat
            e[0, a * 4 + COOL_UP] = e[0, a * 4 + COOL_DOWN] = cool


def test_observer_constants_come_from_the_datasheet() -> None:
    const = observer_constants(WireConfig())
    cfg = PWMConfig()
    assert const["resistance_drop"] == pytest.approx(cfg.resistance_drop, rel=1e-12)
    assert const["time_constant_s"] == pytest.approx(cfg.time_constant_s, rel=0.01)
    assert const["latent_duty"] == pytest.approx(cfg.latent_duty, rel=0.01)
    # 164 K of steady temperature rise per unit duty of the hot wire
    assert const["rise_per_duty_k"] == pytest.approx(163.65, rel=1e-3)


def test_thermal_observer_tracks_the_wire() -> None:
    # heat at full duty, hold, a short pulse, cool, hold: the observer only sees the duty
    # and the angle, yet follows the simulated wire (latent heat and resistance included)
    cfg = PWMConfig()
    hand = SMAHand(batch=1)
    rise = observer_constants(WireConfig())["rise_per_duty_k"]
    z, prev = np.zeros((1, 8)), np.zeros((1, 8))
    worst, worst_holding = 0.0, 0.0
    for duty, seconds in ((1.0, 0.6), (0.3, 3.0), (1.0, 0.25), (0.3, 3.0), (0.0, 1.5), (0.3, 3.0)):
        for k in range(round(seconds / cfg.control_period_s)):
            angles = hand.advance(duty, 20.0, 20)
            z = observer_update(cfg, z, np.full((1, 8), duty), prev, angles)
            prev = angles
            err = float(np.abs(20.0 + rise * z - hand.wires.temperature_c).max())
            worst = max(worst, err)
            if duty == 0.3 and k * cfg.control_period_s >= 0.3:
                worst_holding = max(worst_holding, err)
    assert float(np.degrees(hand.actuated_angles_rad).max()) > 5.0  # the joints did move
    # while a joint moves, its lag behind the wire delays the latent-heat term (~3 K);
    # once it is held, the observer is within a kelvin
    assert worst < 3.5, worst  # measured 3.0
    assert worst_holding < 1.0, worst_holding


def test_pwm_law_with_hand_set_networks_is_exact() -> None:
    # pulse 0.05 s = 2.5 periods: two periods at the move duty, one mixing half and half,
    # then the hold duty, which puts z in the middle of the window [0.2, 0.4]. The network
    # gives pulse x net drive; from 0 deg (xi 1) the drive is 0.9/(1 - 0.2) - 0.4 = 0.725.
    ctrl = _controller(move_duty=0.9, move_scheme="timed")
    _set_constant_networks(ctrl, 0.05 * 0.725)
    angles = np.zeros((1, 8))
    ctrl.set_reference(np.full((1, 8), 50 * DEG), angles)
    xi = 1.0 - 50.0 / 105.0
    hold = 0.3 * (1.0 - 0.2 * xi)
    duties = [ctrl.step(angles) for _ in range(4)]
    np.testing.assert_allclose(duties[0], 0.9, rtol=0, atol=1e-15)
    np.testing.assert_allclose(duties[1], 0.9, rtol=0, atol=1e-15)
    np.testing.assert_allclose(duties[2], 0.5 * 0.9 + 0.5 * hold, rtol=1e-12)
    np.testing.assert_allclose(duties[3], hold, rtol=1e-12)
    np.testing.assert_allclose(ctrl.hold_duty_for(50 * DEG), hold, rtol=1e-12)
    np.testing.assert_allclose(ctrl.edges(50 * DEG)[..., HEAT_UP], 0.4, rtol=1e-12)
    assert ctrl.moves.tolist() == [[1] * 8]
    np.testing.assert_allclose(ctrl.start_rate, 0.725, rtol=1e-12)
    # a move down switches the wire off for its pulse, a reference at 0 rests it
    ctrl.set_reference(np.full((1, 8), 20 * DEG), np.full((1, 8), 50 * DEG))
    np.testing.assert_array_equal(ctrl.step(np.full((1, 8), 50 * DEG)), 0.0)
    ctrl.set_reference(np.zeros((1, 8)), np.full((1, 8), 20 * DEG))
    assert float(np.max(ctrl.step(np.full((1, 8), 20 * DEG)))) == 0.0


def test_a_settled_move_trains_the_timing_network_by_eq10() -> None:
    ctrl = _controller(settle_s=0.04, move_scheme="timed")
    before = copy.deepcopy(ctrl.timing_network)
    angles = np.full((1, 8), 30 * DEG)
    ctrl.arrival[:] = -1  # arrived from above, wire warm: an "up after down" move
    ctrl.z[:] = 0.3
    ctrl.set_reference(np.full((1, 8), 40 * DEG), angles)
    pulse = ctrl.remaining_s.copy()
    drive = ctrl.start_drive.copy()
    assert np.all(ctrl.kind == UD) and np.all(pulse > 0)
    achieved = np.full((1, 8), 37 * DEG)
    for _ in range(round(pulse.max() / 0.02) + 4):
        ctrl.step(achieved)
    assert ctrl.learned.all()
    # the same step by hand: one Eq. 10 update towards the pulse used, averaged per output
    x = torch.as_tensor(np.stack([angles[0], achieved[0], drive[0]], axis=1))
    with torch.no_grad():
        target = before(x)
    cols = np.arange(8) * N_KINDS + UD
    target[np.arange(8), cols] = torch.as_tensor(pulse[0] * ctrl.start_rate[0])
    eq10_update(before, x, target, PWMConfig().learning_rate)
    for p, q in zip(before.parameters(), ctrl.timing_network.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=1e-14)


def test_learns_a_short_staircase() -> None:
    # from the prior, 1 hand: the errors of a 30/60 deg staircase shrink within six trials
    ctrl = _controller()
    hand = SMAHand(batch=1)
    protocol = staircase((30, 60), step_s=3.0, rest_s=6.0)
    errors = []
    for _ in range(6):
        ctrl.reset()
        hand.reset()
        trace = run_control(ctrl, hand, protocol, 20.0)
        errors.append(max(float(np.abs(s.error_deg).max()) for s in trace.segments[1:]))
    # measured 10.0, 5.1, 3.1, 2.0, 0.98, 0.66 deg (the timed scheme: 33.2 ... 0.82)
    assert errors[0] > 8.0
    assert errors[-1] < 1.0, errors
    assert errors == sorted(errors, reverse=True)
    assert ctrl.moves.sum() == 8 * 2  # no corrections by default: one move per step


def test_seeded_runs_are_identical_and_state_round_trips() -> None:
    protocol = [Segment(1.0, 40 * DEG), Segment(1.0, 20 * DEG)]
    runs = []
    for _ in range(2):
        ctrl, hand = _controller(batch=2), SMAHand(batch=2)
        trace = run_control(ctrl, hand, protocol, 22.0, record=True)
        runs.append((trace, ctrl))
    np.testing.assert_array_equal(runs[0][0].duty, runs[1][0].duty)
    np.testing.assert_array_equal(runs[0][0].angle_rad, runs[1][0].angle_rad)
    trained = runs[0][1]
    fresh = _controller(batch=2)
    fresh.load_state_dict(trained.state_dict())
    x = torch.rand(50, 3, dtype=torch.float64)
    with torch.no_grad():
        torch.testing.assert_close(fresh.timing_network(x), trained.timing_network(x))
    np.testing.assert_array_equal(fresh.edges(0.5), trained.edges(0.5))


def test_an_exactly_reduced_timing_network_drives_the_same_duties() -> None:
    # the prior is linear in both angles (span {1, θ}: 2 sets each) and a hinge in u for
    # up and for down moves (span {max(0, -u), max(0, u)} plus the constant: 3 sets), so a
    # reduction at a tiny threshold is exact
    protocol = staircase((20, 50), step_s=1.5, rest_s=2.0)
    frozen = _controller(move_scheme="timed")
    frozen.use_networks(learning=False)
    reduced = copy.deepcopy(frozen)
    net, report = reduce_network(frozen.timing_network, threshold=1e-9)  # type: ignore[arg-type]
    reduced.use_networks(timing=net)
    assert report.layers[0].antecedents_after == (2, 2, 3)
    assert report.complexity_after < report.complexity_before / 10
    a = run_control(frozen, SMAHand(), protocol, 20.0, record=True)
    b = run_control(reduced, SMAHand(), protocol, 20.0, record=True)
    # the networks agree to 1e-14 s; the wire's transformation thresholds amplify such
    # differences to ~2e-5 in the closed loop (measured), still far below anything visible
    np.testing.assert_allclose(a.duty, b.duty, rtol=0, atol=1e-4)
    np.testing.assert_allclose(a.angle_rad, b.angle_rad, rtol=0, atol=1e-4)


def test_mlp_baseline_has_a_similar_parameter_count_and_starts_from_the_prior() -> None:
    gen, mlp = _controller(), mlp_controller(PWMConfig())
    n_gen, n_mlp = parameter_count(gen.timing_network), parameter_count(mlp.timing_network)
    assert abs(n_mlp - n_gen) / n_gen < 0.05  # 1848 and 1856
    lo = torch.tensor(gen.timing_low, dtype=torch.float64)
    hi = torch.tensor(gen.timing_high, dtype=torch.float64)
    x = lo + (hi - lo) * torch.rand(
        500, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64
    )
    with torch.no_grad():
        gap = (mlp.timing_network(x) - gen.timing_network(x)).abs()
    assert float(gap.mean()) < 0.05  # seconds of pulse: the same prior knowledge


def test_pid_law_is_exact_and_does_not_wind_up() -> None:
    cfg = PIDConfig(
        feedforward_duty=0.3, kp_per_deg=0.01, ki_per_deg_s=0.002, kd_per_deg_per_s=0.001
    )
    pid = PIDController(cfg, batch=1, n_actuators=2)
    pid.set_reference(np.array([[40 * DEG, 10 * DEG]]), np.zeros((1, 2)))
    first = pid.step(np.array([[30 * DEG, 10 * DEG]]))
    # e = 10 deg, no integral yet, no rate on the first step: 0.3 + 0.1
    np.testing.assert_allclose(first, [[0.4, 0.3]], rtol=1e-12)
    second = pid.step(np.array([[31 * DEG, 10 * DEG]]))
    # e = 9 deg, ∫e = 10 deg x 0.02 s, rate 50 deg/s
    expected = 0.3 + 0.01 * 9 + 0.002 * 0.2 - 0.001 * 50
    np.testing.assert_allclose(second[0, 0], expected, rtol=1e-12)
    # saturated high with a positive error: the integral stops growing
    pid.set_reference(np.array([[90 * DEG, 10 * DEG]]), np.zeros((1, 2)))
    for _ in range(50):
        duty = pid.step(np.array([[0.0, 10 * DEG]]))
    assert duty[0, 0] == 1.0
    frozen = pid.integral_deg_s[0, 0]
    pid.step(np.array([[0.0, 10 * DEG]]))
    assert pid.integral_deg_s[0, 0] == frozen


def test_run_control_books_energy_and_settling() -> None:
    ctrl, hand = _controller(), SMAHand()
    trace = run_control(ctrl, hand, staircase((30,), step_s=2.0, rest_s=1.0), 20.0, record=True)
    rest, step = trace.segments
    assert float(rest.energy_j.sum()) == 0.0  # wires off at rest
    np.testing.assert_allclose(rest.energy_j + step.energy_j, hand.wires.energy_j.sum(axis=1))
    assert trace.time_s.shape == (150,) and trace.duty.shape == (150, 8)
    settled = np.isfinite(step.settling_s)
    np.testing.assert_array_equal(settled, np.abs(step.error_deg) <= 1.0)
    assert np.all(step.settling_s[settled] <= 2.0)


def test_duty_stays_in_range_and_bad_input_is_refused() -> None:
    ctrl = _controller()
    angles = np.zeros((1, 8))
    with pytest.raises(UserError, match="outside its joint limits"):
        ctrl.set_reference(101 * DEG, angles)
    with pytest.raises(UserError, match="outside its joint limits"):
        ctrl.set_reference(-1 * DEG, angles)
    with pytest.raises(UserError, match="NaN"):
        ctrl.set_reference(float("nan"), angles)
    with pytest.raises(UserError, match="NaN"):
        ctrl.step(np.full((1, 8), np.nan))
    with pytest.raises(UserError, match="move_duty"):
        PWMConfig(move_duty=1.5)
    with pytest.raises(UserError, match="network"):
        PWMConfig(network="lstm")  # type: ignore[arg-type]
    with pytest.raises(UserError, match="valid options"):
        with_overrides(PWMConfig(), hold_duty=0.3)
    with pytest.raises(UserError, match="ambient_c"):
        run_control(ctrl, SMAHand(), [Segment(0.1, 0.3)], float("nan"))
    with pytest.raises(UserError, match="step_s"):
        staircase(step_s=0.0)
    hand = SMAHand()
    trace = run_control(ctrl, hand, staircase((90, 10), step_s=2.0, rest_s=0.5), 35.0, record=True)
    assert float(trace.duty.min()) >= 0.0 and float(trace.duty.max()) <= 1.0
    assert math.isfinite(float(trace.angle_rad.sum()))


class _Recorder:
    """Wraps a controller and keeps every angle array it was given (step and reference)."""

    def __init__(self, inner: PWMController) -> None:
        self.inner, self.batch, self.n_actuators = inner, inner.batch, inner.n_actuators
        self.config, self.seen_step, self.seen_ref = inner.config, [], []  # type: ignore[var-annotated]

    @property
    def moves(self) -> np.ndarray:
        return self.inner.moves

    def set_reference(self, reference_rad: object, angles_rad: np.ndarray) -> None:
        self.seen_ref.append(np.array(angles_rad))
        self.inner.set_reference(reference_rad, angles_rad)  # type: ignore[arg-type]

    def step(self, angles_rad: np.ndarray) -> np.ndarray:
        self.seen_step.append(np.array(angles_rad))
        return self.inner.step(angles_rad)


def test_measure_hook_default_is_ground_truth_and_identity_changes_nothing() -> None:
    protocol = staircase((40, 20), step_s=1.0, rest_s=0.2)
    a = run_control(_controller(), SMAHand(), protocol, 20.0, record=True)
    calls: list[float] = []

    def identity(true_rad: np.ndarray, t_s: float) -> np.ndarray:
        calls.append(t_s)
        return true_rad

    b = run_control(_controller(), SMAHand(), protocol, 20.0, record=True, measure=identity)
    np.testing.assert_array_equal(a.angle_rad, b.angle_rad)
    np.testing.assert_array_equal(a.duty, b.duty)
    # the reading of tick k is taken at its start: the angle recorded at the end of tick k-1
    np.testing.assert_array_equal(b.measured_rad[1:], b.angle_rad[:-1])
    np.testing.assert_array_equal(a.measured_rad, b.measured_rad)
    # once per control tick (110) plus once per reference change (3 segments)
    assert len(calls) == 110 + 3
    assert calls[0] == 0.0 and calls[-1] == pytest.approx(2.18)
    assert float(b.missing_ticks.sum()) == 0.0


def test_measure_hook_nan_holds_the_last_valid_measurement() -> None:
    """A marker lost from t = 0.5 s to 0.9 s on actuator 2: the controller is given the last
    valid measurement (the one at 0.48 s), the other actuators are untouched."""
    offset = 0.5 * DEG  # a visible measurement error, so "held" differs from "true"

    def camera(true_rad: np.ndarray, t_s: float) -> np.ndarray:
        seen = true_rad + offset
        if 0.5 - 1e-9 <= t_s < 0.9 - 1e-9:
            seen[:, 2] = np.nan
        return seen

    rec = _Recorder(_controller())
    hand = SMAHand()
    trace = run_control(
        rec,
        hand,
        [Segment(2.0, 60 * DEG)],
        20.0,
        record=True,
        measure=camera,  # type: ignore[arg-type]
    )
    seen = np.array(rec.seen_step)[:, 0, :]  # (ticks, 8); tick k is read at t = 0.02 k
    true_before = np.concatenate([np.zeros((1, 8)), trace.angle_rad[:-1]])  # true at reading
    lost = np.arange(25, 45)  # t = 0.50 ... 0.88 s
    kept = np.setdiff1d(np.arange(100), lost)
    np.testing.assert_allclose(seen[kept], true_before[kept] + offset, atol=1e-15)
    np.testing.assert_array_equal(seen[lost, 2], np.full(20, seen[24, 2]))
    assert seen[24, 2] != true_before[30, 2]  # the joint moved meanwhile: a real hold
    np.testing.assert_allclose(seen[lost][:, [0, 1, 3]], true_before[lost][:, [0, 1, 3]] + offset)
    assert trace.missing_ticks[0, 2] == 20 and trace.missing_ticks.sum() == 20
    np.testing.assert_array_equal(trace.measured_rad, seen)
    # lost before any valid reading: the true start pose (rest, 0) is held
    rec2 = _Recorder(_controller())
    run_control(
        rec2,  # type: ignore[arg-type]
        SMAHand(),
        [Segment(0.1, 30 * DEG)],
        20.0,
        measure=lambda x, t: np.full_like(x, np.nan),
    )
    assert float(np.abs(np.array(rec2.seen_step)).max()) == 0.0


def test_measure_hook_bad_output_is_refused() -> None:
    with pytest.raises(UserError, match="measure returned shape"):
        run_control(
            _controller(), SMAHand(), [Segment(0.1, 0.3)], 20.0, measure=lambda x, t: x[:, :4]
        )
    with pytest.raises(UserError, match="infinite"):
        run_control(
            _controller(),
            SMAHand(),
            [Segment(0.1, 0.3)],
            20.0,
            measure=lambda x, t: np.full_like(x, np.inf),
        )


def test_observer_kernel_equals_the_numpy_formula_and_compiled_equals_python() -> None:
    from neuromanip.control import pwm_kernels
    from neuromanip.sim.jit import HAVE_NUMBA

    cfg = PWMConfig()
    rng = np.random.default_rng(3)
    z, duty = rng.uniform(0, 0.8, (16, 8)), rng.uniform(0, 1, (16, 8))
    prev, now = rng.uniform(-0.1, 2.0, (16, 8)), rng.uniform(-0.1, 2.0, (16, 8))
    span = cfg.transformation_span_deg * DEG
    xi_prev, xi_now = 1 - np.clip(prev / span, 0, 1), 1 - np.clip(now / span, 0, 1)
    alpha = 1 - math.exp(-cfg.control_period_s / cfg.time_constant_s)
    heating = duty / (1 - cfg.resistance_drop * xi_prev)
    expected = np.maximum(z + alpha * (heating - z) + cfg.latent_duty * (xi_now - xi_prev), 0)
    np.testing.assert_array_equal(observer_update(cfg, z, duty, prev, now), expected)
    if not HAVE_NUMBA:
        return
    ctrl = _controller(batch=16)
    ctrl.remaining_s = rng.choice([0.0, 0.013, 0.3], (16, 8))
    ctrl.since_end_s = rng.uniform(0.2, 1.5, (16, 8))
    ctrl.direction = rng.choice([-1, 1], (16, 8))
    ctrl.reference_rad = rng.choice([0.0, 0.5], (16, 8))
    ctrl.hold_duty = rng.uniform(0, 0.5, (16, 8))
    ctrl.learned = rng.uniform(0, 1, (16, 8)) < 0.5
    ctrl.onset_seen = rng.uniform(0, 1, (16, 8)) < 0.5
    ctrl.settled_angle_rad = now + rng.normal(0, 0.01, (16, 8))
    lower = ctrl.limits_rad[:, 0]
    masks = [np.zeros((2, 16, 8), dtype=bool) for _ in range(5)]
    args = (now, ctrl.reference_rad, lower, ctrl.remaining_s, ctrl.since_end_s, 0.4,
            ctrl.learned, ctrl.settled_angle_rad, 0.005, ctrl.onset_seen, prev, ctrl.direction,
            0.005)  # fmt: skip
    flags = [
        f(*args, *(m[i] for m in masks))
        for i, f in enumerate((pwm_kernels.tick_masks, pwm_kernels.tick_masks.py_func))  # type: ignore[attr-defined]
    ]
    assert flags[0] == flags[1] == 7  # every kind of event occurs in this draw
    for m in masks:
        np.testing.assert_array_equal(m[0], m[1])
    outs = []
    move = np.where(ctrl.direction > 0, 1.0, 0.0)
    stage = rng.choice([0, 1, 2], (16, 8))
    approach_z, approach_duty = rng.uniform(0, 0.8, (16, 8)), rng.uniform(0, 1, (16, 8))
    for f in (pwm_kernels.tick_duty, pwm_kernels.tick_duty.py_func):  # type: ignore[attr-defined]
        state = [a.copy() for a in (ctrl.remaining_s, ctrl.pulse_s, ctrl.since_end_s, z, prev)]
        gate = [move.copy(), stage.copy()]
        d = f(now, ctrl.reference_rad, lower, ctrl.direction, ctrl.hold_duty, *state,
              0.02, gate[0], gate[1], approach_z, approach_duty, alpha,
              cfg.resistance_drop, cfg.latent_duty, span)  # fmt: skip
        outs.append([d, *state, *gate])
    for a, b in zip(*outs, strict=True):
        np.testing.assert_array_equal(a, b)
    assert 0.0 < float(outs[0][0].max()) <= 1.0
    # stage 1 -> 2 where z reached approach_z in the move's direction, with its duty
    entered = (stage == 1) & (ctrl.direction * (z - approach_z) >= 0)
    assert entered.any() and ((stage == 1) & ~entered).any()
    np.testing.assert_array_equal(outs[0][-1], np.where(entered, 2, stage))
    np.testing.assert_array_equal(outs[0][-2], np.where(entered, approach_duty, move))


def test_pwm_and_pid_share_the_actuator_setup() -> None:
    from neuromanip.control.actuators import actuator_setup

    hand = SMAHand()
    pwm = _controller()
    pid = PIDController(
        batch=1, limits_rad=hand.actuated_limits_rad, actuator_names=hand.actuator_names
    )
    np.testing.assert_array_equal(pwm.limits_rad, pid.limits_rad)
    assert pwm.actuator_names == pid.actuator_names == hand.actuator_names
    default = actuator_setup(2, 3, None, None, default_upper_rad=1.5)
    assert default.shape == (2, 3) and default.names == ("actuator0", "actuator1", "actuator2")
    np.testing.assert_array_equal(default.limits_rad, [[0.0, 1.5]] * 3)
    for kwargs, match in (
        ({"batch": 0}, "batch"),
        ({"n_actuators": 0}, "n_actuators"),
        ({"limits_rad": np.zeros((7, 2))}, "limits_rad"),
        ({"actuator_names": ("a", "b")}, "actuator_names"),
    ):
        for cls in (PWMController, PIDController):
            with pytest.raises(UserError, match=match):
                cls(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("network", ["generalised", "mlp"])
def test_edge_global_share_shifts_every_angle_alike(network: str) -> None:
    """With edge_global_share = g, a measured change c at one angle moves that wire's
    edges at every other angle by g·c first (an ambient change shifts them all)."""
    cfg = PWMConfig(network=network, edge_global_share=0.5)  # type: ignore[arg-type]
    ctrl = PWMController(cfg, limits_rad=SMAHand().actuated_limits_rad, fit_prior=False)
    far = np.full((1, 8), 80 * DEG)
    before = ctrl.edges(far)
    ctrl._shift_edges(np.full(32, 0.01))
    np.testing.assert_allclose(ctrl.edges(far), before + 0.01, atol=1e-12)
    # one measured onset at 10 deg on actuator 3: +0.05 on its heating edge
    edges10 = ctrl.edges(np.full((1, 8), 10 * DEG))
    # only the shift: no Eq. 10 / SGD step after it
    ctrl.config = with_overrides(ctrl.config, edge_learning_rate=0.0, mlp_learning_rate=0.0)
    ctrl._learn_edges(
        np.array([0]), np.array([3]), np.array([10 * DEG]), np.array([HEAT_UP]),
        np.array([edges10[0, 3, HEAT_UP] + 0.05]),
    )  # fmt: skip
    after = ctrl.edges(far)
    np.testing.assert_allclose(after[0, 3], before[0, 3] + 0.01 + 0.025, atol=1e-12)
    np.testing.assert_allclose(np.delete(after[0], 3, 0), np.delete(before[0], 3, 0) + 0.01)


def test_reading_median_equals_feeding_the_hand_computed_medians() -> None:
    """k = 3: the controller acts on median(r[t-2], r[t-1], r[t]) (the mean of the two
    readings at the second tick, the reading itself at the first and after a reset)."""
    rng = np.random.default_rng(5)
    readings = np.radians(rng.uniform(0.0, 60.0, (40, 1, 8)))
    # a fixed onset lag: the derived one counts the median's delay (tests/test_sma_onset.py)
    filtered = _controller(reading_median_ticks=3, onset_lag=0.015)
    plain = _controller(onset_lag=0.015)
    for ctrl in (filtered, plain):
        ctrl.set_reference(np.full((1, 8), 30 * DEG), readings[0])
    for _ in range(2):
        for t in range(len(readings)):
            window = readings[max(0, t - 2) : t + 1]
            d3 = filtered.step(readings[t])
            d1 = plain.step(np.median(window, axis=0))
            np.testing.assert_array_equal(d3, d1)
        for ctrl in (filtered, plain):
            ctrl.reset()
            ctrl.set_reference(np.full((1, 8), 30 * DEG), readings[0])
    with pytest.raises(UserError, match="reading_median_ticks"):
        PWMConfig(reading_median_ticks=0)


def test_the_config_modules_import_no_heavy_library() -> None:
    """The CLI reads these configurations for --help: they load no torch/scipy/numba."""
    import subprocess
    import sys

    modules = (
        "neuromanip.control.pwm.config",
        "neuromanip.control.pid",
        "neuromanip.nets.config",
        "neuromanip.rl.config",
    )
    code = f"import sys\nfor m in {modules!r}: __import__(m)\nprint(' '.join(sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    heavy = {"torch", "scipy", "matplotlib", "numba", "mujoco"}
    assert not {m.split(".")[0] for m in out.stdout.split()} & heavy


def test_knob_ranges_keep_their_messages() -> None:
    """Ranges declared on the fields give the old one-line errors; --help lists them."""
    from neuromanip.config import doc_of
    from neuromanip.control.pid import PIDConfig as LightPIDConfig
    from neuromanip.control.pwm.config import PWMConfig as LightPWMConfig

    assert LightPWMConfig is PWMConfig and LightPIDConfig is PIDConfig
    with pytest.raises(
        UserError, match=r"PWMConfig: settle_s=11\.0 is outside the allowed range \[0\.0, 10\.0\]"
    ):
        PWMConfig(settle_s=11.0)
    with pytest.raises(
        UserError, match=r"cool_edge_init=0\.5 is outside the allowed range \[0\.0, 0\.42\]"
    ):
        PWMConfig(cool_edge_init=0.5)
    with pytest.raises(UserError, match="angle_knots=1 must be an integer of at least 2"):
        PWMConfig(angle_knots=1)
    with pytest.raises(UserError, match=r"PIDConfig: kd_per_deg_per_s=-1\.0 is outside"):
        PIDConfig(kd_per_deg_per_s=-1.0)
    assert "0.05..1" in doc_of(PWMConfig, "move_duty")
    assert "generalised, mlp" in doc_of(PWMConfig, "network")
