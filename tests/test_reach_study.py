"""Reaching study I end to end: run folder, resume (exact and after kill -9), policies."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from neuromanip.cli import app
from neuromanip.rl import DQNConfig, load_policy
from neuromanip.runs import load_checkpoint, read_jsonl
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.reach.training import ReachTraining

TINY_ARM = {"n_joints": 2, "max_steps": 20}
TINY_DQN = {"width": 16, "envs_per_network": 4, "batch_size": 16, "budget_episodes": 24}
TINY_SETS = [
    "--transfer-episodes",
    "2",
    "--set",
    "max_steps=20",
    "--set",
    "envs_per_network=4",
    "--set",
    "batch_size=16",
]


def tiny(out: Path, **kw: object) -> ReachTraining:
    return ReachTraining(
        ArmConfig(**TINY_ARM),
        DQNConfig(**TINY_DQN, networks=2),
        out,
        checkpoint_every_s=0,
        transfer_episodes=2,
        **kw,
    )


def test_training_writes_the_run_folder(tmp_path: Path) -> None:
    results = tiny(tmp_path / "run").run()
    run = tmp_path / "run"
    for name in ("config.json", "metrics.jsonl", "results.json", "checkpoint.safetensors"):
        assert (run / name).is_file(), name
    for ext in ("png", "svg"):
        assert (run / "figures" / f"learning_curve.{ext}").stat().st_size > 1000
    on_disk = json.loads((run / "results.json").read_text())
    assert on_disk == json.loads(json.dumps(results))
    for key in ("validated", "successes", "episodes_to_validate", "wall_s", "env_steps"):
        assert key in on_disk
    assert on_disk["required_successes"] == 279
    assert on_disk["env_steps"] == 2 * 24 * 20  # networks × episodes × steps
    assert len(read_jsonl(run / "metrics.jsonl")) == 6  # 24 episodes / 4 arms
    assert len(on_disk["mujoco_success_rate"]) == 2
    assert all(0.0 <= r <= 1.0 for r in on_disk["mujoco_success_rate"])


def test_load_policy_drives_the_gymnasium_env(tmp_path: Path) -> None:
    tiny(tmp_path / "run").run()
    policy = load_policy(tmp_path / "run")
    env = gym.make("neuromanip/ReachPlanar-v0", n_joints=2)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        action = policy(obs)
        assert env.action_space.contains(action)
        obs, *_ = env.step(action)


class Crash(Exception):
    """Raised by ``crash_at`` to stop a training mid-run."""


def crash_at(rounds: int) -> Callable[[ReachTraining], None]:
    """A progress callback that stops a training after ``rounds`` rounds."""

    def crash(training: ReachTraining) -> None:
        if training.agent.rounds == rounds:
            raise Crash

    return crash


def test_resume_after_a_crash_equals_an_uninterrupted_run(tmp_path: Path) -> None:
    tiny(tmp_path / "whole").run()
    with pytest.raises(Crash):
        tiny(tmp_path / "cut").run(progress=crash_at(4))
    tiny(tmp_path / "cut", resume=True).run()
    for m in range(2):
        a, _ = load_checkpoint(tmp_path / "whole" / "policies" / f"net{m}.safetensors")
        b, _ = load_checkpoint(tmp_path / "cut" / "policies" / f"net{m}.safetensors")
        for key in a:
            assert torch.equal(a[key], b[key]), key
    strip = [{k: v for k, v in r.items()} for r in read_jsonl(tmp_path / "whole" / "metrics.jsonl")]
    assert read_jsonl(tmp_path / "cut" / "metrics.jsonl") == strip


def test_a_training_written_before_a_knob_existed_resumes(tmp_path: Path) -> None:
    """A training whose config.json predates ``dqn.device`` resumes from its checkpoint
    while the knob keeps its default (the claim is checked against the dataclasses)."""
    with pytest.raises(Crash):
        tiny(tmp_path / "run").run(progress=crash_at(2))
    config_file = tmp_path / "run" / "config.json"
    saved = json.loads(config_file.read_text())
    del saved["dqn"]["device"]
    config_file.write_text(json.dumps(saved))
    training = tiny(tmp_path / "run", resume=True)
    assert training.folder.resumed and training.agent.rounds >= 1
    training.run()
    assert (tmp_path / "run" / "results.json").exists()


def test_kill_9_then_resume_completes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = [sys.executable, "-m", "neuromanip.cli", "reach", "train", "--joints", "2"]
    args += ["--width", "16", "--out", str(out), "--budget-episodes", "400", "--quiet"]
    args += ["--checkpoint-every-s", "0", *TINY_SETS]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while not (out / "checkpoint.safetensors").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    _, meta = load_checkpoint(out / "checkpoint.safetensors")
    assert 0 < meta["agent"]["rounds"] < 100
    done = subprocess.run([*args, "--resume"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    results = json.loads((out / "results.json").read_text())
    assert results["env_steps"] == 400 * 20
    assert [r["round"] for r in read_jsonl(out / "metrics.jsonl")] == list(range(1, 101))


def test_cli_bad_input_is_one_line(tmp_path: Path) -> None:
    runner = CliRunner()
    cases = [
        (["--joints", "9"], "--joints: 9"),
        (["--width", "50"], "--width: 50"),
        (["--budget-episodes", "0"], "--budget-episodes: 0"),
        (["--set", "gama=0.9"], "unknown key 'gama'"),
    ]
    for extra, message in cases:
        result = runner.invoke(app, ["reach", "train", "--out", str(tmp_path / "x"), *extra])
        assert result.exit_code == 2
        assert message in result.output
        assert "Traceback" not in result.output
    assert not (tmp_path / "x").exists()


def test_cli_protects_existing_runs_and_rejects_foreign_checkpoints(tmp_path: Path) -> None:
    out = tmp_path / "run"
    tiny_cli = ["reach", "train", "--joints", "2", "--width", "16", "--out", str(out)]
    tiny_cli += ["--budget-episodes", "8", "--quiet", *TINY_SETS]
    runner = CliRunner()
    assert runner.invoke(app, tiny_cli).exit_code == 0
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    again = runner.invoke(app, tiny_cli)
    assert again.exit_code == 2 and "already holds a finished run" in again.output
    (out / "checkpoint.safetensors").write_bytes(b"\x00" * 64)
    before[out / "checkpoint.safetensors"] = b"\x00" * 64
    foreign = runner.invoke(app, [*tiny_cli, "--resume"])
    assert foreign.exit_code == 2 and "not a readable safetensors" in foreign.output
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_policy_file_of_another_kind_is_refused(tmp_path: Path) -> None:
    from neuromanip.errors import UserError
    from neuromanip.runs import save_checkpoint

    save_checkpoint(tmp_path / "p.safetensors", {"w": torch.zeros(1)}, {}, kind="other")
    with pytest.raises(UserError, match="expected 'reach-policy'"):
        load_policy(tmp_path / "p.safetensors")
    assert np.isfinite(0.0)


@pytest.mark.slow
@pytest.mark.parametrize("joints", [2, 3, 4])
def test_a_width_48_network_passes_validation(tmp_path: Path, joints: int) -> None:
    """The issue's acceptance run (minutes each): `neuromanip reach train` passes."""
    result = CliRunner().invoke(
        app,
        ["reach", "train", "--joints", str(joints), "--out", str(tmp_path / "r"), "--quiet"],
    )
    assert result.exit_code == 0, result.output
    results = json.loads((tmp_path / "r" / "results.json").read_text())
    assert results["validated"] == [True]
    assert results["successes"][0] >= 279


def test_scales_are_what_reproduce_ran() -> None:
    """ReachStudyConfig.smoke/quick/paper equal reproduce's old reach scales."""
    from neuromanip.studies.reach import ReachStudyConfig

    smoke = ReachStudyConfig.smoke()
    assert (smoke.joints, smoke.width, smoke.networks) == ((2, 3), 16, 1)
    assert smoke.transfer_episodes == 2
    assert smoke.arm_config(2) == ArmConfig(n_joints=2, max_steps=20)
    assert smoke.dqn_config() == DQNConfig(
        width=16, networks=1, seed=0, envs_per_network=4, batch_size=16, budget_episodes=16
    )
    quick, paper = ReachStudyConfig.quick(), ReachStudyConfig.paper()
    assert quick.dqn_config() == DQNConfig(width=48, networks=1, seed=0)
    assert (quick.joints, quick.transfer_episodes) == ((2, 3, 4), 100)
    assert paper.dqn_config() == DQNConfig(width=48, networks=20, seed=0)
    assert (paper.joints, paper.transfer_episodes) == ((2, 3, 4), 300)


def test_study_run_trains_every_arm_and_refuses_another_config(tmp_path: Path) -> None:
    from neuromanip.errors import UserError
    from neuromanip.studies.reach import ReachStudyConfig, run

    config = dataclasses.replace(ReachStudyConfig.smoke(), transfer_episodes=0)
    results = run(config, tmp_path / "s")
    assert json.loads((tmp_path / "s" / "results.json").read_text()) == results
    for n in (2, 3):
        arm = json.loads((tmp_path / "s" / f"n{n}_w16_s0" / "results.json").read_text())
        assert results[f"reach_n{n}_validated_fraction"] == arm["validated_fraction"]
    assert (
        run(config, tmp_path / "s", resume=True)["reach_n2_successes_min"]
        == (results["reach_n2_successes_min"])
    )
    with pytest.raises(UserError, match=r"differs in width \(16 there, 32 now\)"):
        run(dataclasses.replace(config, width=32), tmp_path / "s", resume=True)


def test_cli_scale_runs_the_reproduce_arm(tmp_path: Path) -> None:
    """`reach train --scale smoke --joints 2` is the smoke scale's 2-joint piece."""
    out = tmp_path / "r"
    args = ["reach", "train", "--scale", "smoke", "--joints", "2", "--out", str(out)]
    result = CliRunner().invoke(app, [*args, "--quiet", "--transfer-episodes", "0"])
    assert result.exit_code == 0, result.output
    saved = json.loads((out / "config.json").read_text())
    assert saved["dqn"]["budget_episodes"] == 16 and saved["arm"]["max_steps"] == 20


def frozen(out: Path, success_reward: float, **dqn: object) -> ReachTraining:
    """A 2-joint training whose network cannot move (step size 1e-30: Adam's steps are
    below float32 resolution), so each validation is the same policy on fresh goals; the
    pass mark ``success_reward`` is set where the first draws land near 279 of 300."""
    arm = ArmConfig(**TINY_ARM, success_reward=success_reward)
    config = DQNConfig(**{**TINY_DQN, "learning_rate": 1e-30, "validate_every": 1, **dqn})
    return ReachTraining(arm, config, out, checkpoint_every_s=1e9, transfer_episodes=0)


def test_a_pass_counts_only_when_fresh_goals_confirm_it(tmp_path: Path) -> None:
    """At r̄ = 0.197 the first validation scores 281 (a pass) and its confirmation on 300
    goals never used before 277 (no pass); no later validation passes: training goes on to
    the budget and the network is not counted. At r̄ = 0.194 both pass (286 and 282)."""
    lucky = frozen(tmp_path / "lucky", 0.197).run()
    assert lucky["validated"] == [True] and lucky["successes"] == [281]
    assert lucky["episodes_to_validate"] == [4]
    assert lucky["confirmed"] == [False] and lucky["passed"] == [False]
    assert lucky["confirmation_attempts"] == [1]
    assert lucky["best_confirmation_successes"] == [277]
    assert lucky["episodes_to_confirm"] == [None] and lucky["mean_episodes_to_confirm"] is None
    assert lucky["env_steps_per_network"] == 24 * 20  # the whole budget was spent
    solid = frozen(tmp_path / "solid", 0.194).run()
    assert solid["confirmed"] == [True] and solid["passed"] == [True]
    assert solid["confirmation_successes"] == [282]
    assert solid["successes_at_confirmation"] == [286]
    assert solid["episodes_to_confirm"] == [4] == solid["episodes_to_validate"]
    assert solid["env_steps_per_network"] == 4 * 20  # stopped at the confirmed pass
    paper_rule = frozen(tmp_path / "paper", 0.197, confirm_pass=False).run()
    assert paper_rule["passed"] == [True] and paper_rule["confirmed"] == [False]
    assert paper_rule["confirmation_attempts"] == [0]
    assert paper_rule["env_steps_per_network"] == 4 * 20


def test_a_network_that_passed_leaves_the_batch(tmp_path: Path) -> None:
    """Two frozen networks at r̄ = 0.194: network 0 passes (confirmed) at the first
    validation and leaves the batch; network 1 passes at the second. The env steps count
    network 0's 20 steps per arm and network 1's 40 (with every network to the end: 40
    each), and the policy saved for network 0 is the one that passed."""
    training = frozen(tmp_path / "two", 0.194, networks=2)
    results = training.run()
    assert results["passed"] == [True, True] and results["episodes_to_confirm"] == [4, 8]
    assert training.agent.members == [1] and training.agent.retired_steps == {0: 20}
    assert results["env_steps"] == (20 + 40) * TINY_DQN["envs_per_network"]
    metrics = read_jsonl(tmp_path / "two" / "metrics.jsonl")
    assert [r["validation_successes"][0] for r in metrics] == [286, None]
    # stopped after network 0 left and resumed from the checkpoint: the same run
    cut = frozen(tmp_path / "cut", 0.194, networks=2)
    cut.checkpoint_every_s = 0.0
    with pytest.raises(Crash):
        cut.run(progress=crash_at(2))
    again = ReachTraining(
        cut.arm, cut.dqn, tmp_path / "cut", resume=True, checkpoint_every_s=0.0,
        transfer_episodes=0,
    )  # fmt: skip
    assert again.agent.members == [1]
    resumed = again.run()
    for key in ("passed", "episodes_to_confirm", "successes", "env_steps"):
        assert resumed[key] == results[key], key
    kept = frozen(tmp_path / "kept", 0.194, networks=2, retire_passed=False).run()
    assert kept["env_steps"] == 2 * 40 * TINY_DQN["envs_per_network"]
    assert kept["successes"] == results["successes"]
