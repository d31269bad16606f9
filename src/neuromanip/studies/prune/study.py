"""Reaching study II (Feldotto et al. 2022, sections 4–5): activation analysis and pruning
by merging neurons, iterated with retraining, plus removing whole layers (beyond the paper).

Procedure (``neuromanip reach prune``):

1. Train M networks to validation (``ReachTraining`` in ``DIR/train``; a finished run
   there is reused, an interrupted one resumed).
2. For every network that passed (all networks with ``include_unvalidated``) and each of
   ``steps`` reduction steps: roll out ``sample_episodes`` greedy episodes of the current
   network (paper: m = 300), prune it (layer-wise Eq. 2 → average-linkage tree → τ
   segmentation → Eq. 4 merge, :func:`neuromanip.analysis.prune_member`), measure its
   accuracy before retraining on 300 fresh goals (``accuracy_after_reduction``), then
   retrain it until it passes the validation test again (``episodes_to_revalidate``).
3. Layer removal (the seed's future work): fold the hidden layer whose linear stand-in
   changes the outputs least into its successor (:func:`neuromanip.analysis.fold_layer`),
   retrain, and repeat while the network still passes; ``layers_removed`` counts the
   layers that could go.
4. Optionally (``sweep_tau``) one reduction step per τ ∈ {0, 0.05, …, 0.4} on the same
   trained networks (Figure 4A), and always the Figure 2/3 analysis of random (Xavier),
   trained and pruned networks on ``analysis_episodes`` episodes (paper: m = 500).

Retraining (choices the seed leaves open, documented here):

* A reduced network that already passes the validation test needs no retraining; its
  ``episodes_to_revalidate`` is 0. τ = 0 removes only silent neurons and leaves the
  successes unchanged, so it needs retraining exactly when the network before the
  reduction already misses 279 on these fixed goals (measured: the two 48-wide networks
  passed their training validation but score 275 and 265 here, and retrained for 448
  and 1,600 episodes).
* Otherwise a fresh ``ReachTraining`` of one network with ``hidden_widths`` = the reduced
  widths starts from the reduced weights (``initial_state``) with an empty replay memory
  and new Adam moments. Exploration starts at the *end* temperature
  (``temperature_start = temperature_end``): the reduced network already encodes a policy,
  and the high initial temperature of training from scratch would replace it by random
  behaviour. It trains until it passes or ``retrain_budget_episodes`` are spent;
  ``episodes_to_revalidate`` is the training episodes until it passed (None if it never
  did), and the step continues from the first passing weights (or the last ones).
* The accuracy before and after a reduction is measured on one fixed set of 300 goals
  per network (goal stream 3, unused by training), so the two are paired; it is the
  validation test (successes / 300, pass at ≥ 279).

Cluster threshold: the seed's §5 compares the Eq. 3 distance of a cluster (the mean over
all pairs inside it) with d_τ = τ · (the maximum cluster distance), so ``criterion`` is
``"eq3"`` by default; ``"linkage"`` (the UPGMA merge height, the library's default) cuts
deeper at the same τ (on a trained 3-joint, 48-wide network at τ = 0.2: 156 instead of
170 hidden neurons, accuracy before retraining 4 % instead of 40 %).

Seeds: every random choice derives from ``DQNConfig.seed``, the network id and a purpose
code via ``numpy.random.SeedSequence`` (:func:`derived_seed`), so a rerun reproduces it.

Run folder ``DIR``::

    study.json                resolved ArmConfig, DQNConfig, PruneConfig (resume checks it)
    train/                    the initial ReachTraining run folder (M networks)
    steps/<job>_reduced.json  reduction record of a job, written before its retraining
    steps/<job>_reduced.safetensors  the reduced weights (policy file)
    retrain/<job>/            the job's retraining run folder (resumable)
    steps/<job>.json          the finished job (reduction + retraining); reused on resume
    steps/<job>.safetensors   the network the job ends with (policy file)
    results.json, figures/    headline numbers and Figures 2, 3, 4 (PNG + SVG)

with jobs ``net{m}_step{k}`` (reduction steps), ``sweep_tau{τ}_net{m}`` and
``net{m}_fold{j}`` (layer removal). Each file is written atomically once its part is done,
so a rerun with ``resume`` reuses every finished part and continues an interrupted
retraining from its last checkpoint.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from neuromanip.analysis import (
    activation_distance,
    cluster_tree,
    episode_activations,
    fold_layer,
    pairwise_values,
    prune_member,
    record_activations,
)
from neuromanip.analysis.clustering import Criterion
from neuromanip.analysis.sampling import sample_episode_observations
from neuromanip.config import check_choice, check_range, knob
from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.dqn import DQNConfig
from neuromanip.rl.policy import load_network, save_policy
from neuromanip.rl.validation import (
    VALIDATION_EPISODES,
    passes,
    required_successes,
    run_greedy_episodes,
)
from neuromanip.runs import atomic_write_json, open_run_folder, to_jsonable
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.prune import figures as prune_figures
from neuromanip.studies.reach.training import ReachTraining, adopt_training

#: τ values of the Figure 4A sweep (the seed's range 0 … 0.4 in steps of 0.05).
SWEEP_TAUS: tuple[float, ...] = tuple(round(0.05 * k, 2) for k in range(9))

#: Paper values reported next to ours (seed 001, §5).
PAPER_TAU = 0.2
PAPER_PRUNED_SHAPE_512 = (51.6, 21.0, 15.9, 12.6, 10.2, 16.7)
PAPER_INITIAL_TOTAL_NEURONS_48 = 323
PAPER_INITIAL_TOTAL_NEURONS_48_NOTE = (
    "The seed gives 'initial size of all networks: 323 neurons' for the tau sweep of "
    "48-wide networks on the 3-joint arm. Six hidden layers of 48 hold 288 hidden "
    "neurons (our initial_total_neurons); with the 8 inputs of Eq. 1 and the 3n = 9 "
    "outputs the network has 305. 323 = 8 + 288 + 27 matches a count that includes the "
    "inputs and a 3^3 = 27-way joint-action output layer, which the seed's stated 3n "
    "outputs contradict; this reading is our inference, the seed does not say. So 323 "
    "is not comparable with our hidden-neuron totals; compare initial_total_neurons_with_io "
    "(inputs + hidden + outputs) instead."
)

# Purpose codes of derived seeds (one stream each).
_SAMPLE, _RETRAIN, _SWEEP_RETRAIN, _FOLD_SAMPLE, _FOLD_RETRAIN, _RANDOM, _ANALYSIS = range(7)
#: Goal stream of the paired accuracy measurements (streams 1 and 2 are training's).
EVAL_STREAM = 3


@dataclasses.dataclass(frozen=True)
class PruneConfig:
    """Pruning study parameters (seed 001, §5)."""

    tau: float = knob(0.2, "cluster threshold: fraction of each layer's maximum cluster distance")
    steps: int = knob(3, "reduction steps, each followed by retraining to validation (paper: 3)")
    sample_episodes: int = knob(300, "greedy sample episodes per reduction (paper: m = 300)")
    analysis_episodes: int = knob(500, "sample episodes of the Figure 2/3 analysis (paper: 500)")
    retrain_budget_episodes: int = knob(
        10_000, "training episodes per retraining before it counts as not revalidated"
    )
    sweep_tau: bool = knob(False, "also run one reduction step per tau in sweep_taus (Fig. 4A)")
    sweep_taus: tuple[float, ...] = knob(SWEEP_TAUS, "tau values of the sweep (paper: 0-0.4)")
    max_layer_removals: int = knob(
        2, "hidden layers the layer-removal step tries to fold away, one at a time (0: skip)"
    )
    include_unvalidated: bool = knob(
        False, "also prune networks that never passed validation (paper: validated only)"
    )
    criterion: str = knob(
        "eq3", "cluster distance compared with d_tau: 'eq3' (the seed's Eq. 3) or 'linkage'"
    )

    def __post_init__(self) -> None:
        if not _is_number(self.tau) or not 0.0 <= float(self.tau) <= 1.0:
            raise UserError(f"--tau: {self.tau!r} is not allowed; use a number in [0, 1]")
        if not isinstance(self.sweep_taus, tuple | list) or not all(
            _is_number(t) for t in self.sweep_taus
        ):
            raise UserError(f"sweep_taus: {self.sweep_taus!r}; give a list of numbers in [0, 1]")
        # One canonical form (floats, a tuple), so that resume compares like with like.
        object.__setattr__(self, "tau", float(self.tau))
        object.__setattr__(self, "sweep_taus", tuple(float(t) for t in self.sweep_taus))
        if not _is_int(self.steps) or not 1 <= self.steps <= 20:
            raise UserError(f"--steps: {self.steps!r} is not allowed; use an integer 1 to 20")
        for name in ("sample_episodes", "analysis_episodes"):
            value = getattr(self, name)
            if not _is_int(value) or not 1 <= value <= 100_000:
                flag = "--" + name.replace("_", "-")
                raise UserError(f"{flag}: {value!r} is not allowed; use an integer 1 to 100000")
        budget = self.retrain_budget_episodes
        if not _is_int(budget) or not 1 <= budget <= 100_000_000:
            raise UserError(
                f"--retrain-budget-episodes: {budget!r} is not allowed; use 1 to 100000000"
            )
        if not self.sweep_taus or any(not 0.0 <= t <= 1.0 for t in self.sweep_taus):
            raise UserError(f"sweep_taus: {self.sweep_taus!r}; each tau must lie in [0, 1]")
        check_range("PruneConfig", "max_layer_removals", self.max_layer_removals, 0, 31)
        check_choice("PruneConfig", "criterion", self.criterion, ("linkage", "eq3"))


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def derived_seed(base: int, *keys: int) -> int:
    """A 32-bit seed for ``keys`` (network, purpose, index) under base seed ``base``."""
    entropy = [int(base) % 2**63, *(int(k) for k in keys)]
    return int(np.random.SeedSequence(entropy).generate_state(1, np.uint32)[0])


def total_neurons(widths: tuple[int, ...] | list[int]) -> int:
    """Hidden neurons of a network with these hidden widths."""
    return int(sum(int(w) for w in widths))


class PruneStudy:
    """Drives the pruning study of one run folder (module docstring)."""

    def __init__(
        self,
        arm: ArmConfig,
        dqn: DQNConfig,
        prune: PruneConfig,
        out_dir: str | Path,
        *,
        resume: bool = False,
        checkpoint_every_s: float = 30.0,
        trained: str | Path | None = None,
        log: Callable[[str], None] | None = None,
    ) -> None:
        """``trained``: a finished ``ReachTraining`` folder of the same arm and DQN
        configuration whose networks this study adopts instead of training its own."""
        self.arm = arm
        self.dqn = dqn
        self.prune = prune
        self.out = Path(out_dir)
        self.checkpoint_every_s = checkpoint_every_s
        self.log = log or (lambda _line: None)
        self.trainings_run = 0
        """Training runs started by this object (initial training and retrainings); a
        rerun that reuses every finished part starts none."""
        self._prepare(resume)
        # Only after the study has claimed its folder (study.json): a folder holding
        # anything else is refused by _prepare.
        if trained is not None:
            adopt_training(Path(trained), self.out / "train", arm, dqn)

    # -- run folder -----------------------------------------------------------------------
    @property
    def config_json(self) -> dict[str, Any]:
        """The resolved configuration as written to study.json."""
        return {
            "arm": to_jsonable(self.arm),
            "dqn": to_jsonable(self.dqn),
            "prune": to_jsonable(self.prune),
        }

    def _prepare(self, resume: bool) -> None:
        if not (self.out / "study.json").exists() and self.out.is_dir() and any(self.out.iterdir()):
            raise UserError(
                f"--out: {str(self.out)!r} is not empty and holds no pruning study; "
                "choose an empty or new folder"
            )
        if resume:
            self._allow_added_sweep()
        open_run_folder(
            self.out,
            self.config_json,
            resume=resume,
            config_name="study.json",
            what="pruning study",
        )

    def _allow_added_sweep(self) -> None:
        """Let ``--resume --sweep-tau`` add the τ sweep to an existing study.

        The sweep only adds jobs (``sweep_tau…`` files) on the same trained networks and
        changes no other part, so a study.json that differs from this configuration in
        nothing but ``sweep_tau`` / ``sweep_taus`` is updated to it (atomically) before
        the usual same-options check; any other difference is still refused.
        """
        config_file = self.out / "study.json"
        if not config_file.exists():
            return
        try:
            saved = json.loads(config_file.read_text())
        except (OSError, json.JSONDecodeError):
            return  # open_run_folder reports the unreadable file
        wanted = json.loads(json.dumps(to_jsonable(self.config_json), sort_keys=True))
        if not isinstance(saved, dict) or not isinstance(saved.get("prune"), dict):
            return
        additive = ("sweep_tau", "sweep_taus")
        strip = {k: v for k, v in saved["prune"].items() if k not in additive}
        if {**saved, "prune": strip} == {
            **wanted,
            "prune": {k: v for k, v in wanted["prune"].items() if k not in additive},
        } and saved != wanted:
            atomic_write_json(config_file, self.config_json)

    @property
    def steps_dir(self) -> Path:
        """Folder of the per-job records and networks."""
        return self.out / "steps"

    # -- building blocks ------------------------------------------------------------------
    def _member_seed(self, m: int) -> int:
        return self.dqn.member_seed(m)

    def _train(self, folder: Path, dqn: DQNConfig, initial: MLPEnsemble | None) -> dict[str, Any]:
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
                done = sum(r.validated for r in run.records)
                best = max(r.best_successes for r in run.records)
                self.log(
                    f"  {folder.name}: {run.episodes_per_network} episodes, validated "
                    f"{done}/{len(run.records)}, best {best}/{VALIDATION_EPISODES}"
                )

        return training.run(progress)

    def evaluate(self, net: MLPEnsemble, m: int) -> tuple[int, float]:
        """Validation test of a one-member network on network m's fixed 300 goals:
        (successes, mean final reward)."""
        rng = np.random.default_rng([self._member_seed(m), EVAL_STREAM, 0])
        rewards = run_greedy_episodes(net, self.arm, [rng], VALIDATION_EPISODES)
        return int((rewards >= self.arm.success_reward).sum()), float(rewards.mean())

    def _sample(self, net: MLPEnsemble, seed: int, episodes: int) -> np.ndarray:
        return sample_episode_observations(
            net, episodes=episodes, seed=seed, arm=self.arm, member=0
        )

    def _job(
        self,
        name: str,
        m: int,
        source: MLPEnsemble,
        build: Callable[[], tuple[MLPEnsemble, dict[str, Any]]],
        retrain_seed: int,
    ) -> tuple[dict[str, Any], MLPEnsemble]:
        """Reduce ``source`` with ``build``, measure, retrain to validation; reuse if done.

        Returns the job record and the network it ends with.
        """
        final_json = self.steps_dir / f"{name}.json"
        final_net = self.steps_dir / f"{name}.safetensors"
        if final_json.exists() and final_net.exists():
            net, _ = load_network(final_net)
            return dict(json.loads(final_json.read_text())), net
        reduced_json = self.steps_dir / f"{name}_reduced.json"
        reduced_file = self.steps_dir / f"{name}_reduced.safetensors"
        if reduced_json.exists() and reduced_file.exists():
            record = dict(json.loads(reduced_json.read_text()))
            reduced, _ = load_network(reduced_file)
        else:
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
            save_policy(reduced_file, reduced.state_dict(), self.arm)
            atomic_write_json(reduced_json, record)
        if record["passed_without_retraining"]:
            ending = reduced
            record.update(
                validated=True,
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
                temperature_start=self.dqn.temperature_end,
            )
            folder = self.out / "retrain" / name
            results = self._train(folder, dqn, reduced)
            ending, _ = load_network(folder / "policies" / "net0.safetensors")
            record.update(
                validated=bool(results["validated"][0]),
                episodes_to_revalidate=results["episodes_to_validate"][0],
                episodes_retrained=int(results["env_steps_per_network"]) // self.arm.max_steps,
                successes_after_retraining=int(results["successes"][0]),
                retrain_s=float(results["wall_s"]),
            )
        save_policy(final_net, ending.state_dict(), self.arm)
        atomic_write_json(final_json, record)
        return record, ending

    def _prune_builder(
        self, net: MLPEnsemble, tau: float, sample_seed: int
    ) -> Callable[[], tuple[MLPEnsemble, dict[str, Any]]]:
        def build() -> tuple[MLPEnsemble, dict[str, Any]]:
            obs = self._sample(net, sample_seed, self.prune.sample_episodes)
            criterion = cast(Criterion, self.prune.criterion)
            result = prune_member(net, 0, obs, tau, criterion=criterion)
            silent = [int((z == 0).sum()) for z in result.maxima]
            return result.net, {"tau": tau, "silent_neurons": silent}

        return build

    def _fold_builder(
        self, net: MLPEnsemble, sample_seed: int
    ) -> Callable[[], tuple[MLPEnsemble, dict[str, Any]]]:
        def build() -> tuple[MLPEnsemble, dict[str, Any]]:
            obs = self._sample(net, sample_seed, self.prune.sample_episodes)
            trials = [fold_layer(net, 0, layer, obs) for layer in range(net.n_layers - 1)]
            best = min(trials, key=lambda f: f.rel_error)
            return best.net, {
                "folded_layer": best.layer,
                "fold_rel_error": best.rel_error,
                "fold_max_abs_error": best.max_abs_error,
                "fold_clipped_fraction": best.clipped_fraction,
            }

        return build

    # -- the study ------------------------------------------------------------------------
    def run(self, *, figures: bool = True) -> dict[str, Any]:
        """Run every part not yet finished; write results.json (and the figures unless
        ``figures`` is False); return the results."""
        torch.set_num_threads(self.dqn.torch_threads)
        start = time.perf_counter()
        self.log(f"training {self.dqn.networks} network(s) in {self.out / 'train'}")
        trained = self._train(self.out / "train", self.dqn, None)
        nets = [
            load_network(self.out / "train" / "policies" / f"net{m}.safetensors")[0]
            for m in range(self.dqn.networks)
        ]
        validated = [bool(v) for v in trained["validated"]]
        chosen = [
            m for m in range(self.dqn.networks) if validated[m] or self.prune.include_unvalidated
        ]

        # Reduction steps: prune with τ, retrain, repeat on the retrained network.
        per_step: list[list[dict[str, Any]]] = [[] for _ in range(self.prune.steps)]
        final: dict[int, MLPEnsemble] = {}
        for m in chosen:
            current = nets[m]
            for k in range(self.prune.steps):
                self.log(f"network {m}: reduction step {k + 1}/{self.prune.steps}")
                build = self._prune_builder(
                    current, float(self.prune.tau), derived_seed(self.dqn.seed, m, _SAMPLE, k)
                )
                retrain_seed = derived_seed(self.dqn.seed, m, _RETRAIN, k)
                record, current = self._job(f"net{m}_step{k}", m, current, build, retrain_seed)
                per_step[k].append(record)
            final[m] = current

        sweep = self._sweep(chosen, nets, per_step[0]) if self.prune.sweep_tau else []
        layers = self._remove_layers(chosen, final, per_step[-1])
        analysis = self._analysis(chosen, nets, final)
        results = self._results(trained, chosen, validated, nets, per_step, sweep, layers)
        results.update(analysis["summary"])
        results["wall_s"] = time.perf_counter() - start
        results["trainings_run"] = self.trainings_run
        atomic_write_json(self.out / "results.json", results)

        if figures:
            folder = self.out / "figures"
            prune_figures.distance_densities(analysis, folder / "fig2_distance_densities")
            prune_figures.dendrograms(analysis, folder / "fig3_cluster_dendrograms")
            prune_figures.reduction_steps(results, folder / "fig4b_reduction_steps")
            if sweep:
                prune_figures.tau_sweep(results, folder / "fig4a_tau_sweep")
        return results

    def _sweep(
        self, chosen: list[int], nets: list[MLPEnsemble], first_step: list[dict[str, Any]]
    ) -> list[dict[str, Any]]:
        """One reduction step per τ on the trained networks (Figure 4A)."""
        rows = []
        for i, tau in enumerate(self.prune.sweep_taus):
            records = []
            for j, m in enumerate(chosen):
                if abs(float(tau) - float(self.prune.tau)) < 1e-12:
                    records.append(first_step[j])  # the same sample, τ and network: step 1
                    continue
                self.log(f"network {m}: tau sweep {tau:.2f}")
                build = self._prune_builder(
                    nets[m], float(tau), derived_seed(self.dqn.seed, m, _SAMPLE, 0)
                )
                seed = derived_seed(self.dqn.seed, m, _SWEEP_RETRAIN, i)
                record, _ = self._job(f"sweep_tau{tau:.2f}_net{m}", m, nets[m], build, seed)
                records.append(record)
            rows.append({"tau": float(tau), **_aggregate(records)})
        return rows

    def _remove_layers(
        self, chosen: list[int], final: dict[int, MLPEnsemble], last: list[dict[str, Any]]
    ) -> dict[str, Any]:
        """Fold hidden layers away one at a time while the network still revalidates."""
        limit = self.prune.max_layer_removals
        per_network: list[int] = []
        attempts: list[dict[str, Any]] = []
        tried: list[int] = []
        for j, m in enumerate(chosen):
            if limit == 0 or not (last[j]["validated"] or self.prune.include_unvalidated):
                continue
            tried.append(m)
            current = final[m]
            removed = 0
            for r in range(limit):
                if current.n_layers - 1 <= 1:
                    break  # keep one hidden layer
                self.log(f"network {m}: removing layer {r + 1}")
                build = self._fold_builder(current, derived_seed(self.dqn.seed, m, _FOLD_SAMPLE, r))
                seed = derived_seed(self.dqn.seed, m, _FOLD_RETRAIN, r)
                record, retrained = self._job(f"net{m}_fold{r}", m, current, build, seed)
                attempts.append({"removal": r + 1, **record})
                if not record["validated"]:
                    break
                removed += 1
                current = retrained
            per_network.append(removed)
        return {
            "layer_removal_networks": tried,
            "layers_removed_per_network": per_network,
            "layers_removed": float(np.mean(per_network)) if per_network else None,
            "layers_removed_min": min(per_network) if per_network else None,
            "layers_removed_validated": int(bool(per_network) and min(per_network) >= 1),
            "layer_removal_attempts": attempts,
            "max_layer_removals": limit,
        }

    def _analysis(
        self, chosen: list[int], nets: list[MLPEnsemble], final: dict[int, MLPEnsemble]
    ) -> dict[str, Any]:
        """Eq. 2 distances of random (Xavier), trained and pruned networks (Figures 2, 3).

        Trained and pruned networks act on their own greedy episodes; a random network,
        which has no meaningful policy, is recorded on its trained counterpart's episodes
        so that only the weights differ.
        """
        ids = chosen if chosen else list(range(self.dqn.networks))
        kinds: dict[str, dict[str, Any]] = {}
        episodes = self.prune.analysis_episodes
        for kind in ("random", "trained", "pruned"):
            all_pairs: list[np.ndarray] = []
            layer_pairs: dict[int, list[np.ndarray]] = {}
            trees: list[np.ndarray] = []
            widths: tuple[int, ...] = ()
            for idx, m in enumerate(ids):
                seed = derived_seed(self.dqn.seed, m, _ANALYSIS, 0)
                if kind == "pruned":
                    if m not in final:
                        continue
                    net = final[m]
                    obs = self._sample(net, seed, episodes)
                else:
                    obs = self._sample(nets[m], seed, episodes)
                    net = nets[m]
                    if kind == "random":
                        xavier = [derived_seed(self.dqn.seed, m, _RANDOM, 0)]
                        net = MLPEnsemble(net.in_dim, net.widths, net.out_dim, seeds=xavier)
                layers = [a[0] for a in record_activations(net, obs)]
                acts = episode_activations(layers)
                all_pairs.append(pairwise_values(activation_distance(acts)))
                per_layer = activation_distance(acts, layerwise=True, layer_sizes=net.widths)
                for layer, d in enumerate(per_layer):
                    layer_pairs.setdefault(layer, []).append(pairwise_values(d))
                if idx == 0 or not trees:
                    trees = [cluster_tree(d) for d in per_layer]
                    widths = net.widths
            if not all_pairs:
                continue
            kinds[kind] = {
                "all": np.concatenate(all_pairs),
                "layers": [np.concatenate(layer_pairs[k]) for k in sorted(layer_pairs)],
                "trees": trees,
                "widths": widths,
            }
        summary: dict[str, Any] = {}
        for kind, data in kinds.items():
            values = data["all"]
            summary[f"distance_mean_{kind}"] = float(values.mean()) if values.size else None
            summary[f"distance_sd_{kind}"] = float(values.std()) if values.size else None
            summary[f"distance_layer_mean_{kind}"] = [
                float(v.mean()) if v.size else None for v in data["layers"]
            ]
        return {
            "kinds": kinds,
            "summary": summary,
            "tau": float(self.prune.tau),
            "criterion": self.prune.criterion,
        }

    def _results(
        self,
        trained: dict[str, Any],
        chosen: list[int],
        validated: list[bool],
        nets: list[MLPEnsemble],
        per_step: list[list[dict[str, Any]]],
        sweep: list[dict[str, Any]],
        layers: dict[str, Any],
    ) -> dict[str, Any]:
        widths = self.dqn.widths
        io = self.arm.obs_dim + 3 * self.arm.n_joints
        steps = [{"step": k + 1, **_aggregate(records)} for k, records in enumerate(per_step)]
        if chosen:
            note = f"pruned {len(chosen)} of {self.dqn.networks} networks" + (
                f"; networks {[m for m in chosen if not validated[m]]} never passed "
                "validation and were pruned only because include_unvalidated is set"
                if any(not validated[m] for m in chosen)
                else ""
            )
        else:
            note = (
                f"no network passed validation within {self.dqn.budget_episodes} training "
                "episodes, so none was pruned (raise --budget-episodes, or pass "
                "--include-unvalidated to prune them anyway)"
            )
        last = steps[-1] if chosen else None
        initial_successes = [self.evaluate(nets[m], m)[0] for m in chosen]
        results: dict[str, Any] = {
            "n_joints": self.arm.n_joints,
            "width": self.dqn.width,
            "networks": self.dqn.networks,
            "tau": float(self.prune.tau),
            "reduction_steps": self.prune.steps,
            "sample_episodes": self.prune.sample_episodes,
            "analysis_episodes": self.prune.analysis_episodes,
            "retrain_budget_episodes": self.prune.retrain_budget_episodes,
            "validation_episodes": VALIDATION_EPISODES,
            "required_successes": required_successes(),
            "trained_validated": validated,
            "trained_episodes_to_validate": trained["episodes_to_validate"],
            "networks_validated": int(sum(validated)),
            "networks_pruned": chosen,
            "pruned_unvalidated": [m for m in chosen if not validated[m]],
            "note": note,
            "initial_neurons_per_layer": [float(w) for w in widths],
            "initial_total_neurons": float(total_neurons(widths)),
            "initial_total_neurons_with_io": float(total_neurons(widths) + io),
            "initial_accuracy": (
                float(np.mean(initial_successes)) / VALIDATION_EPISODES if chosen else None
            ),
            "final_neurons_per_layer": last["neurons_per_layer"] if last else None,
            "final_total_neurons": last["total_neurons"] if last else None,
            "final_total_neurons_with_io": last["total_neurons"] + io if last else None,
            "final_validated": int(last is not None and last["validated"] == 1.0),
            "steps": steps if chosen else [],
            "sweep": sweep,
            **layers,
            "paper_tau": PAPER_TAU,
            "paper_pruned_shape_512": list(PAPER_PRUNED_SHAPE_512),
            "paper_pruned_total_512": round(sum(PAPER_PRUNED_SHAPE_512), 1),
            "paper_initial_total_neurons_48": PAPER_INITIAL_TOTAL_NEURONS_48,
            "paper_initial_total_neurons_48_note": PAPER_INITIAL_TOTAL_NEURONS_48_NOTE,
            "paper_networks": 20,
            "paper_sample_episodes": 300,
            "paper_analysis_episodes": 500,
        }
        return results


def _aggregate(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over networks of one step's (or τ's) job records, plus the per-network rows."""
    if not records:
        return {
            "neurons_per_layer": [],
            "total_neurons": None,
            "accuracy_before_reduction": None,
            "accuracy_after_reduction": None,
            "episodes_to_revalidate": None,
            "validated": None,
            "episodes_retrained": None,
            "neurons_removed": None,
            "silent_neurons": None,
            "accuracy_change": None,
            "networks": [],
        }
    depth = max(len(r["neurons_per_layer"]) for r in records)
    padded = np.array(
        [
            list(r["neurons_per_layer"]) + [0] * (depth - len(r["neurons_per_layer"]))
            for r in records
        ],
        dtype=np.float64,
    )
    per_layer = padded.mean(axis=0)
    episodes = [r["episodes_to_revalidate"] for r in records if r["validated"]]
    return {
        "neurons_per_layer": [float(v) for v in per_layer],
        "total_neurons": float(per_layer.sum()),
        "accuracy_before_reduction": float(
            np.mean([r["accuracy_before_reduction"] for r in records])
        ),
        "accuracy_after_reduction": float(
            np.mean([r["accuracy_after_reduction"] for r in records])
        ),
        "episodes_to_revalidate": float(np.mean(episodes)) if episodes else None,
        "validated": float(np.mean([bool(r["validated"]) for r in records])),
        # Training episodes spent, failed retrainings (the whole budget) included.
        "episodes_retrained": float(np.mean([r["episodes_retrained"] for r in records])),
        # Hidden neurons the reduction took away, and how many of those were silent
        # (maximum activation 0 on the sample episodes); equal means only silent ones went.
        "neurons_removed": float(
            np.mean([sum(r["neurons_before"]) - r["total_neurons"] for r in records])
        ),
        "silent_neurons": (
            float(np.mean([sum(r["silent_neurons"]) for r in records]))
            if all("silent_neurons" in r for r in records)
            else None
        ),
        # Accuracy after minus before the reduction on the same 300 goals (paired).
        "accuracy_change": float(
            np.mean(
                [r["accuracy_after_reduction"] - r["accuracy_before_reduction"] for r in records]
            )
        ),
        "networks": records,
    }
