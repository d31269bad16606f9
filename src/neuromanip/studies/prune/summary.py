"""The pruning study's numbers: the means over networks of a step's (or a τ's) jobs, and
the results of the whole study beside the paper's values."""

from __future__ import annotations

from typing import Any

import numpy as np

from neuromanip.rl.validation import VALIDATION_EPISODES, required_successes
from neuromanip.studies.prune.claims import PAPER
from neuromanip.studies.prune.measure import total_neurons
from neuromanip.studies.prune.retrain import Workspace

_EMPTY: dict[str, Any] = {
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


def aggregate(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over networks of one step's (or τ's) job records, plus the per-network rows."""
    if not records:
        return {k: list(v) if isinstance(v, list) else v for k, v in _EMPTY.items()}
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


def _note(ws: Workspace, chosen: list[int], validated: list[bool]) -> str:
    if not chosen:
        return (
            f"no network passed validation within {ws.dqn.budget_episodes} training "
            "episodes, so none was pruned (raise --budget-episodes, or pass "
            "--include-unvalidated to prune them anyway)"
        )
    return f"pruned {len(chosen)} of {ws.dqn.networks} networks" + (
        f"; networks {[m for m in chosen if not validated[m]]} never passed "
        "validation and were pruned only because include_unvalidated is set"
        if any(not validated[m] for m in chosen)
        else ""
    )


def study_results(
    ws: Workspace,
    trained: dict[str, Any],
    chosen: list[int],
    validated: list[bool],
    initial_successes: list[int],
    per_step: list[list[dict[str, Any]]],
    sweep: list[dict[str, Any]],
    layers: dict[str, Any],
) -> dict[str, Any]:
    """The study's results: sizes and accuracy before and after, every step, the sweep,
    the layer removal, and the paper's values (``PAPER``)."""
    widths = ws.dqn.widths
    io = ws.arm.obs_dim + 3 * ws.arm.n_joints
    steps = [{"step": k + 1, **aggregate(records)} for k, records in enumerate(per_step)]
    last = steps[-1] if chosen else None
    return {
        "n_joints": ws.arm.n_joints,
        "width": ws.dqn.width,
        "networks": ws.dqn.networks,
        "tau": float(ws.prune.tau),
        "reduction_steps": ws.prune.steps,
        "sample_episodes": ws.prune.sample_episodes,
        "analysis_episodes": ws.prune.analysis_episodes,
        "retrain_budget_episodes": ws.prune.retrain_budget_episodes,
        "validation_episodes": VALIDATION_EPISODES,
        "required_successes": required_successes(),
        "trained_validated": validated,
        "trained_episodes_to_validate": trained["episodes_to_validate"],
        "networks_validated": int(sum(validated)),
        "networks_pruned": chosen,
        "pruned_unvalidated": [m for m in chosen if not validated[m]],
        "note": _note(ws, chosen, validated),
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
        **PAPER,
    }
