"""Neuron-activation analysis of Feldotto et al. (2022): recording, Eq. 2 distances,
Eq. 3 clustering with the τ segmentation, Eq. 4 merging, and layer folding.

Pipeline for one ensemble member: :func:`record_activations` → :func:`episode_activations`
→ :func:`activation_distance` (layer-wise) → :func:`segment_layer` → :func:`merge_member`;
:func:`prune_member` runs it in one call.
"""

from neuromanip.analysis.cka import layer_cka as layer_cka
from neuromanip.analysis.cka import linear_cka as linear_cka
from neuromanip.analysis.clustering import cluster_tree as cluster_tree
from neuromanip.analysis.clustering import mean_cluster_distance as mean_cluster_distance
from neuromanip.analysis.clustering import node_distances as node_distances
from neuromanip.analysis.clustering import segment_layer as segment_layer
from neuromanip.analysis.clustering import segment_layers as segment_layers
from neuromanip.analysis.clustering import segment_tree as segment_tree
from neuromanip.analysis.distance import activation_distance as activation_distance
from neuromanip.analysis.distance import pairwise_values as pairwise_values
from neuromanip.analysis.merge import FoldResult as FoldResult
from neuromanip.analysis.merge import PruneResult as PruneResult
from neuromanip.analysis.merge import fold_layer as fold_layer
from neuromanip.analysis.merge import fold_layers as fold_layers
from neuromanip.analysis.merge import member_network as member_network
from neuromanip.analysis.merge import merge_member as merge_member
from neuromanip.analysis.merge import prune_member as prune_member
from neuromanip.analysis.projection import layer_errors as layer_errors
from neuromanip.analysis.projection import layer_projection as layer_projection
from neuromanip.analysis.projection import project as project
from neuromanip.analysis.projection import projection_metrics as projection_metrics
from neuromanip.analysis.projection import transform_observations as transform_observations
from neuromanip.analysis.recording import episode_activations as episode_activations
from neuromanip.analysis.recording import layer_maxima as layer_maxima
from neuromanip.analysis.recording import record_activations as record_activations
from neuromanip.analysis.sampling import record_policy_activations as record_policy_activations
from neuromanip.analysis.sampling import (
    sample_episode_observations as sample_episode_observations,
)
