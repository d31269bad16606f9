"""The activation analysis of Figures 2 and 3 (seed 001, §4): Eq. 2 distances between the
neurons of random (Xavier), trained and pruned networks, pooled over networks, and the
per-layer cluster trees of the first network of each kind."""

from __future__ import annotations

from typing import Any

import numpy as np

from neuromanip.analysis.clustering import cluster_tree, max_cluster_distances
from neuromanip.analysis.distance import activation_distance, pairwise_values
from neuromanip.analysis.recording import episode_activations
from neuromanip.analysis.sampling import record_activations
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.studies.prune.measure import sample
from neuromanip.studies.prune.retrain import Workspace
from neuromanip.studies.prune.seeds import ANALYSIS, RANDOM, derived_seed

KINDS = ("random", "trained", "pruned")


def _kind_data(
    ws: Workspace, kind: str, ids: list[int], nets: list[MLPEnsemble], final: dict[int, MLPEnsemble]
) -> dict[str, Any] | None:
    """The pooled distances and the first network's trees of one kind (None: no network)."""
    episodes = ws.prune.analysis_episodes
    all_pairs: list[np.ndarray] = []
    layer_pairs: dict[int, list[np.ndarray]] = {}
    trees: list[np.ndarray] = []
    maxima: list[float] = []
    widths: tuple[int, ...] = ()
    for idx, m in enumerate(ids):
        seed = derived_seed(ws.dqn.seed, m, ANALYSIS, 0)
        if kind == "pruned":
            if m not in final:
                continue
            net = final[m]
            obs = sample(ws.arm, net, seed, episodes)
        else:
            obs = sample(ws.arm, nets[m], seed, episodes)
            net = nets[m]
            if kind == "random":
                xavier = [derived_seed(ws.dqn.seed, m, RANDOM, 0)]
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
            maxima = max_cluster_distances(
                trees, per_layer, criterion=ws.prune.criterion, reading=ws.prune.max_distance
            )
    if not all_pairs:
        return None
    return {
        "all": np.concatenate(all_pairs),
        "layers": [np.concatenate(layer_pairs[k]) for k in sorted(layer_pairs)],
        "trees": trees,
        "max_distances": maxima,
        "widths": widths,
    }


def distance_analysis(
    ws: Workspace, chosen: list[int], nets: list[MLPEnsemble], final: dict[int, MLPEnsemble]
) -> dict[str, Any]:
    """Eq. 2 distances of random, trained and pruned networks (Figures 2, 3).

    Trained and pruned networks act on their own greedy episodes; a random network,
    which has no meaningful policy, is recorded on its trained counterpart's episodes
    so that only the weights differ. Returns the arrays per kind (for the figures) and
    their ``summary`` (for results.json).
    """
    ids = chosen if chosen else list(range(ws.dqn.networks))
    kinds: dict[str, dict[str, Any]] = {}
    for kind in KINDS:
        data = _kind_data(ws, kind, ids, nets, final)
        if data is not None:
            kinds[kind] = data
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
        "tau": float(ws.prune.tau),
        "criterion": ws.prune.criterion,
        "max_distance": ws.prune.max_distance,
    }
