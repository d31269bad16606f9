"""``load_policy`` for every saved learner: a reach DQN, a grasp RPN (with its hardness
network) and an SMA controller, each saved with trained weights, loaded by its recorded
kind and checked action for action against the object that was saved."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from safetensors.torch import save_file

import neuromanip  # noqa: F401  (registers the env ids)
from neuromanip.control.baselines import PIDConfig
from neuromanip.control.pwm.config import PWMConfig
from neuromanip.control.pwm.controller import PWMController
from neuromanip.control.pwm.loop import staircase
from neuromanip.errors import UserError
from neuromanip.nets.competitive import CompetitiveLayer
from neuromanip.nets.rpn import ClassifiedRPN, MultiLayerRPN, RPNConfig
from neuromanip.rl import (
    POLICY_KINDS,
    DQNConfig,
    GraspPolicy,
    SMAControllerPolicy,
    checkpoint_kind,
    load_policy,
    save_policy,
)
from neuromanip.rl.dqn import EnsembleDQN
from neuromanip.run_folder import RunFolder
from neuromanip.runs import save_checkpoint
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.sim.sma.hand import HandConfig, SMAHand
from neuromanip.studies.grasp.hardness import HARDNESS_KIND, HardnessNetwork
from neuromanip.studies.sma.bench import CHECKPOINT_KIND, Bench
from neuromanip.studies.sma.config import SMAStudyConfig

# --- reach DQN ----------------------------------------------------------------------------


def test_a_trained_reach_dqn_loads_as_its_greedy_policy(tmp_path: Path) -> None:
    arm = ArmConfig(n_joints=3)
    agent = EnsembleDQN(arm, DQNConfig(width=16, envs_per_network=4, batch_size=16, seed=3))
    for _ in range(6):  # rounds 2-6 learn (60 updates each)
        agent.run_round()
    assert agent.updates == 300
    save_policy(tmp_path / "net0.safetensors", agent.online.member_state(0), arm)
    assert checkpoint_kind(tmp_path / "net0.safetensors") == "reach-policy"
    policy = load_policy(tmp_path / "net0.safetensors")
    env = gym.make("neuromanip/ReachPlanar-v0", n_joints=3)
    seen = set()
    for seed in range(8):  # eight goals, an episode each
        obs, _ = env.reset(seed=seed)
        for _ in range(arm.max_steps):
            action = policy(obs)
            expected = agent.act_greedy(torch.as_tensor(obs).reshape(1, 1, -1))[0, 0].numpy()
            np.testing.assert_array_equal(action, expected)
            assert env.action_space.contains(action)
            seen.add(tuple(action.tolist()))
            obs, *_ = env.step(action)
    assert len(seen) > 1  # the trained network does not answer one constant action


# --- grasp RPN ----------------------------------------------------------------------------


def _grasp_learners() -> tuple[gym.Env, CompetitiveLayer, ClassifiedRPN, list[np.ndarray]]:
    """A hardness layer fitted to 24 Grasp-v0 observations, then a classified RPN trained
    on 48 grasps of the env with the paper's reward (both seeded)."""
    env = gym.make("neuromanip/Grasp-v0")
    obs, _ = env.reset(seed=0)
    seen = [obs]
    for i in range(23):
        obs, *_ = env.step(i % 8)
        seen.append(obs)
    features = torch.as_tensor(np.array(seen, dtype=np.float64)[:, :2])
    layer = CompetitiveLayer(n_inputs=2, n_neurons=4)
    gen = torch.Generator().manual_seed(1)
    layer.init_from_samples(features, gen)
    layer.fit(features, epochs=20, learning_rate=0.05, generator=gen)
    rpn = ClassifiedRPN(layer.n_neurons, RPNConfig(learning_rate=1.0, damping=0.5))
    rng = np.random.default_rng(2)
    obs, _ = env.reset(seed=1)
    for _ in range(48):
        cls = int(layer(torch.as_tensor(obs[None, :2].astype(np.float64)))[0])
        action = rpn.select(cls, rng)
        obs, reward, *_ = env.step(action)
        rpn.update(cls, action, float(reward))
    return env, layer, rpn, seen


def test_a_trained_grasp_rpn_loads_as_a_grasp_v0_policy(tmp_path: Path) -> None:
    env, layer, rpn, seen = _grasp_learners()
    assert np.abs(rpn.weight).max() > 0.1  # it learnt
    network = HardnessNetwork(layer, np.zeros(12, dtype=np.int64))
    network.save_policy(tmp_path / "grasp.safetensors", rpn)
    assert checkpoint_kind(tmp_path / "grasp.safetensors") == "grasp-policy"
    policy = load_policy(tmp_path / "grasp.safetensors")
    assert isinstance(policy, GraspPolicy)
    classes = set()
    for obs in seen:
        cls = int(layer(torch.as_tensor(obs[None, :2].astype(np.float64)))[0])
        classes.add(cls)
        assert policy.hardness_class(obs) == cls
        np.testing.assert_array_equal(policy.probabilities(obs), rpn.probabilities(cls))
        action = policy(obs)
        assert action == int(np.argmax(rpn.probabilities(cls)))
        assert env.action_space.contains(action)
        # drawn like the RPN's stochastic selector, draw for draw
        a, b = np.random.default_rng(7), np.random.default_rng(7)
        assert [policy(obs, a) for _ in range(5)] == [rpn.select(cls, b) for _ in range(5)]
    assert len(classes) > 1
    obs, _ = env.reset(seed=3)
    _, reward, *_ = env.step(policy(obs))
    assert reward in (-1.0, 1.0)


def test_a_multiple_hidden_layer_rpn_loads_too(tmp_path: Path) -> None:
    weight = torch.tensor([[0.1, 0.2], [0.5, 0.5], [0.9, 0.7]], dtype=torch.float64)
    layer = CompetitiveLayer.from_weight(weight)
    rpn = MultiLayerRPN(
        weight.numpy(), RPNConfig(hidden=(5, 4)), generator=torch.Generator().manual_seed(4)
    )
    rng = np.random.default_rng(5)
    for _ in range(30):
        cls = int(rng.integers(3))
        rpn.update(cls, rpn.select(cls, rng), float(rng.choice([-1.0, 1.0])))
    HardnessNetwork(layer, np.zeros(3, dtype=np.int64)).save_policy(tmp_path / "m.safetensors", rpn)
    policy = load_policy(tmp_path / "m.safetensors")
    assert isinstance(policy, GraspPolicy) and isinstance(policy.rpn, MultiLayerRPN)
    assert policy.rpn.config == rpn.config
    for cls, obs in enumerate([[0.1, 0.2], [0.52, 0.5], [0.95, 0.7]]):
        x = np.array([*obs, *np.zeros(36)], dtype=np.float32)
        np.testing.assert_array_equal(policy.probabilities(x), rpn.probabilities(cls))
        assert policy(x) == int(np.argmax(rpn.merits(cls)))


def test_an_rpn_of_other_classes_is_refused(tmp_path: Path) -> None:
    layer = CompetitiveLayer.from_weight(torch.zeros(3, 2, dtype=torch.float64))
    with pytest.raises(ValueError, match="RPN knows 5 classes"):
        HardnessNetwork(layer, np.zeros(3)).save_policy(tmp_path / "x", ClassifiedRPN(5))


# --- SMA controller -----------------------------------------------------------------------

TWO_WIRES = HandConfig(actuators=("index.mcp", "index.distal"))


def _bench(out: Path, hand: HandConfig) -> Bench:
    """The SMA study's bench in a real run folder (its config.json names the hand)."""
    study = SMAStudyConfig(step_s=0.5, rest_s=0.5, train_trials=1, train_hands=1)
    pwm, pid = PWMConfig(seed=study.seed), PIDConfig()
    folder = RunFolder(out, {"study": study, "pwm": pwm, "pid": pid, "hand": hand})
    return Bench(study, pwm, pid, hand, folder.path)


def _trained(bench: Bench) -> PWMController:
    controller = bench.new_pwm(1)
    bench.staircases(controller, bench.new_hand(1, 20.0), 1, 20.0)
    assert controller.moves.sum() > 0
    prior = bench.new_pwm(1).state_dict()
    assert any(not torch.equal(v, prior[k]) for k, v in controller.state_dict().items())
    bench.save_controller("train", controller)
    return controller


def _duties(
    control: Callable[[np.ndarray, np.ndarray], np.ndarray], hand: SMAHand, seconds_per_step: float
) -> np.ndarray:
    """50 Hz duties of ``control(reference, measured)`` on a rest + 30, 60 deg staircase."""
    out = []
    angles = hand.actuated_angles_rad[0]
    for seg in staircase((30.0, 60.0), step_s=seconds_per_step, rest_s=0.2):
        for _ in range(round(seg.duration_s / 0.02)):
            ref = np.full(hand.n_actuators, seg.reference_rad)
            duty = control(ref, angles)
            out.append(duty)
            angles = hand.advance(duty[None, :], 20.0, 20)[0]
    return np.array(out)


def _original(controller: PWMController) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    def control(ref: np.ndarray, measured: np.ndarray) -> np.ndarray:
        controller.set_reference(ref[None, :], measured[None, :])
        return controller.step(measured[None, :])[0]

    return control


@pytest.mark.parametrize("hand", [HandConfig(), TWO_WIRES], ids=["eight_wires", "two_wires"])
def test_a_trained_sma_controller_loads_as_a_duty_policy(tmp_path: Path, hand: HandConfig) -> None:
    bench = _bench(tmp_path / "run", hand)
    controller = _trained(bench)
    path = bench.checkpoint("train")
    assert checkpoint_kind(path) == CHECKPOINT_KIND == POLICY_KINDS[2]
    policy = load_policy(path)  # the hand comes from the run folder's config.json
    assert isinstance(policy, SMAControllerPolicy)
    assert policy.controller.n_actuators == len(hand.actuators)
    assert policy.config == controller.config
    study_copy = bench.load_controller("train", batch=1)  # the study's own loader
    for name, tensor in policy.controller.state_dict().items():
        torch.testing.assert_close(tensor, study_copy.state_dict()[name], rtol=0, atol=0)
    controller.reset()
    expected = _duties(_original(controller), SMAHand(hand), 1.0)
    got = _duties(policy, SMAHand(hand), 1.0)
    np.testing.assert_array_equal(got, expected)  # both learning, tick for tick
    assert expected.max() > 0.1
    # the tele slave's DutyController call: the same law, at the controller's period only
    policy.reset()
    ref = np.full(policy.controller.n_actuators, math.radians(40.0))
    measured = np.zeros(policy.controller.n_actuators)
    assert policy.duty(ref, measured, ambient_c=20.0, dt_s=0.02).shape == measured.shape
    with pytest.raises(UserError, match=r"runs every 0\.02 s"):
        policy.duty(ref, measured, ambient_c=20.0, dt_s=0.01)


def test_an_sma_controller_for_another_hand_is_refused(tmp_path: Path) -> None:
    bench = _bench(tmp_path / "run", TWO_WIRES)
    _trained(bench)
    moved = tmp_path / "loose.safetensors"  # outside its run folder: the default hand
    moved.write_bytes(bench.checkpoint("train").read_bytes())
    with pytest.raises(UserError, match="do not fit this hand"):
        load_policy(moved)
    assert load_policy(moved, hand=TWO_WIRES).controller.n_actuators == 2


def test_an_sma_controller_drives_the_sma_env(tmp_path: Path) -> None:
    if "neuromanip/SMAHand-v0" not in gym.registry:
        pytest.skip("neuromanip/SMAHand-v0 is not registered in this tree")
    bench = _bench(tmp_path / "run", HandConfig())
    controller = _trained(bench)
    policy = load_policy(bench.checkpoint("train"))
    # References held 2 s (the study holds them 2-4 s): an onset-gated move from a cold
    # wire (control.pwm, move_scheme "onset") approaches its edge slowly and does not end
    # within 1 s (measured: 34.7 deg mean error against 40.9 idle at 1 s, 21.6 of 42.9 at 2 s).
    env = gym.make("neuromanip/SMAHand-v0", step_s=2.0, rest_s=0.2, desired_deg=(30.0, 60.0))
    obs, _ = env.reset(seed=0)
    controller.reset()
    n = controller.n_actuators
    idle_error_deg = float(np.degrees(np.abs(env.unwrapped.episode.reference_rad).mean()))
    while True:
        action = policy.act(obs)
        x = obs.astype(np.float64)[None, :]
        controller.set_reference(x[:, n : 2 * n], x[:, :n])
        np.testing.assert_array_equal(action, controller.step(x[:, :n])[0].astype(np.float32))
        assert env.action_space.contains(action)
        obs, _, _, truncated, info = env.step(action)
        if truncated:
            break
    assert info["mean_abs_error_deg"] < 0.8 * idle_error_deg  # it tracks


# --- what is no policy ----------------------------------------------------------------------


def test_files_that_are_no_policy_are_one_clear_user_error(tmp_path: Path) -> None:
    text = tmp_path / "notes.safetensors"
    text.write_text("not a checkpoint")
    foreign = tmp_path / "foreign.safetensors"
    save_file({"w": torch.zeros(2)}, str(foreign))
    other = tmp_path / "other.safetensors"
    save_checkpoint(other, {"w": torch.zeros(1)}, {}, kind="someone-else")
    hardness = tmp_path / "hardness.safetensors"
    save_checkpoint(hardness, {"weight": torch.zeros(2, 2)}, {}, kind=HARDNESS_KIND)
    cases = {
        tmp_path / "missing.safetensors": "does not exist",
        text: "not a readable safetensors file",
        foreign: "not a neuromanip checkpoint",
        other: "holds a 'someone-else', expected 'reach-policy', 'grasp-policy'",
        hardness: "hardness network alone",
        tmp_path: "folder without policies/net0.safetensors",
    }
    for path, message in cases.items():
        with pytest.raises(UserError, match=re.escape(message)):
            load_policy(path)


def test_options_for_a_kind_that_takes_none_are_refused(tmp_path: Path) -> None:
    arm = ArmConfig(n_joints=2)
    agent = EnsembleDQN(arm, DQNConfig(width=16, envs_per_network=2))
    save_policy(tmp_path / "p.safetensors", agent.online.member_state(0), arm)
    with pytest.raises(UserError, match="takes no options"):
        load_policy(tmp_path / "p.safetensors", hand=HandConfig())
