"""Reaching study II (pruning) end to end, resume, bad input; greedy episode sampling."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from neuromanip.analysis import record_activations
from neuromanip.analysis.sampling import record_policy_activations, sample_episode_observations
from neuromanip.cli import app
from neuromanip.errors import UserError
from neuromanip.nets import MLPEnsemble
from neuromanip.rl import DQNConfig
from neuromanip.rl.policy import save_policy
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.prune import PruneConfig, PruneStudy, networks_at_scale

TINY_ARM = ArmConfig(n_joints=2, max_steps=20)
TINY_DQN = DQNConfig(
    width=16,
    networks=2,
    envs_per_network=4,
    batch_size=16,
    buffer_size=2000,
    budget_episodes=16,
    seed=5,  # network 1 then has a greedy policy that depends on its input
)
# τ = 0 (only silent neurons go), two steps, a sweep over {0, 0.5}, one layer removal;
# the barely trained networks never validate, so include_unvalidated prunes them anyway.
TINY_PRUNE = PruneConfig(
    tau=0.0,
    steps=2,
    sample_episodes=20,
    analysis_episodes=10,
    retrain_budget_episodes=8,
    sweep_tau=True,
    sweep_taus=(0.0, 0.5),
    max_layer_removals=1,
    include_unvalidated=True,
)


def tiny_study(out: Path, prune: PruneConfig = TINY_PRUNE, **kw: Any) -> PruneStudy:
    return PruneStudy(TINY_ARM, TINY_DQN, prune, out, checkpoint_every_s=0.0, **kw)


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("prune") / "study"
    return out, tiny_study(out).run()


def test_results_keys_are_present_and_consistent(finished: tuple[Path, dict[str, Any]]) -> None:
    out, results = finished
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk == json.loads(json.dumps(results))
    for key in (
        "initial_total_neurons",
        "final_total_neurons",
        "final_validated",
        "steps",
        "paper_pruned_shape_512",
        "paper_initial_total_neurons_48",
        "layers_removed",
        "layers_removed_validated",
        "sweep",
    ):
        assert key in on_disk, key
    assert on_disk["initial_total_neurons"] == 6 * 16
    assert on_disk["initial_total_neurons_with_io"] == 6 * 16 + 6 + 6
    assert on_disk["paper_pruned_shape_512"] == [51.6, 21.0, 15.9, 12.6, 10.2, 16.7]
    assert on_disk["networks_pruned"] == [0, 1]
    # Nothing validated in 16 episodes: the results say so.
    assert on_disk["networks_validated"] == 0
    assert on_disk["pruned_unvalidated"] == [0, 1]
    assert "never passed validation" in on_disk["note"]
    assert len(on_disk["steps"]) == 2
    for step in on_disk["steps"]:
        for key in (
            "neurons_per_layer",
            "total_neurons",
            "accuracy_after_reduction",
            "episodes_to_revalidate",
            "validated",
        ):
            assert key in step, key
        assert step["total_neurons"] == pytest.approx(sum(step["neurons_per_layer"]))
        rows = step["networks"]
        assert len(rows) == 2
        for k, value in enumerate(step["neurons_per_layer"]):
            assert value == pytest.approx(np.mean([r["neurons_per_layer"][k] for r in rows]))
        for row in rows:
            assert row["total_neurons"] == sum(row["neurons_per_layer"])
            # τ = 0 removes only silent neurons: the validation test cannot tell.
            assert row["accuracy_after_reduction"] == row["accuracy_before_reduction"]
            assert row["final_reward_after_reduction"] == pytest.approx(
                row["final_reward_before_reduction"], rel=1e-9
            )
            assert all(
                a <= b for a, b in zip(row["neurons_per_layer"], row["neurons_before"], strict=True)
            )
            # Silent neurons are the ones that go (at least one per layer stays).
            for a, b, s in zip(
                row["neurons_per_layer"], row["neurons_before"], row["silent_neurons"], strict=True
            ):
                assert a == max(1, b - s)
    # Step 2 starts from what step 1 ended with.
    for first, second in zip(
        on_disk["steps"][0]["networks"], on_disk["steps"][1]["networks"], strict=True
    ):
        assert second["neurons_before"] == first["neurons_per_layer"]
    assert on_disk["final_total_neurons"] == on_disk["steps"][-1]["total_neurons"]
    assert on_disk["final_validated"] == int(on_disk["steps"][-1]["validated"] == 1.0)
    # The sweep's τ = 0 row is the first step; τ = 0.5 merges more.
    taus = [row["tau"] for row in on_disk["sweep"]]
    assert taus == [0.0, 0.5]
    assert on_disk["sweep"][0]["networks"] == on_disk["steps"][0]["networks"]
    # τ = 0: exactly the silent neurons go, and the paired accuracy does not change.
    zero = on_disk["sweep"][0]
    assert zero["neurons_removed"] == zero["silent_neurons"] > 0
    assert zero["accuracy_change"] == 0.0
    spent = [r["episodes_retrained"] for r in zero["networks"]]
    assert zero["episodes_retrained"] == np.mean(spent)
    assert on_disk["sweep"][1]["neurons_removed"] > on_disk["sweep"][1]["silent_neurons"]
    assert on_disk["sweep"][1]["total_neurons"] < on_disk["sweep"][0]["total_neurons"]
    merged = on_disk["sweep"][1]["networks"]
    assert any(
        r["final_reward_after_reduction"] != r["final_reward_before_reduction"] for r in merged
    )
    # Layer removal: one fold tried per network (they are pruned although unvalidated).
    assert len(on_disk["layer_removal_attempts"]) == 2
    for attempt in on_disk["layer_removal_attempts"]:
        assert len(attempt["neurons_per_layer"]) == 5
        assert 0 <= attempt["folded_layer"] < 6
    assert on_disk["layers_removed_per_network"] == [
        int(a["validated"]) for a in on_disk["layer_removal_attempts"]
    ]
    for stem in (
        "fig2_distance_densities",
        "fig3_cluster_dendrograms",
        "fig4a_tau_sweep",
        "fig4b_reduction_steps",
    ):
        for ext in ("png", "svg"):
            assert (out / "figures" / f"{stem}.{ext}").stat().st_size > 1000, stem
    assert on_disk["distance_mean_random"] > 0
    assert len(on_disk["distance_layer_mean_pruned"]) == 6


def test_resume_reuses_finished_parts_and_continues_interrupted_ones(
    finished: tuple[Path, dict[str, Any]],
) -> None:
    out, results = finished
    stamps = {p: p.stat().st_mtime_ns for p in (out / "steps").iterdir()}
    again = tiny_study(out, resume=True)
    second = again.run(figures=False)
    assert again.trainings_run == 0
    assert {p: p.stat().st_mtime_ns for p in (out / "steps").iterdir()} == stamps
    strip = ("wall_s", "trainings_run")
    assert {k: v for k, v in second.items() if k not in strip} == {
        k: v for k, v in json.loads(json.dumps(results)).items() if k not in strip
    }
    # Interrupt a retraining after its checkpoint: drop its finished record and results.
    record = json.loads((out / "steps" / "net1_step1.json").read_text())
    assert not record["passed_without_retraining"]
    (out / "steps" / "net1_step1.json").unlink()
    (out / "retrain" / "net1_step1" / "results.json").unlink()
    third = tiny_study(out, resume=True)
    resumed = third.run(figures=False)
    assert third.trainings_run == 1
    redone = json.loads((out / "steps" / "net1_step1.json").read_text())
    assert {k: v for k, v in redone.items() if k != "retrain_s"} == {
        k: v for k, v in record.items() if k != "retrain_s"
    }
    assert resumed["steps"][1]["total_neurons"] == results["steps"][1]["total_neurons"]


def test_unvalidated_networks_are_not_pruned_by_default(tmp_path: Path) -> None:
    prune = PruneConfig(tau=0.2, steps=1, sample_episodes=5, analysis_episodes=5)
    results = tiny_study(tmp_path / "s", prune).run()
    assert results["networks_validated"] == 0
    assert results["networks_pruned"] == []
    assert results["steps"] == []
    assert results["final_total_neurons"] is None
    assert results["final_validated"] == 0
    assert "none was pruned" in results["note"]
    assert (tmp_path / "s" / "figures" / "fig2_distance_densities.png").is_file()


def test_existing_study_needs_resume_and_the_same_options(tmp_path: Path) -> None:
    prune = PruneConfig(steps=1, sample_episodes=5, analysis_episodes=5)
    out = tmp_path / "s"
    PruneStudy(TINY_ARM, TINY_DQN, prune, out)
    with pytest.raises(UserError, match="already holds an unfinished pruning study"):
        PruneStudy(TINY_ARM, TINY_DQN, prune, out)
    differs = r"differs in prune\.analysis_episodes .*prune\.steps \(1 there, 2 now\)"
    with pytest.raises(UserError, match=differs):
        PruneStudy(TINY_ARM, TINY_DQN, PruneConfig(steps=2), out, resume=True)
    # The τ sweep only adds jobs: --resume --sweep-tau may add it, nothing else may change.
    swept = dataclasses.replace(prune, sweep_tau=True, sweep_taus=(0.0, 0.1))
    with pytest.raises(UserError, match="already holds an unfinished pruning study"):
        PruneStudy(TINY_ARM, TINY_DQN, swept, out)
    with pytest.raises(UserError, match="differs in"):
        PruneStudy(TINY_ARM, TINY_DQN, dataclasses.replace(swept, steps=2), out, resume=True)
    assert json.loads((out / "study.json").read_text())["prune"]["sweep_tau"] is False
    PruneStudy(TINY_ARM, TINY_DQN, swept, out, resume=True)
    saved = json.loads((out / "study.json").read_text())["prune"]
    assert (saved["sweep_tau"], saved["sweep_taus"]) == (True, [0.0, 0.1])
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "file.txt").write_text("x")
    with pytest.raises(UserError, match="not empty"):
        PruneStudy(TINY_ARM, TINY_DQN, prune, tmp_path / "other")


def test_cli_bad_input_is_one_line(tmp_path: Path) -> None:
    runner = CliRunner()
    cases = [
        (["--tau", "1.5"], "tau=1.5 is outside the allowed range [0.0, 1.0]"),
        (["--tau", "-0.1"], "tau=-0.1 is outside"),
        (["--steps", "0"], "steps=0 is outside the allowed range [1, 20]"),
        (["--sample-episodes", "0"], "sample_episodes=0 is outside"),
        (["--retrain-budget-episodes", "0"], "retrain_budget_episodes=0 is outside"),
        (["--width", "50"], "--width: 50"),
        (["--set", "sweep_taus=[0.1,2]"], "sweep_taus=2.0 is outside the allowed range"),
        (["--set", "tau=abc"], "tau='abc' is not a number"),
        (["--set", "tua=0.1"], "unknown key 'tua'"),
        (["--scale", "huge"], "--scale"),
        (["--trained", str(tmp_path / "none")], "--trained: "),
    ]
    for extra, message in cases:
        result = runner.invoke(app, ["reach", "prune", "--out", str(tmp_path / "x"), *extra])
        assert result.exit_code == 2, (extra, result.output)
        assert message in result.output, (extra, result.output)
        if extra[0] != "--scale":  # typer's own error for a choice: a box of lines
            assert result.output.count("\n") == 1
        assert "Traceback" not in result.output
    assert not (tmp_path / "x").exists()


def test_scales_are_what_reproduce_ran() -> None:
    """PruneConfig.smoke/quick/paper and their networks equal reproduce's old scales."""
    old = {
        "quick": {
            "steps": 3,
            "sample_episodes": 300,
            "analysis_episodes": 100,
            "retrain_budget_episodes": 4000,
            "sweep_tau": True,
            "sweep_taus": (0.0, 0.2, 0.4),
            "max_layer_removals": 1,
        },
        "paper": {"sweep_tau": True},
        "smoke": {
            "steps": 1,
            "sample_episodes": 4,
            "analysis_episodes": 4,
            "retrain_budget_episodes": 8,
            "sweep_tau": True,
            "sweep_taus": (0.0, 0.2),
            "max_layer_removals": 1,
            "include_unvalidated": True,
        },
    }
    for scale, fields in old.items():
        assert getattr(PruneConfig, scale)() == PruneConfig(**fields)
    smoke = networks_at_scale("smoke")
    assert smoke.arm_config(3) == ArmConfig(n_joints=3, max_steps=20)
    assert smoke.dqn_config() == DQNConfig(
        width=16, networks=1, seed=0, envs_per_network=4, batch_size=16, budget_episodes=16
    )
    assert networks_at_scale("paper").dqn_config() == DQNConfig(width=48, networks=20, seed=0)


# -- greedy episode sampling ---------------------------------------------------------------
def constant_policy(members: int, n_joints: int, choice: list[int]) -> MLPEnsemble:
    """A network whose Q-values ignore the input: joint j always picks ``choice[j]``."""
    net = MLPEnsemble(2 * n_joints + 2, [4, 3], 3 * n_joints, seeds=list(range(members)))
    with torch.no_grad():
        net.weight(2).zero_()
        bias = torch.zeros(3 * n_joints)
        for j, c in enumerate(choice):
            bias[3 * j + c] = 1.0
        net.bias(2)[:] = bias
    return net


def test_holding_policy_keeps_every_observation_of_an_episode() -> None:
    arm = ArmConfig(n_joints=2, max_steps=7)
    net = constant_policy(2, 2, [1, 1])  # hold both joints
    obs = sample_episode_observations(net, episodes=5, seed=3, arm=arm)
    assert obs.shape == (2, 5, 7, 6) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs, np.repeat(obs[:, :, :1], 7, axis=2))
    # Eq. 1 layout: sin² + cos² = 1 per joint; start angles within the 0.1 rad noise.
    np.testing.assert_allclose(obs[..., 0] ** 2 + obs[..., 1] ** 2, 1.0, rtol=1e-6)
    assert np.abs(np.arcsin(obs[..., 0])).max() <= arm.start_noise_rad + 1e-6
    # Members draw different goals; member= gives that member's episodes alone.
    assert not np.array_equal(obs[0, :, 0, 4:], obs[1, :, 0, 4:])
    one = sample_episode_observations(net, episodes=5, seed=3, arm=arm, member=1)
    np.testing.assert_array_equal(one, obs[1])


def test_moving_policy_turns_the_first_joint_and_activations_match(tmp_path: Path) -> None:
    arm = ArmConfig(n_joints=2, max_steps=12)
    net = constant_policy(1, 2, [2, 1])  # joint 1 forward, joint 2 hold
    obs = sample_episode_observations(net, 2, episodes=4, seed=0, arm=arm, member=0)
    angle = np.arctan2(obs[..., 0], obs[..., 1])
    assert (np.diff(angle, axis=1) > 0).all()  # joint 1 turns every step
    np.testing.assert_allclose(obs[..., 2:], obs[:, :1, 2:].repeat(12, axis=1), atol=1e-6)
    # From a policy file, the same episodes and the activations record_activations gives.
    save_policy(tmp_path / "p.safetensors", net.state_dict(), arm)
    layers = record_policy_activations(tmp_path / "p.safetensors", episodes=4, seed=0)
    expected = record_activations(net, obs)
    assert [a.shape for a in layers] == [(1, 4, 12, 4), (1, 4, 12, 3)]
    for got, want in zip(layers, expected, strict=True):
        np.testing.assert_array_equal(got, want)


def test_record_activations_issue_form_rolls_out_the_policy(tmp_path: Path) -> None:
    """record_activations(policy_or_checkpoint, env_id, episodes, seed), the issue's form."""
    arm = ArmConfig(n_joints=2, max_steps=9)
    net = constant_policy(2, 2, [2, 0])
    save_policy(tmp_path / "p.safetensors", net.state_dict(), arm)
    obs = sample_episode_observations(net, episodes=3, seed=7, arm=arm)
    expected = record_activations(net, obs)
    from_file = record_activations(tmp_path / "p.safetensors", "neuromanip/ReachPlanar-v0", 3, 7)
    assert [a.shape for a in from_file] == [(2, 3, 9, 4), (2, 3, 9, 3)]
    for got, want in zip(from_file, expected, strict=True):
        np.testing.assert_array_equal(got, want)
    # A policy file with given observations, and one member of the rolled-out form.
    again = record_activations(str(tmp_path / "p.safetensors"), obs)
    for got, want in zip(again, expected, strict=True):
        np.testing.assert_array_equal(got, want)
    one = record_activations(
        tmp_path / "p.safetensors", "neuromanip/ReachPlanar-v0", 3, 7, members=[1]
    )
    np.testing.assert_array_equal(one[1], expected[1][1:])
    with pytest.raises(UserError, match="episodes and seed belong to the env_id form"):
        record_activations(net, obs, 3, 7)
    with pytest.raises(UserError, match=r"member ids \[4\] out of range"):
        record_activations(net, "neuromanip/ReachPlanar-v0", 1, 0, members=[4])
    with pytest.raises(UserError, match="not a registered"):
        record_activations(net, "nope/Nothing-v0", 1, 0)


def test_gymnasium_path_runs_another_registered_id() -> None:
    env_id = "neuromanip-test/ReachPlanarGym-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point="neuromanip.envs.reach:ReachPlanarEnv")
    arm = ArmConfig(n_joints=2, max_steps=5)
    net = constant_policy(2, 2, [1, 1])
    layers = record_policy_activations(net, env_id, episodes=3, seed=1, arm=arm, member=1)
    assert [a.shape for a in layers] == [(1, 3, 5, 4), (1, 3, 5, 3)]
    np.testing.assert_array_equal(layers[0], np.repeat(layers[0][:, :, :1], 5, axis=2))


def test_sampling_bad_input() -> None:
    net = constant_policy(1, 2, [1, 1])
    with pytest.raises(UserError, match="episodes"):
        sample_episode_observations(net, episodes=0)
    with pytest.raises(UserError, match="member 3 out of range"):
        sample_episode_observations(net, episodes=1, member=3)
    with pytest.raises(UserError, match="does not fit a 3-joint arm"):
        sample_episode_observations(net, 3, episodes=1)
    with pytest.raises(UserError, match="not a registered"):
        record_policy_activations(net, "nope/Nothing-v0", episodes=1)


def test_the_max_distance_choices_are_the_analysis_readings() -> None:
    """The command's --max-distance choices, the config's Literal and the analysis's
    READINGS are one list."""
    import typing

    from neuromanip.analysis.clustering import READINGS
    from neuromanip.cli.reach_prune import MaxDistance
    from neuromanip.studies.prune.config import PruneConfig

    hints = typing.get_type_hints(PruneConfig)
    assert tuple(typing.get_args(hints["max_distance"])) == READINGS
    assert tuple(m.value for m in MaxDistance) == READINGS


def test_a_study_prunes_the_networks_of_another_training(
    finished: tuple[Path, dict[str, Any]], tmp_path: Path
) -> None:
    """``trained=`` adopts a finished training of the same arm and networks (no training
    of its own), and refuses one of another configuration in one line, writing nothing."""
    source = finished[0] / "train"
    one_step = dataclasses.replace(
        TINY_PRUNE, steps=1, sweep_tau=False, max_layer_removals=0, max_distance="network"
    )
    study = tiny_study(tmp_path / "adopted", one_step, trained=source)
    results = study.run(figures=False)
    assert json.loads((tmp_path / "adopted" / "train" / "results.json").read_text()) == (
        json.loads((source / "results.json").read_text())
    )
    assert results["trained_episodes_to_validate"] == finished[1]["trained_episodes_to_validate"]
    assert study.trainings_run == sum(  # only the retrainings of the one step
        1 for r in results["steps"][0]["networks"] if not r["passed_without_retraining"]
    )
    other = dataclasses.replace(TINY_DQN, seed=6)
    with pytest.raises(UserError, match=r"--trained: .* differs in dqn.seed \(5 there, 6 now\)"):
        PruneStudy(TINY_ARM, other, one_step, tmp_path / "refused", trained=source)
    assert not (tmp_path / "refused").exists()


def test_a_training_that_predates_a_knob_is_lent_when_the_knob_keeps_its_default(
    finished: tuple[Path, dict[str, Any]], tmp_path: Path
) -> None:
    """A training written before ``dqn.device`` existed (the field absent from its
    config.json) still lends its networks: absent means the default."""
    import shutil

    from neuromanip.studies.reach.training import adoption_problem

    source = tmp_path / "old"
    shutil.copytree(finished[0] / "train", source)
    config = json.loads((source / "config.json").read_text())
    del config["dqn"]["device"]
    (source / "config.json").write_text(json.dumps(config))
    assert adoption_problem(source, TINY_ARM, TINY_DQN) is None
    other = dataclasses.replace(TINY_DQN, seed=6)
    assert "dqn.seed (5 there, 6 now)" in str(adoption_problem(source, TINY_ARM, other))
