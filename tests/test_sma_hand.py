"""SMA hand: 20-DOF layout, rest equilibrium, flexion to the limits, monotone heating,
the middle knuckle dragged by the distal one, ambient dependence, batching and bad input."""

import math

import numpy as np
import pytest

from neuromanip.config import with_overrides
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import (
    DEFAULT_ACTUATORS,
    JOINT_NAMES,
    HandConfig,
    SMAHand,
    joint_index,
)

LIMIT = math.radians(100.0)


def _run(hand: SMAHand, duty: object, ambient: object, steps: int) -> np.ndarray:
    """Pulled angles after every step, shape (steps, batch, n_actuators)."""
    return np.array([hand.step(duty, ambient) for _ in range(steps)])  # type: ignore[arg-type]


def test_twenty_joints_eight_actuated() -> None:
    assert len(JOINT_NAMES) == len(set(JOINT_NAMES)) == 20
    hand = SMAHand()
    assert hand.n_actuators == 8 and hand.actuator_names == DEFAULT_ACTUATORS
    assert hand.joint_angles_rad.shape == (1, 20)
    # "index.mcp" pulls the index knuckle; "index.distal" the distal knuckle, dragging PIP
    a_mcp, a_distal = DEFAULT_ACTUATORS.index("index.mcp"), DEFAULT_ACTUATORS.index("index.distal")
    assert hand.pulled_joint_index[a_mcp] == joint_index("index.mcp") == 5
    assert hand.pulled_joint_index[a_distal] == joint_index("index.dip") == 7
    assert hand.follower_joint_index[a_distal] == joint_index("index.pip") == 6
    assert hand.follower_joint_index[a_mcp] == -1
    np.testing.assert_allclose(hand.actuated_limits_rad, [[0.0, LIMIT]] * 8)


def test_rest_pose_is_an_exact_equilibrium_at_any_ambient() -> None:
    hand = SMAHand(batch=3)
    ambient = np.array([15.0, 25.0, 35.0])
    hand.reset(ambient_c=ambient)
    _run(hand, 0.0, ambient, 1000)
    assert np.max(np.abs(hand.joint_angles_rad)) < 1e-12
    np.testing.assert_array_equal(hand.wires.temperature_c, np.repeat(ambient[:, None], 8, 1))
    # the cold wire carries the design bias stress
    np.testing.assert_allclose(hand.wire_stress_mpa, 70.0, rtol=1e-12)


def test_full_duty_flexes_every_actuator_to_its_limit() -> None:
    hand = SMAHand(batch=2)
    ambient = np.array([15.0, 35.0])
    hand.reset(ambient_c=ambient)
    angles = _run(hand, 1.0, ambient, 2500)
    np.testing.assert_array_equal(angles[-1], LIMIT)  # on the hard stop, exactly
    # the dragged middle knuckles settle at follow_ratio x 100 deg
    followers = hand.follower_angles_rad[:, 1::2]
    np.testing.assert_allclose(np.degrees(followers), 80.0, atol=0.01)
    assert np.all(np.isnan(hand.follower_angles_rad[:, 0::2]))
    # the tendon's compliance keeps the stalled wire near the datasheet's 172 MPa
    assert np.all(hand.wire_stress_mpa < 200.0)
    # full travel at the datasheet drive takes about as long as a datasheet contraction
    t_limit = np.argmax(angles[:, 0, 0] >= LIMIT) * hand.config.wire.dt_s
    assert 0.8 < t_limit < 2.0


def test_sustained_heating_raises_the_angle_monotonically() -> None:
    hand = SMAHand(batch=3)
    ambient = np.array([15.0, 25.0, 35.0])
    hand.reset(ambient_c=ambient)
    angles = _run(hand, 0.42, ambient, 5000)
    assert np.min(np.diff(angles, axis=0)) >= 0.0
    assert np.all(angles[-1] > math.radians(10.0))
    # warmer ambient, same duty: further flexed
    assert np.all(angles[-1, 2] > angles[-1, 0] + math.radians(5.0))


def test_hand_relaxes_to_the_rest_pose_after_heating() -> None:
    hand = SMAHand(batch=2)
    ambient = np.array([15.0, 35.0])
    hand.reset(ambient_c=ambient)
    _run(hand, 1.0, ambient, 2000)
    assert np.all(hand.actuated_angles_rad > math.radians(90.0))
    back = _run(hand, 0.0, ambient, 8000)
    assert np.max(np.diff(back, axis=0)) <= 1e-6  # the cooling hand only opens (no rebound)
    assert np.max(np.abs(hand.joint_angles_rad)) < 1e-9
    np.testing.assert_array_equal(hand.wires.martensite_fraction, 1.0)


def test_middle_knuckle_follows_the_distal_knuckle() -> None:
    hand = SMAHand(batch=1)
    a = DEFAULT_ACTUATORS.index("middle.distal")
    distal, middle = [], []
    for _ in range(6000):
        hand.step(0.40, 20.0)
        distal.append(hand.actuated_angles_rad[0, a])
        middle.append(hand.follower_angles_rad[0, a])
    distal_a, middle_a = np.array(distal), np.array(middle)
    assert distal_a[-1] > math.radians(20.0)
    # dragged through the rubber: it lags behind, never leads, and rises with it
    assert np.all(middle_a <= distal_a + 1e-15)
    assert np.min(np.diff(middle_a)) >= 0.0
    first = np.argmax(distal_a > math.radians(1.0))
    assert middle_a[first] < distal_a[first]
    # near steady state it sits at follow_ratio times the distal angle (the distal joint
    # still creeps: the latent heat makes the last approach to steady state slow)
    assert middle_a[-1] / distal_a[-1] == pytest.approx(0.8, rel=0.01)


def test_wire_stress_balances_the_return_spring_damping_and_inertia() -> None:
    # Knuckle units, one semi-implicit Euler step with implicit damping, exactly:
    #   r F = τ_pre + k θ_old + I (ω_new − ω_old)/dt + b ω_new
    # and quasi-statically σ ≈ σ_rest + (σ_limit − σ_rest) θ/θ_max + b θ'/(A r).
    cfg = HandConfig()
    hand = SMAHand(cfg, batch=1)
    _run(hand, 0.40, 20.0, 5000)
    knuckles = [i for i, name in enumerate(DEFAULT_ACTUATORS) if name.endswith(".mcp")]
    theta_old = hand.actuated_angles_rad[0, knuckles]
    omega_old = hand.velocity_rad_s[0, knuckles]
    hand.step(0.40, 20.0)
    theta, omega = hand.actuated_angles_rad[0, knuckles], hand.velocity_rad_s[0, knuckles]
    assert np.all((theta > 0.2) & (theta < LIMIT)) and np.all(omega > 0.0)
    dt = cfg.wire.dt_s
    rhs = (
        cfg.preload_nm
        + cfg.mcp_stiffness_nm_per_rad * theta_old
        + cfg.inertia_mcp_kgm2 * (omega - omega_old) / dt
        + cfg.damping_mcp_nms_per_rad * omega
    )
    np.testing.assert_allclose(cfg.moment_arm_m * hand.tension_n[0, knuckles], rhs, rtol=1e-9)
    np.testing.assert_allclose(theta, theta_old + dt * omega, rtol=1e-12)
    # the design rule, plus the damping of the still creeping joint (inertia is ~0.1 MPa)
    lever_mpa = cfg.wire.area_m2 * cfg.moment_arm_m * 1e6
    quasi_static = 70.0 + 80.0 * theta / LIMIT + cfg.damping_mcp_nms_per_rad * omega / lever_mpa
    np.testing.assert_allclose(hand.wire_stress_mpa[0, knuckles], quasi_static, atol=0.2)


def test_batched_hands_equal_single_hands_exactly() -> None:
    rng = np.random.default_rng(0)
    duty = rng.uniform(0.3, 1.0, size=(3, 8))
    ambient = np.array([15.0, 22.0, 35.0])
    batch = SMAHand(batch=3)
    batch.reset(ambient_c=ambient)
    singles = []
    for b in range(3):
        single = SMAHand(batch=1, ambient_c=ambient[b])
        singles.append(single)
    for _ in range(1200):
        batch.step(duty, ambient)
        for b, single in enumerate(singles):
            single.step(duty[b : b + 1], ambient[b])
    for b, single in enumerate(singles):
        np.testing.assert_array_equal(batch.angle_rad[b], single.angle_rad[0])
        np.testing.assert_array_equal(batch.wires.temperature_c[b], single.wires.temperature_c[0])


def test_advance_and_state_round_trip() -> None:
    a, b = SMAHand(batch=2), SMAHand(batch=2)
    a.advance(0.9, 25.0, 700)
    for _ in range(700):
        b.step(0.9, 25.0)
    np.testing.assert_array_equal(a.angle_rad, b.angle_rad)
    c = SMAHand(batch=2)
    c.set_state(a.get_state())
    np.testing.assert_array_equal(a.advance(0.2, 30.0, 300), c.advance(0.2, 30.0, 300))
    for key, value in a.get_state().items():
        np.testing.assert_array_equal(value, c.get_state()[key], err_msg=key)


def test_passive_joints_hold_their_pose() -> None:
    hand = SMAHand(batch=1)
    pose = np.zeros(20)
    pose[joint_index("index.abd")] = math.radians(-10.0)
    pose[joint_index("thumb.mcp")] = math.radians(30.0)
    pose[joint_index("index.mcp")] = 1.0  # a dynamic joint: ignored
    hand.set_passive_pose(pose)
    hand.advance(1.0, 20.0, 500)
    angles = hand.joint_angles_rad[0]
    assert angles[joint_index("index.abd")] == math.radians(-10.0)
    assert angles[joint_index("thumb.mcp")] == math.radians(30.0)
    assert angles[joint_index("index.mcp")] == hand.actuated_angles_rad[0, 0]
    assert angles[joint_index("thumb.dip")] == 0.0


def test_actuators_are_configurable() -> None:
    cfg = HandConfig(actuators=("thumb.distal", "index.mcp"))
    hand = SMAHand(cfg)
    assert hand.n_actuators == 2
    assert hand.pulled_joint_index.tolist() == [joint_index("thumb.dip"), joint_index("index.mcp")]
    assert hand.follower_joint_index.tolist() == [joint_index("thumb.pip"), -1]
    hand.advance(np.array([1.0, 0.0]), 20.0, 2500)
    assert hand.actuated_angles_rad[0].tolist() == [LIMIT, 0.0]


def test_bad_input_is_refused_with_a_clear_error() -> None:
    hand = SMAHand(batch=2)
    with pytest.raises(UserError, match="duty"):
        hand.step(1.5, 20.0)
    with pytest.raises(UserError, match="duty"):
        hand.step(np.full((2, 8), float("nan")), 20.0)
    with pytest.raises(UserError, match="ambient_c"):
        hand.step(0.5, float("nan"))
    with pytest.raises(UserError, match="outside its joint limits"):
        hand.check_reference(math.radians(100.5))
    with pytest.raises(UserError, match="outside its joint limits"):
        hand.check_reference(-0.01)
    ref = hand.check_reference(math.radians(90.0))
    assert ref.shape == (2, 8)
    with pytest.raises(UserError, match="not allowed"):
        HandConfig(actuators=("index.pip",))
    with pytest.raises(UserError, match="twice"):
        HandConfig(actuators=("index.mcp", "index.mcp"))
    with pytest.raises(UserError, match="too stiff"):
        HandConfig(coupling_stiffness_nm_per_rad=0.1)
    with pytest.raises(UserError, match="valid options"):
        with_overrides(HandConfig(), finger_count=5)
    with pytest.raises(UserError, match="outside its joint limits"):
        hand.set_passive_pose(np.full(20, -1.0))
    with pytest.raises(UserError, match="unknown joint"):
        joint_index("index.knuckle")


def test_compiled_kernels_equal_their_python_source() -> None:
    """numba's machine code of the wire and hand kernels gives exactly what the same
    functions give interpreted (no fast-math: IEEE arithmetic, same libm)."""
    from neuromanip.sim.jit import HAVE_NUMBA
    from neuromanip.sim.sma import hand_kernels
    from neuromanip.sim.sma import wire_kernels as sma_wire
    from neuromanip.sim.sma.datasheet import WireConfig

    if not HAVE_NUMBA:
        pytest.skip("numba not installed: the kernels run as Python already")
    rng = np.random.default_rng(7)
    k = sma_wire.wire_constants(WireConfig())
    for _ in range(300):
        args = (
            float(rng.uniform(0, 1)),
            float(rng.uniform(10, 40)),
            float(rng.uniform(50, 180)),
            float(rng.uniform(20, 110)),
            float(rng.uniform(0, 1)),
            float(rng.uniform(0.5, 2)),
            float(rng.uniform(0, 1)),
            float(rng.uniform(0, 2)),
            float(rng.uniform(0, 1)),
            float(rng.uniform(-0.2, 0)),
            float(rng.uniform(-0.2, 0)),
        )
        assert sma_wire.wire_step(*args, k) == sma_wire.wire_step.py_func(*args, k)  # type: ignore[attr-defined]
    hand_a, hand_b = SMAHand(batch=2), SMAHand(batch=2)
    duty = rng.uniform(0.6, 1, (2, 8))
    for hand, kernel in (
        (hand_a, hand_kernels.advance_kernel),
        (hand_b, hand_kernels.advance_kernel.py_func),  # type: ignore[attr-defined]
    ):
        state = [hand.wires.state, hand.angle_rad, hand.velocity_rad_s, hand.tension_n, hand.time_s]
        kernel(
            900,
            duty,
            np.full((2, 8), 22.0),
            *state,
            hand._joints,
            hand._pair_pulled,
            hand._tendon,
            hand.wires.constants,
        )
    assert float(hand_a.angle_rad.max()) > 0.0  # the joints moved
    for key, value in hand_a.get_state().items():
        np.testing.assert_array_equal(value, hand_b.get_state()[key], err_msg=key)


def test_arrays_handed_out_keep_their_values() -> None:
    """A step replaces the state arrays rather than writing into them."""
    hand = SMAHand()
    first = hand.advance(1.0, 20.0, 200)
    temp, xi = hand.wires.temperature_c, hand.wires.martensite_fraction
    kept = (first.copy(), temp.copy(), xi.copy())
    hand.advance(1.0, 20.0, 200)
    assert not np.array_equal(hand.wires.temperature_c, temp)
    for old, copy in zip((first, temp, xi), kept, strict=True):
        np.testing.assert_array_equal(old, copy)
