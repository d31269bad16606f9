"""Neuron-activation analysis of Feldotto et al. (2022): recording, Eq. 2 distances,
Eq. 3 clustering with the τ segmentation, Eq. 4 merging, layer folding, and the section 6
projections between networks (Eq. 5 lasso, Eq. 6-9 metrics).

Pipeline for one ensemble member: :func:`record_activations` → :func:`episode_activations`
→ :func:`activation_distance` (layer-wise) → :func:`segment_layer` → :func:`merge_member`;
:func:`prune_member` runs it in one call. Imports go one way: ``sampling`` (roll-outs)
calls ``recording``; ``projection`` uses ``lasso``, ``scaling`` and ``projection_metrics``.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submodules=[
        "cka",
        "clustering",
        "distance",
        "lasso",
        "merge",
        "projection",
        "recording",
        "refit",
        "sampling",
        "scaling",
    ],
    submod_attrs={
        "cka": ["layer_cka", "linear_cka"],
        "clustering": [
            "READINGS",
            "cluster_tree",
            "max_cluster_distances",
            "mean_cluster_distance",
            "node_distances",
            "segment_layer",
            "segment_layers",
            "segment_tree",
        ],
        "distance": ["activation_distance", "pairwise_values"],
        "lasso": ["PAPER_LAMBDA", "LassoResult", "lasso_objective", "nonneg_lasso"],
        "merge": [
            "FoldResult",
            "PruneResult",
            "active_clusters",
            "fold_layer",
            "fold_layers",
            "member_network",
            "merge_member",
            "prune_member",
        ],
        "projection": ["cross_distance", "project", "transform_observations"],
        "refit": ["output_error", "refit_member"],
        "projection_metrics": [
            "coverage",
            "layer_errors",
            "layer_projection",
            "normalized_error",
            "projection_metrics",
            "saturation",
        ],
        "recording": ["episode_activations", "layer_maxima"],
        "sampling": [
            "record_activations",
            "record_policy_activations",
            "sample_episode_observations",
        ],
        "scaling": ["scale_columns"],
    },
)
