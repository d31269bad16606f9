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
  freshly initialised. The first hidden layer's inputs differ between arms (Eq. 1 has
  2n + 2 entries); its weights are carried over as the *naive* input transform (the
  balanced one is not linear): rows of joints both arms have and of the goal are copied,
  a source joint the target lacks sits at angle 0, so its cos row (cos 0 = 1) is added
  to the bias and its sin row dropped. Then the transplanted layer computes exactly what
  the source layer computes on naive-transformed inputs (``tests/test_project_study.py``).
* Seeds: seed s gives every condition the same Xavier draw of the layers not
  transplanted; the ensemble members' exploration and arms differ (member seeds).
* Training: one ``ReachTraining`` ensemble of conditions × seeds networks, default DQN
  settings (the same exploration schedule as from scratch), until each passes the
  validation test or ``reuse_budget_episodes`` are spent. A network that never passes
  counts as the budget (a lower bound) and is reported as censored.
* Statistics: per condition the mean episodes-to-validate with a 95 % t interval; the
  difference to scratch with a Welch t interval and a percentile bootstrap interval
  (10,000 resamples, seeded). Every censored run is censored at the same budget τ, so
  this mean of min(T, τ) is the restricted mean time to validation at τ, i.e. the area
  under the Kaplan–Meier curve (no other estimator of it is needed); it is a lower bound
  of the unrestricted mean. Beside it: the fraction validated by the budget with its
  Clopper–Pearson interval, and the log-rank test against scratch
  (``scipy.stats.logrank`` on right-censored data), which uses the order of the passes
  and does not pretend a censored run passed at the budget.

Linear CKA of the same layer pairs (mean over the source → target mappings) is compared
with the projection metrics by Spearman rank correlation over all 36 layer pairs and
over the 6 corresponding pairs.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from scipy import stats

from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.dqn import DQNConfig
from neuromanip.studies.prune.study import derived_seed
from neuromanip.studies.reach.training import ReachTraining

if TYPE_CHECKING:
    from neuromanip.studies.project.study import ArmNetworks, ProjectConfig

CONDITIONS = ("scratch", "best", "worst", "all")
_REUSE_INIT, _REUSE_TRAIN, _BOOTSTRAP = 21, 22, 23


def transplant_first_layer(
    weight: torch.Tensor, bias: torch.Tensor, source_joints: int, target_joints: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Input-layer weights (2 n_s + 2, w) and bias (1, w) of a source network as weights
    (2 n_t + 2, w) and bias for a target arm, equal to the naive input transform.

    Eq. 1 layout [sin θ1, cos θ1, …, sin θn, cos θn, x*, y*]; joints 1 … min(n_s, n_t) and
    the goal are copied, source joints beyond the target's are at angle 0 (their cos row
    joins the bias), target joints beyond the source's get zero weights.
    """
    common = min(source_joints, target_joints)
    out = torch.zeros(2 * target_joints + 2, weight.shape[1], dtype=weight.dtype)
    out[: 2 * common] = weight[: 2 * common]
    out[-2:] = weight[-2:]
    new_bias = bias.clone()
    for k in range(target_joints, source_joints):
        new_bias = new_bias + weight[2 * k + 1]
    return out, new_bias


def transplant(
    donor: MLPEnsemble,
    base: dict[str, torch.Tensor],
    layers: list[int],
    source_joints: int,
    target_joints: int,
) -> dict[str, torch.Tensor]:
    """One-member state ``base`` with hidden layers ``layers`` (0-based) taken from
    ``donor``: layer h's incoming weights ``weight{h}`` and ``bias{h}``."""
    state = {k: v.clone() for k, v in base.items()}
    for h in layers:
        w, b = donor.weight(h)[0].detach(), donor.bias(h)[0].detach()
        if h == 0:
            w, b = transplant_first_layer(w, b, source_joints, target_joints)
        if tuple(state[f"weight{h}"].shape[1:]) != tuple(w.shape):
            raise ValueError(f"layer {h}: donor shape {tuple(w.shape)} does not fit")
        state[f"weight{h}"][0] = w
        state[f"bias{h}"][0] = b
    return state


def choose_layers(layer_projection: list[list[float | None]]) -> tuple[int, int]:
    """(best, worst) 0-based hidden layers by the diagonal of the mean 𝒫."""
    P = np.asarray(layer_projection, dtype=np.float64)
    diag = np.nan_to_num(np.diag(P), nan=-np.inf)
    best = int(np.argmax(diag))
    worst = int(np.argmin(np.where(np.isfinite(diag), diag, np.inf)))
    return best, worst


def _t_interval(values: np.ndarray) -> tuple[float | None, float | None]:
    if values.size < 2:
        return None, None
    half = stats.t.ppf(0.975, values.size - 1) * values.std(ddof=1) / math.sqrt(values.size)
    return float(values.mean() - half), float(values.mean() + half)


def _welch(x: np.ndarray, y: np.ndarray) -> tuple[float | None, float | None, float | None]:
    """Mean difference x − y with its Welch 95 % interval and two-sided p value."""
    if x.size < 2 or y.size < 2:
        return None, None, None
    vx, vy = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se = math.sqrt(vx + vy)
    diff = float(x.mean() - y.mean())
    if se == 0.0:
        return diff, diff, None
    dof = (vx + vy) ** 2 / (vx**2 / (x.size - 1) + vy**2 / (y.size - 1))
    half = float(stats.t.ppf(0.975, dof) * se)
    p = float(2.0 * stats.t.sf(abs(diff) / se, dof))
    return diff - half, diff + half, p


def _bootstrap(x: np.ndarray, y: np.ndarray, seed: int) -> tuple[float | None, float | None]:
    if x.size < 2 or y.size < 2:
        return None, None
    rng = np.random.default_rng(seed)
    diffs = rng.choice(x, size=(10_000, x.size)).mean(axis=1) - rng.choice(
        y, size=(10_000, y.size)
    ).mean(axis=1)
    lo, hi = np.percentile(diffs, [2.5, 97.5])
    return float(lo), float(hi)


def censored_episodes(raw: list[int | None], budget_episodes: int) -> stats.CensoredData:
    """Episodes-to-validate as right-censored data: None (never passed) is censored at
    the budget shared by every run."""
    passed = [float(e) for e in raw if e is not None]
    return stats.CensoredData(
        uncensored=passed, right=[float(budget_episodes)] * (len(raw) - len(passed))
    )


def logrank_p(x: list[int | None], y: list[int | None], budget_episodes: int) -> float | None:
    """Two-sided log-rank p value of two conditions' episodes-to-validate (None: censored
    at the budget); None when no run of either passed (the test is then undefined)."""
    if all(e is None for e in [*x, *y]):
        return None
    data = (censored_episodes(v, budget_episodes) for v in (x, y))
    return float(stats.logrank(*data).pvalue)


def _spearman(x: np.ndarray, y: np.ndarray) -> dict[str, float | int | None]:
    keep = np.isfinite(x) & np.isfinite(y)
    if keep.sum() < 3:
        return {"rho": None, "p": None, "n": int(keep.sum())}
    res = stats.spearmanr(x[keep], y[keep])
    return {"rho": float(res.statistic), "p": float(res.pvalue), "n": int(keep.sum())}


def cka_agreement(cell: Mapping[str, Any]) -> dict[str, Any]:
    """Spearman rank correlation of mean CKA with 𝒫 and with −Ē over the layer pairs."""
    out: dict[str, Any] = {}
    if cell.get("layer_cka") is None or cell.get("layer_projection") is None:
        return out
    cka = np.asarray(cell["layer_cka"], dtype=np.float64)
    proj = np.asarray(cell["layer_projection"], dtype=np.float64)
    out["cka_vs_projection_all_pairs"] = _spearman(cka.ravel(), proj.ravel())
    out["cka_vs_projection_diagonal"] = _spearman(np.diag(cka), np.diag(proj))
    if cell.get("layer_error") is not None:
        err = np.asarray(cell["layer_error"], dtype=np.float64)
        out["cka_vs_layer_error_all_pairs"] = _spearman(cka.ravel(), -err.ravel())
        out["cka_vs_layer_error_diagonal"] = _spearman(np.diag(cka), -np.diag(err))
        out["projection_vs_layer_error_all_pairs"] = _spearman(proj.ravel(), -err.ravel())
    out["cka_diagonal"] = np.diag(cka).tolist()
    out["projection_diagonal"] = np.diag(proj).tolist()
    return out


def run_reuse(
    out: Path,
    config: ProjectConfig,
    arms: Mapping[int, ArmNetworks],
    *,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The reuse experiment (module docstring); its run folder is ``out/reuse``."""
    from neuromanip.studies.project.study import mapping_record, summarise_cell, target_inputs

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
    from neuromanip.studies.project.study import revalidated_ids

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
    episodes = list(trained["episodes_to_validate"])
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
        lo, hi = _t_interval(arr)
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
        lo, hi, p = _welch(values[condition], values["scratch"])
        b_lo, b_hi = _bootstrap(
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
    from neuromanip.runs import read_jsonl

    lines = [
        r
        for r in read_jsonl(out / "reuse" / "train" / "metrics.jsonl")
        if "validation_successes" in r
    ]
    if not lines:
        return {"validations": 0}
    seeds = config.reuse_seeds
    table = np.array([r["validation_successes"] for r in lines], dtype=np.float64)
    episodes = np.array([r["episodes"] for r in lines])
    from neuromanip.rl.validation import required_successes

    passed = table >= required_successes()
    result: dict[str, Any] = {"validations": len(lines), "episodes_so_far": int(episodes[-1])}
    for c, condition in enumerate(CONDITIONS):
        cols = range(c * seeds, (c + 1) * seeds)
        first = [
            int(episodes[np.argmax(passed[:, k])]) if passed[:, k].any() else None for k in cols
        ]
        last = table[-1, c * seeds : (c + 1) * seeds]
        lo, hi = _t_interval(last)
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
        lo, hi, p = _welch(table[-1, c * seeds : (c + 1) * seeds], scratch)
        result[f"{condition}_minus_scratch_last_successes_welch_ci95"] = [lo, hi]
        result[f"{condition}_minus_scratch_last_successes_welch_p"] = p
        auc = table[:, c * seeds : (c + 1) * seeds].mean(axis=0)
        lo, hi, p = _welch(auc, table[:, :seeds].mean(axis=0))
        result[f"{condition}_minus_scratch_mean_successes_welch_ci95"] = [lo, hi]
        result[f"{condition}_minus_scratch_mean_successes_welch_p"] = p
    return result
