"""Reaching study I (Feldotto et al. 2022, sections 3-5): train DQN networks on the
planar arm until they pass the paper's validation test, with checkpoints and resume.

The learner is the paper's DQN (``rl.dqn.EnsembleDQN``, a ``DQNConfig``) or, beyond the
paper, batched PPO (``rl.ppo.EnsemblePPO``, a ``PPOConfig``): the configuration's type
chooses it; both share the validation, the confirmed rule and the run folder.

A pass counts when it is confirmed (``DQNConfig.confirm_pass``, on by default): at the
validation where the paper's test passes (≥ 279 of 300), a confirmation test on 300 goals
never used before must pass too, else training goes on. The first pass is the paper's
rule and a lucky draw can make it (networks passing at 279 scored 272 and 276 on fresh
goals); results.json keeps both (``validated``/``episodes_to_validate`` the first pass,
``confirmed``/``episodes_to_confirm`` the confirmed one, ``passed`` the one that counts).

Run folder layout::

    config.json          resolved ArmConfig and DQNConfig (or PPOConfig, under "ppo")
    metrics.jsonl        one line per training round (and validation results)
    checkpoint.safetensors  full training state (weights, Adam, replay, RNG), atomic
    policies/net{m}.safetensors  each network's weights at its counted pass (else final)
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
from neuromanip.rl.ppo import EnsemblePPO, PPOConfig
from neuromanip.rl.validation import VALIDATION_EPISODES, required_successes
from neuromanip.run_folder import RunFolder, config_differences, describe_fields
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
#: The checkpoint kind of each learner (the DQN's predates the PPO learner).
CHECKPOINT_KINDS = {"dqn": CHECKPOINT_KIND, "ppo": "ppo-ensemble"}

LearnerConfig = DQNConfig | PPOConfig
Learner = EnsembleDQN | EnsemblePPO


def learner_name(config: LearnerConfig) -> str:
    """``dqn`` or ``ppo``: the learner a configuration trains (its key in config.json)."""
    return "ppo" if isinstance(config, PPOConfig) else "dqn"


def make_learner(
    arm: ArmConfig, config: LearnerConfig, initial_state: dict[str, torch.Tensor] | None
) -> Learner:
    """The learner of ``config``'s type on ``arm``."""
    if isinstance(config, PPOConfig):
        return EnsemblePPO(arm, config, initial_state=initial_state)
    return EnsembleDQN(arm, config, initial_state=initial_state)


@dataclasses.dataclass
class MemberRecord:
    """What is known of one network: its first pass of the paper's test (``validated``,
    ``successes``, ``episodes_to_validate``) and its confirmed pass: the paper's test and,
    at the same validation, a confirmation test on 300 goals never used before both at
    the pass mark (``confirmed``, ``confirmation_successes``, ``episodes_to_confirm``)."""

    validated: bool = False
    successes: int = 0
    episodes_to_validate: int | None = None
    test_successes: int | None = None
    best_successes: int = 0
    confirmed: bool = False
    confirmation_successes: int | None = None
    successes_at_confirmation: int | None = None
    episodes_to_confirm: int | None = None
    confirmation_attempts: int = 0
    best_confirmation_successes: int = 0
    wall_s_to_validate: float | None = None
    wall_s_to_confirm: float | None = None


class ReachTraining:
    """Drives an ``EnsembleDQN`` (or ``EnsemblePPO``) to validation, writing the run
    folder as it goes."""

    def __init__(
        self,
        arm: ArmConfig,
        dqn: LearnerConfig,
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
        self.learner = learner_name(dqn)
        self.agent = make_learner(arm, dqn, initial_state)
        self.records = [MemberRecord() for _ in range(dqn.networks)]
        self.passed_states: dict[int, dict[str, torch.Tensor]] = {}
        self.wall_before_s = 0.0
        self._started = time.perf_counter()
        # the dataclasses themselves, so that a knob added since the run began is no
        # difference while it keeps its default
        claimed = {"arm": self.arm, self.learner: self.dqn}
        self.folder = RunFolder(self.out, claimed, resume=resume, force=force)
        if self.folder.resumed and self.checkpoint_path.exists():
            self._load_checkpoint()

    # -- run folder -----------------------------------------------------------------------
    @property
    def config_json(self) -> dict[str, Any]:
        """The resolved configuration as written to config.json."""
        return {"arm": to_jsonable(self.arm), self.learner: to_jsonable(self.dqn)}

    @property
    def checkpoint_path(self) -> Path:
        """Path of the training checkpoint."""
        return self.out / "checkpoint.safetensors"

    def _load_checkpoint(self) -> None:
        kind = CHECKPOINT_KINDS[self.learner]
        tensors, meta = load_checkpoint(self.checkpoint_path, kind=kind)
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
        save_checkpoint(self.checkpoint_path, tensors, meta, kind=CHECKPOINT_KINDS[self.learner])

    # -- training -------------------------------------------------------------------------
    @property
    def episodes_per_network(self) -> int:
        """Training episodes each network has run so far."""
        return self.agent.rounds * self.dqn.envs_per_network

    def counts(self, record: MemberRecord) -> bool:
        """Whether a network has passed by this run's rule (confirmed, or the first pass
        where ``confirm_pass`` is off)."""
        return record.confirmed if self.dqn.confirm_pass else record.validated

    def done(self) -> bool:
        """All networks passed by the run's rule, or the episode budget spent."""
        all_passed = all(self.counts(r) for r in self.records)
        return all_passed or self.episodes_per_network >= self.dqn.budget_episodes

    def _rows(self) -> list[int]:
        """The network each of the learner's rows belongs to (``GreedyTests.members``)."""
        return list(self.agent.members)

    def _validate(self) -> list[int | None]:
        """The paper's test for the networks still in the batch (None for those that
        left it), the confirmation where one passes, and their records."""
        rows = self._rows()
        by_row = [int(k) for k in self.agent.validate()]
        row_of = {m: r for r, m in enumerate(rows)}
        successes: list[int | None] = [None] * self.dqn.networks
        for m, k in zip(rows, by_row, strict=True):
            successes[m] = k
        episodes = self.episodes_per_network
        passing = [
            m
            for m in rows
            if not self.counts(self.records[m]) and self.agent.passes(by_row[row_of[m]])
        ]
        for m in passing:
            record, k = self.records[m], by_row[row_of[m]]
            if not record.validated:  # the paper's rule: the first pass
                record.validated = True
                record.successes = k
                record.episodes_to_validate = episodes
                record.wall_s_to_validate = self._wall_s()
        confirmation = self.agent.confirm() if passing and self.dqn.confirm_pass else None
        counted = []
        for m in passing:
            record = self.records[m]
            if confirmation is not None:
                c = int(confirmation[row_of[m]])
                record.confirmation_attempts += 1
                record.best_confirmation_successes = max(record.best_confirmation_successes, c)
                if not self.agent.passes(c):
                    continue
                record.confirmed = True
                record.confirmation_successes = c
                record.successes_at_confirmation = successes[m]
                record.episodes_to_confirm = episodes
                record.wall_s_to_confirm = self._wall_s()
            counted.append(m)
        if counted:  # a held-out test on fresh goals, reported beside the counted pass
            test = self.agent.final_rewards(stream=2, index=0) >= self.arm.success_reward
            for m in counted:
                self.records[m].test_successes = int(test[row_of[m]].sum())
                self.passed_states[m] = self.agent.online.member_state(row_of[m])
        for m in rows:
            self.records[m].best_successes = max(self.records[m].best_successes, by_row[row_of[m]])
        agent = self.agent  # networks that passed leave a DQN's batch; the last stay
        leaving = 0 < len(counted) < len(rows)
        if isinstance(agent, EnsembleDQN) and agent.config.retire_passed and leaving:
            agent.retire(counted)
        return successes

    def _wall_s(self) -> float:
        """Wall seconds of training so far, over every process of the run."""
        return self.wall_before_s + time.perf_counter() - self._started

    def run(self, progress: Any | None = None) -> dict[str, Any]:
        """Train until done; returns the results (also written to results.json)."""
        torch.set_num_threads(self.dqn.torch_threads)
        start = self._started = time.perf_counter()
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
        rows = self._rows()
        for m in range(self.dqn.networks):
            state = self.passed_states.get(m)
            if state is None:  # never passed, so never left the batch
                state = self.agent.online.member_state(rows.index(m))
            save_policy(self.out / "policies" / f"net{m}.safetensors", state, self.arm)
        for record in self.records:
            if not record.validated:
                record.successes = record.best_successes
        episodes = [r.episodes_to_validate for r in self.records]
        passed_eps = [e for e in episodes if e is not None]
        to_confirm = [r.episodes_to_confirm for r in self.records]
        confirmed_eps = [e for e in to_confirm if e is not None]
        results: dict[str, Any] = {
            "learner": self.learner,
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
            "confirm_pass": self.dqn.confirm_pass,
            "confirmed": [r.confirmed for r in self.records],
            "confirmation_successes": [r.confirmation_successes for r in self.records],
            "best_confirmation_successes": [r.best_confirmation_successes for r in self.records],
            "successes_at_confirmation": [r.successes_at_confirmation for r in self.records],
            "episodes_to_confirm": to_confirm,
            "confirmation_attempts": [r.confirmation_attempts for r in self.records],
            "wall_s_to_validate": [r.wall_s_to_validate for r in self.records],
            "wall_s_to_confirm": [r.wall_s_to_confirm for r in self.records],
            "confirmed_fraction": float(np.mean([r.confirmed for r in self.records])),
            "mean_episodes_to_confirm": float(np.mean(confirmed_eps)) if confirmed_eps else None,
            "passed": [self.counts(r) for r in self.records],
            "wall_s": wall_s,
            "env_steps": sum(self.agent.env_steps_per_network()) * self.dqn.envs_per_network,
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


def episodes_to_pass(results: dict[str, Any]) -> list[int | None]:
    """Episodes per network to the pass that counts in a training's ``results``: the
    confirmed pass, or the first pass where the run had ``confirm_pass`` off."""
    key = "episodes_to_confirm" if results["confirm_pass"] else "episodes_to_validate"
    return list(results[key])


def adoption_problem(source: Path, arm: ArmConfig, dqn: DQNConfig) -> str | None:
    """Why ``source`` cannot lend its networks to a run of (arm, dqn), in one line (None:
    it can: a finished ``ReachTraining`` of exactly that configuration)."""
    if not (source / "results.json").exists():
        return f"{str(source)!r} holds no finished training (no results.json)"
    try:
        saved = json.loads((source / "config.json").read_text())
    except (OSError, json.JSONDecodeError):
        return f"{str(source)!r} has no readable config.json"
    wanted = json.loads(json.dumps({"arm": to_jsonable(arm), "dqn": to_jsonable(dqn)}))
    differ = config_differences(saved, {"arm": arm, "dqn": dqn})
    if differ:
        return (
            f"the training in {str(source)!r} differs in {describe_fields(differ, saved, wanted)}"
        )
    return None


def adopt_training(source: Path, target: Path, arm: ArmConfig, dqn: DQNConfig) -> bool:
    """Copy a finished ``ReachTraining`` run (results.json, config.json, policies/) into
    ``target`` when its configuration equals (arm, dqn) and ``target`` has none yet.

    Used to reuse the networks of ``reproduce``'s reach part (``PruneStudy(trained=...)``);
    returns whether it copied.
    """
    if (target / "results.json").exists() or adoption_problem(source, arm, dqn) is not None:
        return False
    folder = RunFolder(target, {"arm": arm, "dqn": dqn}, resume=True)
    (target / "policies").mkdir(parents=True, exist_ok=True)
    for m in range(dqn.networks):
        shutil.copy2(source / "policies" / f"net{m}.safetensors", target / "policies")
    folder.write_results(json.loads((source / "results.json").read_text()))
    return True
