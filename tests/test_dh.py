"""DH model of the hand (seed 002, section 8): Eq. 15/17 matrices, hand-computed poses, the
seed's table structure, the camera scene's kinematics, and hypothesis properties."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from neuromanip.errors import UserError
from neuromanip.sim.sma.dh import DHHand, DHParameters, dh_matrix, split_angles
from neuromanip.sim.sma.hand import DIGITS, JOINT_NAMES
from neuromanip.sim.sma.mjcf import HandGeometry, forward_kinematics

HAND = DHHand()
GEOMETRY = HandGeometry()
INDEX = DIGITS.index("index")
X_INDEX = GEOMETRY.finger_base_x_m[0]  # -0.027 m
PALM = 2 * GEOMETRY.palm_half_m[2]  # 0.1 m: wrist to knuckle, the seed's l0
L1, L2, L3 = GEOMETRY.finger_links_m[0]  # 45, 25, 20 mm

poses = arrays(np.float64, (20,), elements=st.floats(-math.pi, math.pi, width=64))
wrists = st.floats(-math.pi, math.pi)


def pose(**deg: float) -> np.ndarray:
    q = np.zeros(20)
    for name, value in deg.items():
        q[JOINT_NAMES.index(name.replace("_", "."))] = math.radians(value)
    return q


def test_dh_matrix_is_eq15_and_reduces_to_eq17() -> None:
    # θ = 90°, d = 0.1, a = 0.2, α = 90°: Rz(90) Tz(.1) Tx(.2) Rx(90), multiplied by hand
    expected = np.array(
        [[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.2], [0.0, 1.0, 0.0, 0.1], [0, 0, 0, 1]]
    )
    np.testing.assert_allclose(dh_matrix(math.pi / 2, 0.1, 0.2, math.pi / 2), expected, atol=1e-15)
    # Eq. 17 (α = 0, d = 0, a = l0): a planar rotation plus l0 along the rotated x
    th, l0 = 0.3, 0.05
    c, s = math.cos(th), math.sin(th)
    eq17 = np.array([[c, -s, 0, l0 * c], [s, c, 0, l0 * s], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(dh_matrix(th, 0.0, l0, 0.0), eq17, atol=1e-15)


def test_table_has_the_seed_structure() -> None:
    theta, d, a, alpha = HAND.parameters.arrays()
    fingers = [DIGITS.index(f) for f in ("index", "middle", "ring", "little")]
    # base frame: l0 = palm length, d1 = sideways position, twist 90 deg; no offset
    np.testing.assert_allclose(a[fingers, 0], PALM)
    np.testing.assert_allclose(d[fingers, 0], GEOMETRY.finger_base_x_m)
    np.testing.assert_allclose(alpha[fingers, 0], math.pi / 2)
    np.testing.assert_array_equal(theta[fingers], 0.0)
    # the first joint (2 DOF): lateral then flexion, a twist of -90 deg between them
    np.testing.assert_allclose(alpha[:, 1], -math.pi / 2)
    np.testing.assert_array_equal(a[:, 1], 0.0)
    # along the digit: d = 0, a = link length, no twist
    np.testing.assert_array_equal(d[:, 2:], 0.0)
    np.testing.assert_array_equal(alpha[:, 2:], 0.0)
    np.testing.assert_allclose(a[:, 2:], GEOMETRY.links_m())
    # the only offset along a lateral axis is the thumb's (see the module notes)
    np.testing.assert_array_equal(d[fingers, 1], 0.0)
    assert 0.005 < abs(d[DIGITS.index("thumb"), 1]) < 0.02


def test_hand_computed_index_fingertip() -> None:
    # straight: the tip at the knuckle + 90 mm along +z (world), in frame 0 along x0
    tip = HAND.fingertip_poses(np.zeros(20))[INDEX]
    expected = np.eye(4)
    expected[:3, 3] = (PALM + L1 + L2 + L3, 0.0, X_INDEX)  # x0 = world z, z0 = world x
    np.testing.assert_allclose(tip, expected, atol=1e-15)
    world = HAND.fingertip_positions(np.zeros(20), world=True)[INDEX]
    np.testing.assert_allclose(world, (X_INDEX, 0.0, PALM + L1 + L2 + L3), atol=1e-15)

    def tip_world(q: np.ndarray, wrist: float = 0.0) -> np.ndarray:
        return HAND.fingertip_positions(q, wrist, world=True)[INDEX]

    # knuckle at 90 deg: the whole finger points at the palm side (-y)
    np.testing.assert_allclose(
        tip_world(pose(index_mcp=90)), (X_INDEX, -(L1 + L2 + L3), PALM), atol=1e-15
    )
    # all three at 90 deg: -y, then -z, then +y
    np.testing.assert_allclose(
        tip_world(pose(index_mcp=90, index_pip=90, index_dip=90)),
        (X_INDEX, -L1 + L3, PALM - L2),
        atol=1e-15,
    )
    # sideways 90 deg: towards the little finger (+x)
    np.testing.assert_allclose(
        tip_world(pose(index_abd=90)), (X_INDEX + L1 + L2 + L3, 0.0, PALM), atol=1e-15
    )
    # the wrist (joint 0) at 90 deg turns the whole hand towards the palm side
    np.testing.assert_allclose(
        tip_world(np.zeros(20), math.pi / 2), (X_INDEX, -(PALM + L1 + L2 + L3), 0.0), atol=1e-15
    )
    # Eq. 19: a point given in the fingertip frame (1 cm further along the phalanx)
    np.testing.assert_allclose(
        HAND.fingertip_positions(np.zeros(20), local_point_m=(0.01, 0, 0), world=True)[INDEX],
        (X_INDEX, 0.0, PALM + L1 + L2 + L3 + 0.01),
        atol=1e-15,
    )


def test_generic_planar_table_matches_closed_form() -> None:
    # a table with every twist and offset 0 is a planar chain: x = sum a cos(cumsum th)
    a = (0.1, 0.0, 0.05, 0.03, 0.02)
    zeros = ((0.0,) * 5,) * 5
    planar = DHHand(DHParameters(zeros, zeros, (a,) * 5, zeros))
    q = np.zeros(20)
    q[4:8] = (0.0, 0.4, -0.2, 0.7)  # index: abd, mcp, pip, dip
    tip = planar.fingertip_poses(q, 0.3)[INDEX]
    phi = np.cumsum([0.3, 0.0, 0.4, -0.2, 0.7])
    np.testing.assert_allclose(tip[0, 3], np.sum(np.array(a) * np.cos(phi)), atol=1e-15)
    np.testing.assert_allclose(tip[1, 3], np.sum(np.array(a) * np.sin(phi)), atol=1e-15)
    np.testing.assert_allclose(tip[2, 3], 0.0, atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(q=poses)
def test_matches_the_camera_scene_kinematics(q: np.ndarray) -> None:
    np.testing.assert_allclose(HAND.joint_positions(q), forward_kinematics(GEOMETRY, q), atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(q=poses, wrist=wrists)
def test_rotations_are_orthonormal(q: np.ndarray, wrist: float) -> None:
    frames = HAND.frames(q, wrist, world=True)
    rot = frames[..., :3, :3].reshape(-1, 3, 3)
    np.testing.assert_allclose(
        rot @ rot.transpose(0, 2, 1), np.broadcast_to(np.eye(3), rot.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(rot), 1.0, atol=1e-12)
    np.testing.assert_array_equal(
        frames[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], (*frames.shape[:-2], 4))
    )


@settings(max_examples=60, deadline=None)
@given(q=poses, wrist=wrists)
def test_link_lengths_are_preserved(q: np.ndarray, wrist: float) -> None:
    origins = HAND.frames(q, wrist)[..., :3, 3]  # (5, 6, 3)
    _, d, a, _ = HAND.parameters.arrays()
    # d = 0 along a digit: consecutive joints are exactly one link length apart
    np.testing.assert_allclose(
        np.linalg.norm(np.diff(origins[:, 2:], axis=1), axis=-1), a[:, 2:], atol=1e-12
    )
    # the base transform moves d1 along z0 and l0 along x1: sqrt(d1^2 + l0^2) from the wrist
    np.testing.assert_allclose(
        np.linalg.norm(origins[:, 1], axis=-1), np.hypot(d[:, 0], a[:, 0]), atol=1e-12
    )
    np.testing.assert_allclose(
        np.linalg.norm(origins[:, 2] - origins[:, 1], axis=-1), np.abs(d[:, 1]), atol=1e-12
    )


@settings(max_examples=30, deadline=None)
@given(wrist=wrists, abd=arrays(np.float64, (5,), elements=st.floats(-1.0, 1.0)))
def test_zero_flexion_gives_a_straight_digit(wrist: float, abd: np.ndarray) -> None:
    q = np.zeros(20)
    q[0::4] = abd  # sideways joints do not bend the digit
    frames = HAND.frames(q, wrist)
    origins = frames[:, 2:, :3, 3]  # first joint, middle, distal knuckle, tip
    direction = frames[:, 2, :3, 0]  # x2: the digit's direction
    lengths = HAND.parameters.arrays()[2][:, 2:]
    expected = (
        origins[:, :1]
        + np.cumsum(np.concatenate([np.zeros((5, 1)), lengths], axis=1), axis=1)[..., None]
        * direction[:, None]
    )
    np.testing.assert_allclose(origins, expected, atol=1e-12)
    # every phalanx frame has the same orientation
    np.testing.assert_allclose(
        frames[:, 3:, :3, :3], np.broadcast_to(frames[:, 2:3, :3, :3], (5, 3, 3, 3)), atol=1e-12
    )


def test_batched_equals_one_by_one() -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, (3, 4, 20))
    wrist = rng.uniform(-1, 1, (3, 4))
    batched = HAND.fingertip_poses(q, wrist)
    assert batched.shape == (3, 4, 5, 4, 4)
    for i in range(3):
        for j in range(4):
            np.testing.assert_array_equal(batched[i, j], HAND.fingertip_poses(q[i, j], wrist[i, j]))


def test_angles_map_to_joint_names() -> None:
    q = np.arange(20.0)
    dh = split_angles(q, 99.0)
    assert dh.shape == (5, 5)
    np.testing.assert_array_equal(dh[:, 0], 99.0)
    for digit, name in enumerate(DIGITS):
        for k, joint in enumerate(("abd", "mcp", "pip", "dip")):
            assert dh[digit, k + 1] == JOINT_NAMES.index(f"{name}.{joint}")


def test_bad_input_raises_user_error() -> None:
    with pytest.raises(UserError, match="20 joints"):
        HAND.frames(np.zeros(19))
    with pytest.raises(UserError, match="5 digits x 5"):
        DHParameters(((0.0,) * 4,) * 5, ((0.0,) * 5,) * 5, ((0.0,) * 5,) * 5, ((0.0,) * 5,) * 5)
    with pytest.raises(UserError, match="must not be negative"):
        bad = ((0.0,) * 5,) * 4 + ((0.0, 0.0, -1.0, 0.0, 0.0),)
        DHParameters(((0.0,) * 5,) * 5, ((0.0,) * 5,) * 5, bad, ((0.0,) * 5,) * 5)


def test_roboticstoolbox_dhrobot_agrees() -> None:
    rtb = pytest.importorskip(
        "roboticstoolbox", reason="roboticstoolbox-python not installed (optional cross-check)"
    )
    theta, d, a, alpha = HAND.parameters.arrays()
    rng = np.random.default_rng(1)
    for digit in range(5):
        links = [
            rtb.RevoluteDH(
                d=d[digit, k], a=a[digit, k], alpha=alpha[digit, k], offset=theta[digit, k]
            )
            for k in range(5)
        ]
        robot = rtb.DHRobot(links)
        for _ in range(5):
            q = rng.uniform(-1, 1, 20)
            wrist = float(rng.uniform(-1, 1))
            ours = HAND.fingertip_poses(q, wrist)[digit]
            theirs = np.asarray(robot.fkine(split_angles(q, wrist)[digit]).A)
            np.testing.assert_allclose(ours, theirs, atol=1e-12)
