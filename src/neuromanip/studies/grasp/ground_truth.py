"""The simulator's ground truth of the grasp study: which action is optimal per class.

A grasp *succeeds* if the object does not slip (falls less than ``slip_threshold_m``
after release) and is not crushed (compression ≤ its ``crush_strain`` × radius). The
optimal action of a hardness class is the one with the least mean grip force among the
actions whose success rate over the class's training trials is at least
``success_rate_required`` (0.95); if none reaches it, the one with the highest success
rate. A class without training trials has no optimal action (null in results.json).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from neuromanip.nets.rpn import N_GRASP_ACTIONS
from neuromanip.sim.grasp.hand import GraspHandConfig, trial_slipped
from neuromanip.studies.grasp.data import N_TRAIN, OBJECTS, TraceBank

OPTIMUM_DEFINITION = (
    "strict optimum (optimal_grasp_rate_after_15): per hardness class, the action of least "
    "mean grip force among those that hold without slip and without crushing in at least "
    "success_rate_required of the class's training trials (simulator ground truth)"
)


@dataclasses.dataclass
class GroundTruth:
    """Per class (rows) and action (columns): success rate, hold rate, mean grip force;
    the optimal action per class (-1: none) and the actions that are good enough."""

    success_rate: np.ndarray
    hold_rate: np.ndarray
    grip_n: np.ndarray
    optimal: np.ndarray
    success_ok: np.ndarray
    no_slip_ok: np.ndarray
    results: dict[str, Any]
    trial_slipped: np.ndarray
    """Per recorded trial: the object slipped (the "visual feedback" label)."""


def trial_outcomes(
    trials: TraceBank, hand: GraspHandConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per trial: slipped, crushed, and the grip force (N) just before release."""
    slipped = np.array([trial_slipped(trials.trace(i), hand) for i in range(len(trials))])
    crush_limit = np.array(
        [OBJECTS[o].crush_strain * hand.object_radius_m for o in trials.object_index]
    )
    crushed = trials.compression_m.max(axis=1) > crush_limit
    return slipped, crushed, trials.grip_n[:, trials.release - 1]


def _per_object(
    trials: TraceBank, success: np.ndarray, slipped: np.ndarray, grip: np.ndarray
) -> dict[str, Any]:
    """Every object's success, slip, grip force and compression per action."""
    out = {}
    for o, spec in enumerate(OBJECTS):
        mine = [(trials.object_index == o) & (trials.action == a) for a in range(N_GRASP_ACTIONS)]
        out[spec.name] = {
            "success_rate": [float(success[m].mean()) for m in mine],
            "slip_rate": [float(slipped[m].mean()) for m in mine],
            "grip_n": [float(grip[m].mean()) for m in mine],
            "max_compression_mm": [float(1000 * trials.compression_m[m].max()) for m in mine],
        }
    return out


def ground_truth(
    trials: TraceBank,
    object_class: np.ndarray,
    n_classes: int,
    hand: GraspHandConfig,
    success_rate_required: float,
) -> GroundTruth:
    """Success rates per class and action, mean grip forces, and the optimal actions."""
    slipped, crushed, grip = trial_outcomes(trials, hand)
    success = ~slipped & ~crushed
    rate = np.full((n_classes, N_GRASP_ACTIONS), np.nan)
    hold = np.full((n_classes, N_GRASP_ACTIONS), np.nan)
    force = np.full((n_classes, N_GRASP_ACTIONS), np.nan)
    optimal = np.full(n_classes, -1)
    train_trial = trials.object_index < N_TRAIN
    trial_class = object_class[trials.object_index]
    need = success_rate_required
    for c in range(n_classes):
        for a in range(N_GRASP_ACTIONS):
            mask = train_trial & (trial_class == c) & (trials.action == a)
            if mask.any():
                rate[c, a] = success[mask].mean()
                hold[c, a] = (~slipped[mask]).mean()
                force[c, a] = grip[mask].mean()
        if np.isnan(rate[c]).all():
            continue
        ok = rate[c] >= need
        if ok.any():
            optimal[c] = int(np.flatnonzero(ok)[np.argmin(force[c][ok])])
        else:
            optimal[c] = int(np.nanargmax(rate[c]))
    success_ok = np.nan_to_num(rate, nan=0.0) >= need
    no_slip_ok = np.nan_to_num(hold, nan=0.0) >= need
    results = {
        "grasp_optimum_definition": OPTIMUM_DEFINITION,
        "optimal_action_per_class": [int(a) if a >= 0 else None for a in optimal],
        "success_rate_per_class": rate.round(4).tolist(),
        "grip_force_n_per_class": force.round(3).tolist(),
        "trial_slip_fraction": float(slipped.mean()),
        "trial_crush_fraction": float(crushed.mean()),
        "ground_truth_per_object": _per_object(trials, success, slipped, grip),
        "successful_actions_per_class": [int(h.sum()) for h in success_ok],
        "no_slip_actions_per_class": [int(h.sum()) for h in no_slip_ok],
    }
    return GroundTruth(rate, hold, force, optimal, success_ok, no_slip_ok, results, slipped)
