"""Reaching study I (Feldotto et al. 2022, sections 3-5): train DQN networks on the
planar arm until they pass the paper's validation test, with checkpoints and resume.

Run folder layout::

    config.json          resolved ArmConfig and DQNConfig
    metrics.jsonl        one line per training round (and validation results)
    checkpoint.safetensors  full training state (weights, Adam, replay, RNG), atomic
    policies/net{m}.safetensors  each network's final (or first validated) weights
    results.json         headline numbers (flat keys)
    figures/learning_curve.{png,svg}
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from neuromanip.errors import UserError
from neuromanip.rl.dqn import DQNConfig, EnsembleDQN
from neuromanip.rl.policy import save_policy
from neuromanip.rl.validation import VALIDATION_EPISODES, required_successes
from neuromanip.run_folder import RunFolder
from neuromanip.runs import (
    load_checkpoint,
    read_jsonl,
    save_checkpoint,
    to_jsonable,
    truncate_jsonl,
)
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.reach.figures import learning_curve

CHECKPOINT_KIND = "dqn-ensemble"


@dataclasses.dataclass
class MemberRecord:
    """What is known of one network: when it passed and with how many successes."""

    validated: bool = False
    successes: int = 0
    episodes_to_validate: int | None = None
    test_successes: int | None = None
    best_successes: int = 0


class ReachTraining:
    """Drives an ``EnsembleDQN`` to validation, writing the run folder as it goes."""

    def __init__(
        self,
        arm: ArmConfig,
        dqn: DQNConfig,
        out_dir: str | Path,
        *,
        resume: bool = False,
        checkpoint_every_s: float = 30.0,
        transfer_episodes: int = 100,
        initial_state: dict[str, torch.Tensor] | None = None,
        force: bool = False,
    ) -> None:
        """``resume`` continues the run in ``out_dir`` (same configuration) from its last
        checkpoint; ``force`` starts a finished or unfinished run there afresh."""
        self.arm = arm
        self.dqn = dqn
        self.out = Path(out_dir)
        self.checkpoint_every_s = checkpoint_every_s
        self.transfer_episodes = transfer_episodes
        self.agent = EnsembleDQN(arm, dqn, initial_state=initial_state)
        self.records = [MemberRecord() for _ in range(dqn.networks)]
        self.passed_states: dict[int, dict[str, torch.Tensor]] = {}
        self.wall_before_s = 0.0
        self.folder = RunFolder(self.out, self.config_json, resume=resume, force=force)
        if self.folder.resumed and self.checkpoint_path.exists():
            self._load_checkpoint()

    # -- run folder -----------------------------------------------------------------------
    @property
    def config_json(self) -> dict[str, Any]:
        """The resolved configuration as written to config.json."""
        return {"arm": to_jsonable(self.arm), "dqn": to_jsonable(self.dqn)}

    @property
    def checkpoint_path(self) -> Path:
        """Path of the training checkpoint."""
        return self.out / "checkpoint.safetensors"

    def _load_checkpoint(self) -> None:
        tensors, meta = load_checkpoint(self.checkpoint_path, kind=CHECKPOINT_KIND)
        try:
            self.agent.load_state(tensors, meta["agent"])
        except (KeyError, RuntimeError, ValueError) as exc:
            raise UserError(
                f"checkpoint: {str(self.checkpoint_path)!r} does not match this run ({exc})"
            ) from None
        self.records = [MemberRecord(**r) for r in meta["records"]]
        for m in range(self.dqn.networks):
            prefix = f"passed.{m}."
            state = {k[len(prefix) :]: v for k, v in tensors.items() if k.startswith(prefix)}
            if state:
                self.passed_states[m] = state
        self.wall_before_s = float(meta["wall_s"])
        truncate_jsonl(self.out / "metrics.jsonl", int(meta["metric_lines"]))

    def _save_checkpoint(self, wall_s: float) -> None:
        tensors = self.agent.state_tensors()
        for m, state in self.passed_states.items():
            for k, v in state.items():
                tensors[f"passed.{m}.{k}"] = v
        meta = {
            "agent": self.agent.state_meta(),
            "records": [dataclasses.asdict(r) for r in self.records],
            "wall_s": wall_s,
            "metric_lines": len(read_jsonl(self.out / "metrics.jsonl")),
        }
        save_checkpoint(self.checkpoint_path, tensors, meta, kind=CHECKPOINT_KIND)

    # -- training -------------------------------------------------------------------------
    @property
    def episodes_per_network(self) -> int:
        """Training episodes each network has run so far."""
        return self.agent.rounds * self.dqn.envs_per_network

    def done(self) -> bool:
        """All networks validated, or the episode budget spent."""
        all_passed = all(r.validated for r in self.records)
        return all_passed or self.episodes_per_network >= self.dqn.budget_episodes

    def _validate(self) -> list[int]:
        successes = self.agent.validate()
        test = None
        for m, (record, k) in enumerate(zip(self.records, successes, strict=True)):
            record.best_successes = max(record.best_successes, int(k))
            if record.validated or not self.agent.passes(int(k)):
                continue
            if test is None:  # a held-out test on fresh goals, reported beside the pass
                test = self.agent.final_rewards(stream=2, index=0) >= self.arm.success_reward
            record.validated = True
            record.successes = int(k)
            record.episodes_to_validate = self.episodes_per_network
            record.test_successes = int(test[m].sum())
            self.passed_states[m] = self.agent.online.member_state(m)
        return [int(k) for k in successes]

    def run(self, progress: Any | None = None) -> dict[str, Any]:
        """Train until done; returns the results (also written to results.json)."""
        torch.set_num_threads(self.dqn.torch_threads)
        start = time.perf_counter()
        last_checkpoint = start
        while not self.done():
            stats = self.agent.run_round()
            record: dict[str, Any] = {
                "round": self.agent.rounds,
                "episodes": self.episodes_per_network,
                "temperature": self.agent.temperature(),
                "loss": self.agent.last_loss,
                **stats,
            }
            if self.agent.rounds % self.dqn.validate_every == 0:
                record["validation_successes"] = self._validate()
            self.folder.metric(record)  # a NaN loss (no update yet) as null
            if progress is not None:
                progress(self)
            now = time.perf_counter()
            if now - last_checkpoint >= self.checkpoint_every_s:
                self._save_checkpoint(self.wall_before_s + now - start)
                last_checkpoint = now
        wall_s = self.wall_before_s + time.perf_counter() - start
        self._save_checkpoint(wall_s)
        return self.finish(wall_s)

    def finish(self, wall_s: float) -> dict[str, Any]:
        """Write policies, results.json and figures."""
        for m in range(self.dqn.networks):
            state = self.passed_states.get(m, self.agent.online.member_state(m))
            save_policy(self.out / "policies" / f"net{m}.safetensors", state, self.arm)
        for record in self.records:
            if not record.validated:
                record.successes = record.best_successes
        episodes = [r.episodes_to_validate for r in self.records]
        passed_eps = [e for e in episodes if e is not None]
        results: dict[str, Any] = {
            "n_joints": self.arm.n_joints,
            "width": self.dqn.width,
            "networks": self.dqn.networks,
            "validation_episodes": VALIDATION_EPISODES,
            "required_successes": required_successes(),
            "validated": [r.validated for r in self.records],
            "successes": [r.successes for r in self.records],
            "test_successes": [r.test_successes for r in self.records],
            "episodes_to_validate": episodes,
            "validated_fraction": float(np.mean([r.validated for r in self.records])),
            "mean_episodes_to_validate": float(np.mean(passed_eps)) if passed_eps else None,
            "wall_s": wall_s,
            "env_steps": self.agent.steps_per_arm * self.dqn.envs_per_network * self.dqn.networks,
            "env_steps_per_network": self.agent.steps_per_arm * self.dqn.envs_per_network,
            "gradient_steps": self.agent.updates,
        }
        results.update(self._transfer())
        written = self.folder.write_results(results)
        learning_curve(
            self.folder.metrics(),
            self.folder.figures / "learning_curve",
            n_joints=self.arm.n_joints,
            width=self.dqn.width,
            validation_episodes=VALIDATION_EPISODES,
            required_successes=required_successes(),
        )
        return written

    def _transfer(self) -> dict[str, Any]:
        """Each network's greedy policy on the fast arm and on the MuJoCo arm, same goals."""
        if self.transfer_episodes <= 0:
            return {}
        from neuromanip.envs.reach import ReachPlanarEnv
        from neuromanip.envs.reach_mujoco import ReachPlanarMuJoCoEnv, evaluate_on_mujoco
        from neuromanip.rl.policy import load_policy

        options = {k: v for k, v in dataclasses.asdict(self.arm).items() if k != "n_joints"}
        fast: list[float] = []
        dynamic: list[float] = []
        for m in range(self.dqn.networks):
            policy = load_policy(self.out / "policies" / f"net{m}.safetensors")
            for env_cls, sink in ((ReachPlanarEnv, fast), (ReachPlanarMuJoCoEnv, dynamic)):
                rate = evaluate_on_mujoco(
                    policy,
                    self.arm.n_joints,
                    self.transfer_episodes,
                    seed=10_000 + m,
                    env_factory=env_cls,
                    **options,
                )["success_rate"]
                sink.append(rate)
        return {
            "transfer_episodes": self.transfer_episodes,
            "fast_success_rate": fast,
            "mujoco_success_rate": dynamic,
            "mujoco_success_rate_mean": float(np.mean(dynamic)),
            "fast_success_rate_mean": float(np.mean(fast)),
        }


def adopt_training(source: Path, target: Path, arm: ArmConfig, dqn: DQNConfig) -> bool:
    """Copy a finished ``ReachTraining`` run (results.json, config.json, policies/) into
    ``target`` when its configuration equals (arm, dqn) and ``target`` has none yet.

    Used to reuse the networks of ``reproduce``'s reach part (``PruneStudy(trained=...)``);
    returns whether it copied.
    """
    if (target / "results.json").exists() or not (source / "results.json").exists():
        return False
    try:
        saved = json.loads((source / "config.json").read_text())
    except (OSError, json.JSONDecodeError):
        return False
    wanted = json.loads(json.dumps({"arm": to_jsonable(arm), "dqn": to_jsonable(dqn)}))
    if saved != wanted:
        return False
    folder = RunFolder(target, wanted, resume=True)
    (target / "policies").mkdir(parents=True, exist_ok=True)
    for m in range(dqn.networks):
        shutil.copy2(source / "policies" / f"net{m}.safetensors", target / "policies")
    folder.write_results(json.loads((source / "results.json").read_text()))
    return True
