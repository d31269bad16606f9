"""The layer-reuse experiment of reaching study III (beyond the paper).

The seed (section 7) argues that well-correlated layers "can be reused on similar tasks
after pretraining" but never tries it. Here networks for the ``reuse_target_joints`` arm
start from layers of a pruned network trained on the ``reuse_source_joints`` arm:

* Layer choice: the mean Eq. 9 layer-wise projection 𝒫 of the source → target mappings
  (the study's cell "a-b"); its diagonal 𝒫_jj is how much of target layer j is read from
  the corresponding source layer. ``best``: the hidden layer with the largest 𝒫_jj,
  ``worst``: the smallest; ``all``: every hidden layer; ``scratch``: none.
* Donor: the first pruned network of the source arm that passed validation after its
  last reduction step (else the first). Every condition uses its hidden
  widths, so only the initial values differ. The output layer (3n outputs) is always
  freshly initialised; the first hidden layer is carried over as the naive input
  transform (:mod:`neuromanip.studies.project.transplant`).
* Seeds: seed s gives every condition the same Xavier draw of the layers not
  transplanted; the ensemble members' exploration and arms differ (member seeds).
* Training: one ``ReachTraining`` ensemble of conditions × seeds networks, default DQN
  settings (the same exploration schedule as from scratch), until each passes the
  validation test or ``reuse_budget_episodes`` are spent. A network that never passes
  counts as the budget (a lower bound) and is reported as censored.
* Statistics (:mod:`neuromanip.studies.project.reuse_stats`): per condition the mean
  episodes-to-validate with a 95 % t interval; the difference to scratch with a Welch t
  interval and a percentile bootstrap interval (10,000 resamples, seeded). Every
  censored run is censored at the same budget τ, so this mean of min(T, τ) is the
  restricted mean time to validation at τ, i.e. the area under the Kaplan–Meier curve
  (no other estimator of it is needed); it is a lower bound of the unrestricted mean.
  Beside it: the fraction validated by the budget with its Clopper–Pearson interval, and
  the log-rank test against scratch (``scipy.stats.logrank`` on right-censored data),
  which uses the order of the passes and does not pretend a censored run passed at the
  budget.

Linear CKA of the same layer pairs (mean over the source → target mappings) is compared
with the projection metrics by Spearman rank correlation over all 36 layer pairs and
over the 6 corresponding pairs.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy import stats

from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.dqn import DQNConfig
from neuromanip.rl.validation import required_successes
from neuromanip.runs import read_jsonl
from neuromanip.studies.project.config import REUSE_CONDITIONS, ProjectConfig
from neuromanip.studies.project.mapping import mapping_record, target_inputs
from neuromanip.studies.project.networks import ArmNetworks, revalidated_ids
from neuromanip.studies.project.reuse_stats import bootstrap, logrank_p, t_interval, welch
from neuromanip.studies.project.summary import cka_agreement, summarise_cell
from neuromanip.studies.project.transplant import choose_layers, transplant
from neuromanip.studies.prune.seeds import derived_seed
from neuromanip.studies.reach.training import ReachTraining, episodes_to_pass

CONDITIONS = REUSE_CONDITIONS
_REUSE_INIT, _REUSE_TRAIN, _BOOTSTRAP = 21, 22, 23


def run_reuse(
    out: Path,
    config: ProjectConfig,
    arms: Mapping[int, ArmNetworks],
    *,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The reuse experiment (module docstring); its run folder is ``out/reuse``."""
    say = log or (lambda _line: None)
    n_s, n_t = config.reuse_source_joints, config.reuse_target_joints
    source, target = arms[n_s], arms[n_t]
    if not source.nets or not target.nets:
        return {"note": f"no validated pruned networks on the {n_s}- or {n_t}-joint arm"}
    records = []
    for j, net in enumerate(target.nets):
        inputs = target_inputs(config, net, n_t, target.ids[j])
        for i in range(len(source.nets)):
            records.append(mapping_record(out, config, arms, n_s, i, n_t, j, inputs))
    cell = summarise_cell(records)
    best, worst = choose_layers(cell["layer_projection"])
    donor_index = _donor_index(source)
    donor = source.nets[donor_index]
    layers = {
        "scratch": [],
        "best": [best],
        "worst": [worst],
        "all": list(range(len(donor.widths))),
    }
    arm = config.arm_config(n_t)
    seeds = config.reuse_seeds
    members: list[dict[str, torch.Tensor]] = []
    for condition in CONDITIONS:
        for s in range(seeds):
            init = MLPEnsemble(
                arm.obs_dim,
                donor.widths,
                3 * n_t,
                seeds=[derived_seed(config.seed, _REUSE_INIT, s)],
            )
            members.append(transplant(donor, init.state_dict(), layers[condition], n_s, n_t))
    state = {k: torch.cat([m[k] for m in members]) for k in members[0]}
    dqn = DQNConfig(
        hidden_widths=tuple(donor.widths),
        networks=len(members),
        seed=derived_seed(config.seed, _REUSE_TRAIN, 0),
        budget_episodes=config.reuse_budget_episodes,
        **dict(config.dqn_overrides),
    )
    folder = out / "reuse" / "train"
    done = folder / "results.json"
    if done.exists():
        trained = dict(json.loads(done.read_text()))
    else:
        say(
            f"  training {len(members)} networks ({n_t} joints, widths {list(donor.widths)}): "
            f"{len(CONDITIONS)} conditions x {seeds} seeds"
        )
        training = ReachTraining(
            arm,
            dqn,
            folder,
            resume=(folder / "config.json").exists(),
            transfer_episodes=0,
            initial_state=state,
        )
        trained = training.run()
    summary = _summary(config, cell, layers, donor, trained, source.ids[donor_index])
    # The validation curves: informative also when every run is censored at the budget.
    summary.update({f"curve_{k}": v for k, v in reuse_progress(out, config).items()})
    return summary


def _donor_index(source: ArmNetworks) -> int:
    """The first source network that passed validation after its last reduction step
    (the first network if none did)."""
    passed = revalidated_ids(source.prune_results)
    return next((k for k, m in enumerate(source.ids) if m in passed), 0)


def _summary(
    config: ProjectConfig,
    cell: Mapping[str, Any],
    layers: Mapping[str, list[int]],
    donor: MLPEnsemble,
    trained: Mapping[str, Any],
    donor_id: int,
) -> dict[str, Any]:
    seeds = config.reuse_seeds
    budget = config.reuse_budget_episodes
    episodes = episodes_to_pass(dict(trained))
    result: dict[str, Any] = {
        "source_joints": config.reuse_source_joints,
        "target_joints": config.reuse_target_joints,
        "donor_network": donor_id,
        "widths": list(donor.widths),
        "seeds": seeds,
        "budget_episodes": budget,
        "best_layer": layers["best"][0] + 1,
        "worst_layer": layers["worst"][0] + 1,
        "layer_projection_diagonal": np.diag(
            np.asarray(cell["layer_projection"], dtype=np.float64)
        ).tolist(),
    }
    values: dict[str, np.ndarray] = {}
    for c, condition in enumerate(CONDITIONS):
        raw = episodes[c * seeds : (c + 1) * seeds]
        arr = np.asarray([budget if e is None else e for e in raw], dtype=np.float64)
        values[condition] = arr
        lo, hi = t_interval(arr)
        result[f"{condition}_episodes"] = [None if e is None else int(e) for e in raw]
        result[f"{condition}_censored"] = int(sum(e is None for e in raw))
        passed = len(raw) - result[f"{condition}_censored"]
        interval = stats.binomtest(passed, len(raw)).proportion_ci()
        result[f"{condition}_validated_fraction"] = passed / len(raw)
        result[f"{condition}_validated_fraction_ci95_low"] = float(interval.low)
        result[f"{condition}_validated_fraction_ci95_high"] = float(interval.high)
        result[f"{condition}_episodes_mean"] = float(arr.mean())
        result[f"{condition}_episodes_ci95_low"] = lo
        result[f"{condition}_episodes_ci95_high"] = hi
    for condition in CONDITIONS[1:]:
        lo, hi, p = welch(values[condition], values["scratch"])
        b_lo, b_hi = bootstrap(
            values[condition], values["scratch"], derived_seed(config.seed, _BOOTSTRAP, 0)
        )
        result[f"{condition}_minus_scratch_mean"] = float(
            values[condition].mean() - values["scratch"].mean()
        )
        result[f"{condition}_minus_scratch_welch_ci95_low"] = lo
        result[f"{condition}_minus_scratch_welch_ci95_high"] = hi
        result[f"{condition}_minus_scratch_welch_p"] = p
        result[f"{condition}_minus_scratch_bootstrap_ci95_low"] = b_lo
        result[f"{condition}_minus_scratch_bootstrap_ci95_high"] = b_hi
        result[f"{condition}_vs_scratch_logrank_p"] = logrank_p(
            result[f"{condition}_episodes"], result["scratch_episodes"], budget
        )
    agreement = cka_agreement(cell)
    result.update(agreement)
    for key in (
        "cka_vs_projection_all_pairs",
        "cka_vs_projection_diagonal",
        "cka_vs_layer_error_all_pairs",
        "cka_vs_layer_error_diagonal",
        "projection_vs_layer_error_all_pairs",
    ):
        if key in agreement:
            result[f"{key}_rho"] = agreement[key]["rho"]
    if "cka_diagonal" in agreement:
        cka_diag = np.asarray(agreement["cka_diagonal"], dtype=np.float64)
        result["cka_best_layer"] = int(np.nanargmax(cka_diag)) + 1
        result["cka_worst_layer"] = int(np.nanargmin(cka_diag)) + 1
    result["conditions"] = {c: layers[c] for c in CONDITIONS}
    return result


def reuse_progress(out: Path, config: ProjectConfig) -> dict[str, Any]:
    """What an unfinished reuse training shows so far (read from ``reuse/train``).

    Per condition: networks validated, episodes to validate (None: not yet), and the mean
    validation successes (of 300) at the last validation, with its 95 % t interval.
    """
    lines = [
        r
        for r in read_jsonl(out / "reuse" / "train" / "metrics.jsonl")
        if "validation_successes" in r
    ]
    if not lines:
        return {"validations": 0}
    seeds = config.reuse_seeds
    table = np.array([r["validation_successes"] for r in lines], dtype=np.float64)
    # A network that passed and left the batch is no longer validated (null): it keeps
    # its last (passing) count.
    for row in range(1, len(table)):
        gap = np.isnan(table[row])
        table[row, gap] = table[row - 1, gap]
    episodes = np.array([r["episodes"] for r in lines])
    passed = table >= required_successes()
    result: dict[str, Any] = {"validations": len(lines), "episodes_so_far": int(episodes[-1])}
    for c, condition in enumerate(CONDITIONS):
        cols = range(c * seeds, (c + 1) * seeds)
        first = [
            int(episodes[np.argmax(passed[:, k])]) if passed[:, k].any() else None for k in cols
        ]
        last = table[-1, c * seeds : (c + 1) * seeds]
        lo, hi = t_interval(last)
        result[f"{condition}_validated"] = int(sum(e is not None for e in first))
        result[f"{condition}_episodes_to_validate"] = first
        result[f"{condition}_last_successes_mean"] = float(last.mean())
        result[f"{condition}_last_successes_ci95"] = [lo, hi]
        # Area under the validation curve (mean successes over all validations so far).
        result[f"{condition}_mean_successes_over_training"] = float(
            table[:, c * seeds : (c + 1) * seeds].mean()
        )
    # Learning curves for the figure, at most ~250 validations (every k-th and the last).
    rows = np.unique(np.r_[np.arange(0, len(lines), max(1, len(lines) // 250)), len(lines) - 1])
    result["curve_episodes"] = episodes[rows].tolist()
    for c, condition in enumerate(CONDITIONS):
        block = table[rows, c * seeds : (c + 1) * seeds]
        result[f"{condition}_successes_curve"] = block.mean(axis=1).tolist()
        result[f"{condition}_validated_curve"] = (
            np.maximum.accumulate(passed[:, c * seeds : (c + 1) * seeds], axis=0)[rows]
            .mean(axis=1)
            .tolist()
        )
    scratch = table[-1, :seeds]
    for c, condition in enumerate(CONDITIONS[1:], start=1):
        lo, hi, p = welch(table[-1, c * seeds : (c + 1) * seeds], scratch)
        result[f"{condition}_minus_scratch_last_successes_welch_ci95"] = [lo, hi]
        result[f"{condition}_minus_scratch_last_successes_welch_p"] = p
        auc = table[:, c * seeds : (c + 1) * seeds].mean(axis=0)
        lo, hi, p = welch(auc, table[:, :seeds].mean(axis=0))
        result[f"{condition}_minus_scratch_mean_successes_welch_ci95"] = [lo, hi]
        result[f"{condition}_minus_scratch_mean_successes_welch_p"] = p
    return result
