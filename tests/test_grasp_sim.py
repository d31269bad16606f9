"""The grasp hand (MuJoCo), its objects and its sensor model (Matsuoka 1995, 1.1 and 2.1)."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from neuromanip.errors import UserError
from neuromanip.sim.grasp.hand import (
    ASSET_PATH,
    CURL_SAMPLES,
    HOLD_SAMPLES,
    N_ACTIONS,
    SQUEEZE_M,
    STRAIGHTEN_SAMPLES,
    GraspHand,
    GraspHandConfig,
    check_action,
    curl_features,
    hand_mjcf,
    sense,
    trial_slipped,
    window_slip_labels,
)
from neuromanip.sim.grasp.objects import (
    NEW_OBJECT,
    TEST_OBJECTS,
    TRAINING_OBJECTS,
    ObjectSpec,
    direct_solref,
)
from neuromanip.sim.grasp.tactile import (
    N_SENSORS,
    SAMPLE_PERIOD_S,
    SENSOR_NAMES,
    TactileConfig,
    finger_readings,
    force_counts,
    potentiometer_counts,
    six_levels,
    two_levels,
)


@pytest.fixture(scope="module")
def hand() -> GraspHand:
    return GraspHand()


# --- sensor model (hand-computed) --------------------------------------------------------


def test_force_counts_are_linear_above_turn_on_and_saturate() -> None:
    cfg = TactileConfig()  # full scale 10 N, turn-on 0.1 N
    forces = np.array([0.0, 0.05, 0.1, 1.0, 5.0, 10.0, 25.0])
    # 127 (F − 0.1) / 9.9: 1 N → 11.545 → 12; 5 N → 62.86 → 63; 10 N → 127; above: 127
    assert force_counts(forces, cfg, None).tolist() == [0, 0, 0, 12, 63, 127, 127]


def test_force_noise_is_seeded_and_half_an_lsb() -> None:
    cfg = TactileConfig()
    forces = np.full(20000, 5.0)  # 62.86 counts
    a = force_counts(forces, cfg, np.random.default_rng(3))
    b = force_counts(forces, cfg, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    assert set(np.unique(a)) <= {61, 62, 63, 64, 65}
    assert abs(a.mean() - 127 * 4.9 / 9.9) < 0.02
    # An untouched taxel reads exactly 0 whatever the noise.
    assert force_counts(np.zeros(1000), cfg, np.random.default_rng(0)).max() == 0


def test_potentiometer_is_8_bit() -> None:
    cfg = TactileConfig()
    assert potentiometer_counts([0.0, 0.5, 1.0, 1.2], cfg, None).tolist() == [0, 128, 255, 255]


def test_seed_reductions_128_to_6_to_2_levels() -> None:
    counts = [0, 1, 20, 21, 40, 41, 60, 61, 80, 81, 127]
    levels = six_levels(counts)
    assert levels.tolist() == [0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]
    assert two_levels(levels).tolist() == [0] + [1] * 10


def test_finger_readings_take_each_fingers_largest_taxel() -> None:
    counts = np.zeros(N_SENSORS, dtype=np.int64)
    counts[3] = 40  # finger1 proximal taxel 4
    counts[8 + 6] = 90  # finger2 distal taxel 3
    counts[24] = 7  # thumb
    counts[33] = 120  # palm: not a finger
    assert finger_readings(counts).tolist() == [40, 90, 0, 7]


# --- objects and the N/m mapping -----------------------------------------------------------


def test_catalogue_sizes_and_new_object() -> None:
    assert len(TRAINING_OBJECTS) >= 8 and len(TEST_OBJECTS) >= 3
    train = [o.stiffness_n_per_m for o in TRAINING_OBJECTS]
    test = [o.stiffness_n_per_m for o in TEST_OBJECTS]
    assert not set(train) & set(test)
    assert NEW_OBJECT.stiffness_n_per_m < min(train) / 5  # dramatically different


def test_negative_stiffness_is_a_clear_error() -> None:
    with pytest.raises(UserError, match=r"stiffness_n_per_m=-5.*must be positive"):
        ObjectSpec(name="bad", stiffness_n_per_m=-5)
    with pytest.raises(UserError, match="friction"):
        ObjectSpec(name="bad", friction=-0.1)


def test_direct_solref_by_hand() -> None:
    # s = K (1 − d) A, c = C (1 − d) A
    s, c = direct_solref(1000.0, 20.0, inv_weight=10.3, impedance=0.9)
    assert s == pytest.approx(-1000 * 0.1 * 10.3)
    assert c == pytest.approx(-20 * 0.1 * 10.3)


@pytest.mark.parametrize(("stiffness", "mass"), [(2000.0, 0.1), (300.0, 0.5)])
def test_static_compression_is_force_over_stiffness(stiffness: float, mass: float) -> None:
    """A free body resting on a plate under gravity sinks m g / K, as the mapping says."""
    xml = f"""<mujoco><option timestep="0.001" cone="elliptic" integrator="implicitfast"/>
      <worldbody><geom name="plate" type="box" size="1 1 0.1" pos="0 0 -0.1"
                       contype="0" conaffinity="0"/>
        <body name="ball" pos="0 0 0.03"><freejoint/>
          <geom name="ball" type="sphere" size="0.03" mass="{mass}" contype="0" conaffinity="0"/>
        </body></worldbody>
      <contact><pair name="p" geom1="ball" geom2="plate"/></contact></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    d = 0.9
    spec = ObjectSpec(name="o", stiffness_n_per_m=stiffness)
    model.pair_solref[0] = direct_solref(
        stiffness, spec.damping_n_s_per_m(mass), inv_weight=model.body_invweight0[1, 0], impedance=d
    )
    model.pair_solimp[0] = (d, d, 0.001, 0.5, 2.0)
    data = mujoco.MjData(model)
    # The contact's transient is slow (d/(1 − d) = 9 times the body's mass is added to it,
    # see grasp_objects); 8 s of settling leaves < 1e-6 of the initial error.
    mujoco.mj_step(model, data, nstep=8000)
    assert data.ncon == 1
    assert -data.contact[0].dist == pytest.approx(mass * 9.81 / stiffness, rel=1e-4)


def test_finger_contacts_on_the_object_have_its_stiffness(hand: GraspHand) -> None:
    """finger2 pressed on the held object: normal force / compression = K per contact."""
    for stiffness in (300.0, 3000.0):
        hand.set_object(ObjectSpec(name="o", stiffness_n_per_m=stiffness))
        hand.reset()
        hand.data.ctrl[hand._motors[1]] = 1.2 * hand.config.cable_travel_m
        mujoco.mj_step(hand.model, hand.data, nstep=int(4.0 / hand.model.opt.timestep))
        force = np.zeros(6)
        checked = 0
        for i in range(hand.data.ncon):
            mujoco.mj_contactForce(hand.model, hand.data, i, force)
            if force[0] > 0.5:  # the loaded contacts (not the palm's grazing ones)
                assert force[0] / -hand.data.contact[i].dist == pytest.approx(stiffness, rel=0.01)
                checked += 1
        assert checked >= 1


# --- the model ----------------------------------------------------------------------------


def test_asset_is_the_generated_default_model() -> None:
    assert ASSET_PATH.read_text() == hand_mjcf(), "regenerate assets/grasp_hand.xml"


def test_model_has_36_touch_sensors_4_motors_and_coupled_cables(hand: GraspHand) -> None:
    m = hand.model
    touch = [i for i in range(m.nsensor) if m.sensor_type[i] == mujoco.mjtSensor.mjSENS_TOUCH]
    assert len(touch) == N_SENSORS == 36
    assert [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, i) for i in touch] == list(
        SENSOR_NAMES
    )
    assert m.nu == 4 and m.ntendon == 4
    cfg = hand.config
    assert cfg.cable_travel_m == pytest.approx(2 * 0.008 * math.pi / 2)
    # Back-EMF damping b = T_s / v0 with v0 = travel / 3 s; rotor mass = 10 ms × b.
    b = cfg.stall_tension_n / (cfg.cable_travel_m / 3.0)
    assert m.tendon_damping[0] == pytest.approx(b)
    assert m.dof_armature[0] == pytest.approx(2 * 0.01 * b * 0.008**2)
    assert m.opt.gravity[2] == pytest.approx(-9.81)


def test_timestep_must_divide_the_sample_period() -> None:
    with pytest.raises(UserError, match="timestep_s"):
        GraspHandConfig(timestep_s=0.003)


def test_malformed_mjcf_override_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='x'><geom size='0.1'/></worldbody></mujoco>")
    with pytest.raises(UserError, match=r"bad\.xml.*not valid MJCF"):
        GraspHand(mjcf_path=bad)
    lacking = tmp_path / "lacking.xml"
    lacking.write_text("<mujoco><worldbody><geom name='palm' size='0.1'/></worldbody></mujoco>")
    with pytest.raises(UserError, match=r"lacks .* required element"):
        GraspHand(mjcf_path=lacking)
    with pytest.raises(UserError, match="does not exist"):
        GraspHand(mjcf_path=tmp_path / "missing.xml")


def test_the_asset_loads_as_an_override() -> None:
    hand = GraspHand(mjcf_path=ASSET_PATH)
    assert hand.model.nsensor == N_SENSORS + 4


def test_grasp_action_out_of_range_is_a_clear_error(hand: GraspHand) -> None:
    assert check_action(np.int64(7)) == 7
    for bad in (8, -1, 2.5, True, "3"):
        with pytest.raises(UserError, match="grasp action"):
            check_action(bad)
    with pytest.raises(UserError, match="out of range; allowed are 0–7"):
        hand.grasp(TRAINING_OBJECTS[0], 8)


# --- protocols ----------------------------------------------------------------------------


def test_free_finger_folds_at_constant_speed_in_3_s_and_straightens_in_3_s() -> None:
    far = GraspHand(GraspHandConfig(object_palm_gap_m=0.09))  # the object out of reach
    trace = far.curl(TRAINING_OBJECTS[0])
    assert trace.n_samples == CURL_SAMPLES + HOLD_SAMPLES + STRAIGHTEN_SAMPLES == 56
    assert trace.n_samples * SAMPLE_PERIOD_S == pytest.approx(8.0)
    pots = sense(trace, far.tactile, None).pots[:, 1]
    dp = np.diff(pots[: CURL_SAMPLES + 1])
    # Constant rate: the full travel in 21 samples (12.14 counts each, ± the 8-bit rounding).
    assert np.all(np.abs(dp - 255 / 21) < 1.2)
    assert pots[CURL_SAMPLES] >= 254 and pots[CURL_SAMPLES + HOLD_SAMPLES] >= 254
    assert pots[-1] <= 2  # straight again at 8 s
    assert trace.touch_n.max() == 0.0
    features = curl_features(sense(trace, far.tactile, None))
    assert (features.delta_t_units, features.max_force_counts) == (0, 0)


def test_softer_objects_slow_the_finger_longer_and_press_less(hand: GraspHand) -> None:
    soft, medium, hard = (ObjectSpec(name=f"k{k}", stiffness_n_per_m=k) for k in (100, 800, 12800))
    f = [curl_features(sense(hand.curl(o), hand.tactile, None)) for o in (soft, medium, hard)]
    assert f[0].delta_t_units > f[1].delta_t_units > f[2].delta_t_units
    assert f[0].max_force_counts < f[1].max_force_counts < f[2].max_force_counts


def test_seeded_runs_read_identically(hand: GraspHand) -> None:
    spec = TRAINING_OBJECTS[3]
    reads = []
    for _ in range(2):
        rng = np.random.default_rng(5)
        trace = hand.grasp(spec, 4, offset_m=hand.draw_offset(rng))
        reads.append(sense(trace, hand.tactile, rng))
    np.testing.assert_array_equal(reads[0].counts, reads[1].counts)
    np.testing.assert_array_equal(reads[0].pots, reads[1].pots)


def test_actions_are_ordered_squeezes_beyond_contact(hand: GraspHand) -> None:
    actions = hand.actions()
    assert len(actions) == N_ACTIONS == 8
    contact = hand.contact_travel()
    assert np.all((contact > 0.3) & (contact < 0.9))
    for a, squeeze in zip(actions, SQUEEZE_M, strict=True):
        np.testing.assert_allclose(
            a.setpoints, contact + squeeze / hand.config.cable_travel_m, rtol=0, atol=1e-12
        )
    assert list(SQUEEZE_M) == sorted(SQUEEZE_M)


# A placement 1e-12 m off stands for another CPU's rounding: contacts amplify either into
# visibly different trajectories, and the physical outcomes asserted must hold for both.
@pytest.mark.parametrize("offset_m", [(0.0, 0.0, 0.0), (1e-12, 0.0, -1e-12)])
def test_a_light_grasp_drops_a_soft_object_and_a_firm_one_holds_it(
    hand: GraspHand, offset_m: tuple[float, float, float]
) -> None:
    soft = ObjectSpec(name="soft", stiffness_n_per_m=100.0)
    light = hand.grasp(soft, 0, offset_m=offset_m)
    firm = hand.grasp(soft, 6, offset_m=offset_m)
    assert trial_slipped(light, hand.config) and not trial_slipped(firm, hand.config)
    release = int(light.release_sample or 0)
    assert release == CURL_SAMPLES
    # The slipping object falls along gravity; its fingers lose contact (readings → 0).
    # Asserted where physics leaves no doubt on any CPU: a sample that starts with the
    # object 15 cm below where it was released (its 13 cm capsule is then far below the
    # fingers, which span 5 cm) has no contact at all, so its forces are exactly 0. (The
    # samples while the object slides past the fingers read forces near the 0.1 N turn-on,
    # where the last bits of another CPU's arithmetic may decide between 0 and 1 count.)
    fall_m = light.object_m[release, 2] - light.object_m[:, 2]
    assert light.object_m[-1, 2] < light.object_m[release, 2] - 0.05
    gone = np.flatnonzero(fall_m[:-1] > 0.15) + 1
    assert gone.size >= 3  # the object is far gone well before the trial ends
    assert light.touch_n[gone, : 3 * 8].max() == 0.0
    readings = finger_readings(sense(light, hand.tactile, None).counts)
    assert readings[gone, :3].max() == 0
    labels = window_slip_labels(light, hand.config, 2)
    # The windows that start just before and at release fall 2.5-7 mm and 9-22 mm (under
    # perturbations of 1e-12 m; threshold 1 mm); none before release moves.
    assert labels[release - 1] == 1 and labels[release] == 1
    assert labels[: release - 2].sum() == 0
    # The firm grasp keeps its grip force and the fixture never moved the object before.
    assert firm.grip_n[-1] > 0.3
    assert abs(firm.object_m[-1, 2] - firm.object_m[release, 2]) < 2e-3
