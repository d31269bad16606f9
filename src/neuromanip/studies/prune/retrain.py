"""Training and retraining in the pruning study: the initial ``ReachTraining`` and the
jobs that reduce a network, measure it and retrain it until it passes validation again.

A job ``name`` writes ``steps/<name>_reduced.{json,safetensors}`` (the reduction, before
its retraining), ``retrain/<name>/`` (the resumable retraining) and finally
``steps/<name>.{json,safetensors}``; each is reused when a rerun finds it.

Retraining (choices the seed leaves open): a reduced network that already passes needs
none (``episodes_to_revalidate`` 0); "passes" is training's rule, so with
``confirm_pass`` the reduced network must also pass a confirmation test on 300 goals
never used before, and a retraining runs to a confirmed pass. Otherwise a fresh
``ReachTraining`` of one network with the reduced widths starts from the reduced
weights with an empty replay memory and new Adam moments, exploring at the *end*
temperature (the reduced network already encodes a policy, the high initial temperature
would replace it by random behaviour), until it passes or ``retrain_budget_episodes``
are spent.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.dqn import DQNConfig
from neuromanip.rl.policy import load_network, save_policy
from neuromanip.rl.validation import VALIDATION_EPISODES, passes
from neuromanip.run_folder import finite
from neuromanip.runs import atomic_write_json
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.prune.config import PruneConfig
from neuromanip.studies.prune.measure import confirm, evaluate, total_neurons
from neuromanip.studies.reach.training import ReachTraining, episodes_to_pass

Build = Callable[[], tuple[MLPEnsemble, dict[str, Any]]]
"""A reduction: builds the reduced network and what it records about it."""


@dataclasses.dataclass
class Workspace:
    """What every phase of one pruning study shares: its configurations, folder, log."""

    arm: ArmConfig
    dqn: DQNConfig
    prune: PruneConfig
    out: Path
    checkpoint_every_s: float = 30.0
    log: Callable[[str], None] = lambda _line: None
    trainings_run: int = 0
    """Training runs started (initial training and retrainings); a rerun that reuses
    every finished part starts none."""

    @property
    def steps_dir(self) -> Path:
        """Folder of the per-job records and networks."""
        return self.out / "steps"

    def evaluate(self, net: MLPEnsemble, m: int) -> tuple[int, float]:
        """(successes, mean final reward) of ``net`` on network m's fixed 300 goals."""
        return evaluate(self.arm, self.dqn, net, m)

    def train(self, folder: Path, dqn: DQNConfig, initial: MLPEnsemble | None) -> dict[str, Any]:
        """Run (or resume) a ReachTraining in ``folder``; reuse it if it already finished."""
        done = folder / "results.json"
        if done.exists():
            return dict(json.loads(done.read_text()))
        resume = (folder / "config.json").exists()
        training = ReachTraining(
            self.arm,
            dqn,
            folder,
            resume=resume,
            checkpoint_every_s=self.checkpoint_every_s,
            transfer_episodes=0,
            initial_state=initial.state_dict() if initial is not None else None,
        )
        self.trainings_run += 1
        last = [time.perf_counter()]

        def progress(run: ReachTraining) -> None:
            now = time.perf_counter()
            if now - last[0] >= 30.0:  # one line per 30 s of training
                last[0] = now
                done = sum(run.counts(r) for r in run.records)
                best = max(r.best_successes for r in run.records)
                self.log(
                    f"  {folder.name}: {run.episodes_per_network} episodes, validated "
                    f"{done}/{len(run.records)}, best {best}/{VALIDATION_EPISODES}"
                )

        return training.run(progress)

    def job(
        self, name: str, m: int, source: MLPEnsemble, build: Build, retrain_seed: int
    ) -> tuple[dict[str, Any], MLPEnsemble]:
        """Reduce ``source`` with ``build``, measure, retrain to validation; reuse if done.

        Returns the job record and the network it ends with.
        """
        final_json = self.steps_dir / f"{name}.json"
        final_net = self.steps_dir / f"{name}.safetensors"
        if final_json.exists() and final_net.exists():
            net, _ = load_network(final_net)
            return dict(json.loads(final_json.read_text())), net
        record, reduced = self._reduce(name, m, source, build, retrain_seed)
        if record["passed_without_retraining"]:
            ending = reduced
            record.update(
                validated=True,
                confirmed=self.dqn.confirm_pass,
                episodes_to_revalidate=0,
                episodes_retrained=0,
                successes_after_retraining=record["successes_after_reduction"],
                retrain_s=0.0,
            )
        else:
            self.log(f"  retraining {name} ({list(reduced.widths)})")
            dqn = dataclasses.replace(
                self.dqn,
                hidden_widths=tuple(reduced.widths),
                networks=1,
                seed=retrain_seed,
                budget_episodes=self.prune.retrain_budget_episodes,
                learning_rate=self.prune.retrain_learning_rate,
                temperature_start=self.prune.retrain_temperature,
                temperature_end=self.prune.retrain_temperature,
                learning_starts_rounds=self.prune.retrain_warmup_rounds,
            )
            folder = self.out / "retrain" / name
            results = self.train(folder, dqn, reduced)
            ending, _ = load_network(folder / "policies" / "net0.safetensors")
            record.update(
                validated=bool(results["passed"][0]),
                confirmed=bool(results["confirmed"][0]),
                first_pass=bool(results["validated"][0]),
                episodes_to_revalidate=episodes_to_pass(results)[0],
                episodes_to_first_pass=results["episodes_to_validate"][0],
                confirmation_successes=results["confirmation_successes"][0],
                episodes_retrained=int(results["env_steps_per_network"]) // self.arm.max_steps,
                successes_after_retraining=int(results["successes"][0]),
                retrain_s=float(results["wall_s"]),
            )
        save_policy(final_net, ending.state_dict(), self.arm)
        atomic_write_json(final_json, finite(record))
        return record, ending

    def _reduce(
        self, name: str, m: int, source: MLPEnsemble, build: Build, seed: int
    ) -> tuple[dict[str, Any], MLPEnsemble]:
        """The reduction of a job and its paired accuracy before and after (cached)."""
        reduced_json = self.steps_dir / f"{name}_reduced.json"
        reduced_file = self.steps_dir / f"{name}_reduced.safetensors"
        if reduced_json.exists() and reduced_file.exists():
            reduced, _ = load_network(reduced_file)
            return dict(json.loads(reduced_json.read_text())), reduced
        start = time.perf_counter()
        reduced, info = build()
        before, reward_before = self.evaluate(source, m)
        after, reward_after = self.evaluate(reduced, m)
        record = {
            "network": m,
            "neurons_before": list(source.widths),
            "neurons_per_layer": list(reduced.widths),
            "total_neurons": total_neurons(reduced.widths),
            "successes_before_reduction": before,
            "accuracy_before_reduction": before / VALIDATION_EPISODES,
            "successes_after_reduction": after,
            "accuracy_after_reduction": after / VALIDATION_EPISODES,
            "final_reward_before_reduction": reward_before,
            "final_reward_after_reduction": reward_after,
            "passed_without_retraining": passes(after),
            "reduce_s": time.perf_counter() - start,
            **info,
        }
        if self.dqn.confirm_pass and passes(after):  # the rule of training: confirm it
            record["confirmation_successes"] = confirm(self.arm, reduced, seed)
            record["passed_without_retraining"] = passes(record["confirmation_successes"])
        save_policy(reduced_file, reduced.state_dict(), self.arm)
        atomic_write_json(reduced_json, finite(record))
        return record, reduced
