"""Layer removal (the seed's future work, beyond the paper): fold the hidden layer whose
linear stand-in changes the outputs least into its successor
(:func:`neuromanip.analysis.fold_layer`), retrain, and repeat while the network still
passes; ``layers_removed`` counts the layers that could go."""

from __future__ import annotations

from typing import Any

import numpy as np

from neuromanip.analysis.merge import fold_layer
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.studies.prune.measure import sample
from neuromanip.studies.prune.retrain import Build, Workspace
from neuromanip.studies.prune.seeds import FOLD_RETRAIN, FOLD_SAMPLE, derived_seed


def fold_builder(ws: Workspace, net: MLPEnsemble, sample_seed: int) -> Build:
    """The fold of ``net``'s best hidden layer (smallest relative output change)."""

    def build() -> tuple[MLPEnsemble, dict[str, Any]]:
        obs = sample(ws.arm, net, sample_seed, ws.prune.sample_episodes)
        trials = [fold_layer(net, 0, layer, obs) for layer in range(net.n_layers - 1)]
        best = min(trials, key=lambda f: f.rel_error)
        return best.net, {
            "folded_layer": best.layer,
            "fold_rel_error": best.rel_error,
            "fold_max_abs_error": best.max_abs_error,
            "fold_clipped_fraction": best.clipped_fraction,
        }

    return build


def remove_layers(
    ws: Workspace, chosen: list[int], final: dict[int, MLPEnsemble], last: list[dict[str, Any]]
) -> dict[str, Any]:
    """Fold hidden layers away one at a time while the network still revalidates."""
    limit = ws.prune.max_layer_removals
    per_network: list[int] = []
    attempts: list[dict[str, Any]] = []
    tried: list[int] = []
    for j, m in enumerate(chosen):
        if limit == 0 or not (last[j]["validated"] or ws.prune.include_unvalidated):
            continue
        tried.append(m)
        current = final[m]
        removed = 0
        for r in range(limit):
            if current.n_layers - 1 <= 1:
                break  # keep one hidden layer
            ws.log(f"network {m}: removing layer {r + 1}")
            build = fold_builder(ws, current, derived_seed(ws.dqn.seed, m, FOLD_SAMPLE, r))
            seed = derived_seed(ws.dqn.seed, m, FOLD_RETRAIN, r)
            record, retrained = ws.job(f"net{m}_fold{r}", m, current, build, seed)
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
