"""The paper's optimum (section 2, step 5; section 2.3.1): per hardness class, the action
with the highest expected reward r = −2 S(x) + 1, estimated on the simulator.

"It chose the most optimal grasping action 97.5 % of the experimental trials": the
learner sees only r (step 5), so the optimum it can find is the action r ranks best.
Each (class, action)'s expected r is estimated from ``expected_reward_trials`` fresh
grasp trials per training object and action (their own seeded stream, never replayed by
the learners), each sensed ``REPLAY_DRAWS`` times and read by the trained slip network; a
class's value is the mean over its training objects (the learner meets them equally
often), its standard error from the trials' spread (placement and sensor noise).

Ties: an action whose expected r lies within ``TIE_Z`` standard errors (of the
difference) of the best one is tied with it, and choosing any tied action counts as
choosing the optimum. Exact ties are common: every firm grasp reads 1 on all three
fingers at both time steps, the same 6 inputs, so the same S(x) and the same r.

Beyond the paper: the same estimate of r_λ = r − λ g (g the mean finger reading at
release / 127) for each λ of ``grip_cost_scan`` says whether a reward that sees grip
force would single out the strict optimum (the least-force holding grasp,
``ground_truth.py``); "vision" repeats the scan with the trial's slip label (the
camera's "visual feedback" the slip network learnt from) in place of S(x).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.nets.rpn import N_GRASP_ACTIONS
from neuromanip.nets.slip_mlp import SlipMLP
from neuromanip.run_folder import Progress
from neuromanip.runs import load_checkpoint, save_checkpoint
from neuromanip.sim.grasp.hand import GraspHand, GraspHandConfig
from neuromanip.sim.grasp.tactile import TactileConfig
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.data import N_TRAIN, OBJECTS, TraceBank, stream_rng
from neuromanip.studies.grasp.ground_truth import trial_outcomes
from neuromanip.studies.grasp.replay import sense_trials

TIE_Z = 2.0
"""Standard errors of the difference within which two expected rewards count as tied."""
REWARD_STREAM = 80
"""The seeded stream of the estimate's placements (its sensor noise: sub-stream 1)."""
REWARD_KIND = "grasp-reward-trials"
PAPER_OPTIMUM_DEFINITION = (
    "paper's optimum (paper_optimum_rate_after_15): per hardness class, the actions tied "
    "for the highest expected r = -2 S(x) + 1, estimated from expected_reward_trials fresh "
    "simulator trials per training object and action; an action within 2 standard errors "
    "of the best is tied with it, and choosing any tied action counts as optimal"
)


def simulate_reward_trials(
    config: GraspStudyConfig, hand: GraspHand, progress: Progress
) -> TraceBank:
    """``expected_reward_trials`` grasp trials per training object and action, with
    placements from their own seeded stream."""
    rng = stream_rng(config.seed, REWARD_STREAM)
    records = []
    for o in range(N_TRAIN):
        spec = OBJECTS[o]
        progress(f"expected-reward trials {spec.name}")
        for action in range(N_GRASP_ACTIONS):
            for rep in range(config.expected_reward_trials):
                trace = hand.grasp(spec, action, offset_m=hand.draw_offset(rng))
                records.append((o, action, rep, trace))
    return TraceBank.stack(records, records[0][3].release_sample)


def save_reward_trials(path: Path, bank: TraceBank) -> None:
    """Write the estimate's trials to a checkpoint."""
    meta = {"release_sample": bank.release_sample}
    save_checkpoint(path, bank.tensors("reward"), meta, kind=REWARD_KIND)


def load_reward_trials(path: Path) -> TraceBank:
    """The trials saved by ``save_reward_trials``."""
    tensors, meta = load_checkpoint(path, kind=REWARD_KIND)
    return TraceBank.from_tensors(tensors, "reward", meta["release_sample"])


@dataclasses.dataclass
class Estimate:
    """Expected value, its standard error and the trials behind it, per (class, action);
    NaN (0 trials) for classes without training objects."""

    mean: np.ndarray
    se: np.ndarray
    trials: np.ndarray


def class_estimate(
    per_trial: np.ndarray,
    object_index: np.ndarray,
    action: np.ndarray,
    object_class: np.ndarray,
    n_classes: int,
) -> Estimate:
    """The mean of ``per_trial`` per (class, action): the mean over the class's objects of
    each object's trial mean (objects weighted equally, as the learner meets them), with
    SE = √(Σ_o s_o² / n_o) / n_objects."""
    mean = np.full((n_classes, N_GRASP_ACTIONS), np.nan)
    se = np.full((n_classes, N_GRASP_ACTIONS), np.nan)
    trials = np.zeros((n_classes, N_GRASP_ACTIONS), dtype=np.int64)
    for c in range(n_classes):
        objs = [o for o in range(N_TRAIN) if object_class[o] == c]
        if not objs:
            continue
        for a in range(N_GRASP_ACTIONS):
            rows = [per_trial[(object_index == o) & (action == a)] for o in objs]
            mean[c, a] = float(np.mean([v.mean() for v in rows]))
            var = sum(v.var(ddof=1) / len(v) for v in rows)
            se[c, a] = float(np.sqrt(var)) / len(objs)
            trials[c, a] = sum(len(v) for v in rows)
    return Estimate(mean, se, trials)


def tied_best(mean: np.ndarray, se: np.ndarray, z: float = TIE_Z) -> np.ndarray:
    """(classes, actions) mask of the actions tied for the highest mean: within ``z``
    standard errors of the difference from the best, √(se_best² + se_a²) (``z = 0``: only
    the actions whose estimate equals the highest); rows of NaN (classes without data)
    are all False."""
    best = np.zeros(mean.shape, dtype=bool)
    for c, row in enumerate(mean):
        if np.isnan(row).all():
            continue
        b = int(np.nanargmax(row))
        tol = z * np.sqrt(se[c, b] ** 2 + se[c] ** 2)
        best[c] = row[b] - row <= tol + 1e-12
    return best


def margins(est: Estimate, best: np.ndarray) -> dict[str, list[float | None]]:
    """Per class: best − second-best expected r (0 for an exact tie), best − the best
    action outside the tied set (None when all are tied) and that difference's SE."""
    n = len(est.mean)
    second, outside, outside_se = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    for c, row in enumerate(est.mean):
        if np.isnan(row).all():
            continue
        order = np.argsort(-row)
        second[c] = row[order[0]] - row[order[1]]
        rest = np.flatnonzero(~best[c])
        if len(rest):
            runner = int(rest[np.argmax(row[rest])])
            outside[c] = row[order[0]] - row[runner]
            outside_se[c] = np.hypot(est.se[c, order[0]], est.se[c, runner])
    return {
        "expected_reward_best_minus_second_per_class": _as_list(second[None])[0],
        "paper_optimum_margin_per_class": _as_list(outside[None])[0],
        "paper_optimum_margin_se_per_class": _as_list(outside_se[None])[0],
    }


def _as_list(values: np.ndarray, digits: int = 4) -> list[list[float | None]]:
    """A (classes, actions) array as rounded lists, NaN as None."""
    return [[None if np.isnan(v) else round(float(v), digits) for v in row] for row in values]


def _lead(row: np.ndarray, action: int) -> float:
    """How far ``row[action]`` lies above the best other entry (negative: below it)."""
    return float(row[action] - np.max(np.delete(row, action)))


def grip_scan(
    r: np.ndarray,
    g: np.ndarray,
    bank: TraceBank,
    object_class: np.ndarray,
    strict: np.ndarray,
    lambdas: tuple[float, ...],
) -> tuple[dict[str, dict[str, float]], float]:
    """Per λ: the classes whose r_λ = r − λ g estimates the strict optimum above every
    other action ("first"), those where it is among the tied best ("in_best"), and its
    mean lead over the best other action ("lead", negative where it trails); and the λ
    ranking it first in the most classes, with the widest lead among those (the margin a
    learner has to find it by)."""
    n_classes = len(strict)
    trained = set(np.asarray(object_class)[:N_TRAIN].tolist())
    classes = [c for c in range(n_classes) if strict[c] >= 0 and c in trained]
    scan: dict[str, dict[str, float]] = {}
    chosen, most = lambdas[0], (-1.0, -np.inf)
    for lam in sorted(lambdas):
        est = class_estimate(r - lam * g, bank.object_index, bank.action, object_class, n_classes)
        best = tied_best(est.mean, est.se)
        leads = [_lead(est.mean[c], int(strict[c])) for c in classes]
        first = sum(lead > 0 for lead in leads)
        in_best = sum(bool(best[c, strict[c]]) for c in classes)
        lead = round(float(np.mean(leads)), 4)
        scan[f"{lam:g}"] = {"first": first, "in_best": in_best, "lead": lead}
        if (first, lead) > most:
            chosen, most = lam, (first, lead)
    return scan, float(chosen)


def expected_reward(
    bank: TraceBank,
    sdn: SlipMLP,
    hand: GraspHandConfig,
    tactile: TactileConfig,
    object_class: np.ndarray,
    strict: np.ndarray,
    config: GraspStudyConfig,
) -> dict[str, Any]:
    """The expected r of every (class, action) from ``bank``, the paper's optimum (the
    tied best) per class with its margins, and the grip-cost scans (``strict``: the
    strict optimum per class, -1 for none)."""
    n_classes = len(strict)
    slip, grip = sense_trials(bank, sdn, tactile, stream_rng(config.seed, REWARD_STREAM, 1))
    # Step 5 on every noise draw, averaged per trial: r = −2 S(x) + 1.
    r = (1.0 - 2.0 * slip).mean(axis=1)
    g = grip.mean(axis=1)
    # Beyond the paper: the same reward from the trial's slip label ("visual feedback").
    slipped, _, _ = trial_outcomes(bank, hand)
    r_vision = 1.0 - 2.0 * slipped.astype(np.float64)
    est = class_estimate(r, bank.object_index, bank.action, object_class, n_classes)
    best = tied_best(est.mean, est.se)
    top = tied_best(est.mean, est.se, z=0.0)
    scan, lam = grip_scan(r, g, bank, object_class, strict, config.grip_cost_scan)
    seen, lam_seen = grip_scan(r_vision, g, bank, object_class, strict, config.grip_cost_scan)
    paper_r, _ = grip_scan(r, g, bank, object_class, strict, (0.0,))
    classes = [c for c in range(n_classes) if not np.isnan(est.mean[c]).all()]
    return {
        "paper_optimum_definition": PAPER_OPTIMUM_DEFINITION,
        "expected_reward_trials_per_object_action": config.expected_reward_trials,
        "expected_reward_trials_per_class_action": [int(row[0]) for row in est.trials],
        "expected_reward_per_class_action": _as_list(est.mean),
        "expected_reward_se_per_class_action": _as_list(est.se),
        "paper_optimum_actions_per_class": [
            np.flatnonzero(best[c]).tolist() if c in classes else None for c in range(n_classes)
        ],
        "paper_optimum_top_actions_per_class": [
            np.flatnonzero(top[c]).tolist() if c in classes else None for c in range(n_classes)
        ],
        "paper_optimum_tied_actions_mean": float(np.mean([best[c].sum() for c in classes])),
        **margins(est, best),
        "classes_where_expected_reward_ranks_strict_first": int(
            sum(bool(best[c, strict[c]]) for c in classes if strict[c] >= 0)
        ),
        "reward_classes_ranking_strict_first": paper_r["0"]["first"],
        "grip_cost_scan": scan,
        "grip_cost_for_strict_optimum": lam,
        "grip_reward_classes_ranking_strict_first": scan[f"{lam:g}"]["first"],
        "vision_grip_cost_scan": seen,
        "vision_grip_cost_for_strict_optimum": lam_seen,
        "vision_grip_reward_classes_ranking_strict_first": seen[f"{lam_seen:g}"]["first"],
    }


def paper_goals(results: dict[str, Any], n_classes: int) -> dict[str, np.ndarray]:
    """The paper's optimum as (classes, actions) masks from ``expected_reward``'s results:
    "paper" (tied within noise) and "paper_top" (equal to the highest estimate)."""
    out = {}
    for goal, key in (
        ("paper", "paper_optimum_actions_per_class"),
        ("paper_top", "paper_optimum_top_actions_per_class"),
    ):
        mask = np.zeros((n_classes, N_GRASP_ACTIONS), dtype=bool)
        for c, actions in enumerate(results[key]):
            if actions:
                mask[c, actions] = True
        out[goal] = mask
    return out
