"""Batched PPO (``--learner ppo``): exact GAE and log-probabilities, members independent,
and a ReachTraining run with its results, policies, resume and command line."""

import json
import math
from pathlib import Path

import torch
from typer.testing import CliRunner

from neuromanip.cli import app
from neuromanip.rl.policy import load_network
from neuromanip.rl.ppo import EnsemblePPO, PPOConfig, gae, joint_entropy, joint_log_probs
from neuromanip.runs import load_checkpoint
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.reach.training import ReachTraining

TINY = {"envs_per_network": 8, "minibatch": 64, "width": 16, "epochs": 2}


def test_gae_on_hand_computed_values() -> None:
    # gamma = lambda = 0.5; values V0..V2 = 0.5, 1, 2; rewards 1, 2.
    # delta1 = 2 + 0.5*2 - 1 = 2 -> A1 = 2; delta0 = 1 + 0.5*1 - 0.5 = 1 -> A0 = 1 + 0.25*2.
    adv, ret = gae(torch.tensor([1.0, 2.0]), torch.tensor([0.5, 1.0, 2.0]), 0.5, 0.5)
    assert adv.tolist() == [1.5, 2.0]
    assert ret.tolist() == [2.0, 3.0]


def test_joint_log_probs_and_entropy_of_the_triplets() -> None:
    uniform = torch.zeros(1, 6)  # two joints, three equal logits each
    log_p = joint_log_probs(uniform, torch.tensor([[0, 2]])).item()
    assert math.isclose(log_p, 2 * math.log(1 / 3), rel_tol=1e-6)  # float32
    assert math.isclose(joint_entropy(uniform, 2).item(), 2 * math.log(3), rel_tol=1e-6)
    # Joint 0 certain of action 1 (logit 100), joint 1 uniform.
    sharp = torch.tensor([[0.0, 100.0, 0.0, 0.0, 0.0, 0.0]])
    assert math.isclose(
        joint_log_probs(sharp, torch.tensor([[1, 0]])).item(), math.log(1 / 3), rel_tol=1e-6
    )


def test_ensemble_members_learn_as_separate_runs() -> None:
    arm = ArmConfig(n_joints=3, max_steps=10)
    ensemble = EnsemblePPO(arm, PPOConfig(networks=2, seed=3, **TINY))
    singles = [EnsemblePPO(arm, PPOConfig(networks=1, seed=3 + m, **TINY)) for m in range(2)]
    for _ in range(2):
        ensemble.run_round()
        for single in singles:
            single.run_round()
    assert ensemble.updates == 2 * 2 * (10 * 8 // 64)  # rounds x epochs x minibatches
    # Equal to float32 rounding, not bit for bit: the reductions over a batch of two
    # networks (minibatch means, the per-network gradient norm) may round differently
    # from those over one. (A member mixed into another's critic fails by far more.)
    for m, single in enumerate(singles):
        for key, value in single.online.state_dict().items():
            torch.testing.assert_close(ensemble.online.state_dict()[key][m : m + 1], value)
        for key, value in single.critic.state_dict().items():
            torch.testing.assert_close(ensemble.critic.state_dict()[key][m : m + 1], value)


def test_reach_training_with_ppo_writes_results_policies_and_resumes(tmp_path: Path) -> None:
    arm = ArmConfig(n_joints=2, max_steps=10)
    config = PPOConfig(budget_episodes=32, **TINY)
    out = tmp_path / "run"
    training = ReachTraining(arm, config, out, transfer_episodes=0, checkpoint_every_s=0.0)
    results = training.run()
    assert results["learner"] == "ppo"
    assert results["env_steps"] == 32 * 10  # 4 rounds of 8 arms x 10 steps
    assert json.loads((out / "config.json").read_text())["ppo"]["minibatch"] == 64
    _, meta = load_checkpoint(out / "checkpoint.safetensors", kind="ppo-ensemble")
    assert meta["agent"]["rounds"] == 4
    net, saved_arm = load_network(out / "policies" / "net0.safetensors")
    assert (saved_arm.n_joints, net.out_dim) == (2, 6)  # the actor's logits, read as Q-values
    # Resuming the same configuration continues from the checkpoint's state.
    again = ReachTraining(arm, config, out, resume=True, transfer_episodes=0)
    assert again.agent.rounds == 4 and again.agent.updates == training.agent.updates


def test_cli_trains_with_the_ppo_learner(tmp_path: Path) -> None:
    out = tmp_path / "cli"
    sets = ["--set", "envs_per_network=8", "--set", "minibatch=64", "--set", "max_steps=10"]
    args = ["reach", "train", "--learner", "ppo", "--joints", "2", "--width", "16"]
    args += ["--budget-episodes", "16", "--quiet", "--out", str(out), *sets]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert json.loads((out / "results.json").read_text())["learner"] == "ppo"
    bad = CliRunner().invoke(app, ["reach", "train", "--learner", "sac", "--out", str(out)])
    assert bad.exit_code == 2 and "sac" in bad.output and "Traceback" not in bad.output
