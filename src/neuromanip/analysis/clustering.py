"""Hierarchical clustering of one layer's neurons and the τ segmentation (seed 001, §4–5).

Tree. SciPy's average linkage (UPGMA, the "group average" of Hastie et al. 2009, whom the
seed cites) on the condensed Eq. 2 matrix. Its merge height for clusters A and B is the
mean distance over the pairs *between* them,

    h(A, B) = 1/(|A|·|B|) · Σ_{a∈A} Σ_{b∈B} d(a, b),

whereas the seed's Eq. 3 is the mean over all pairs *within* the merged cluster C = A ∪ B,

    D(C) = 1/(|C|·(|C|−1)) · Σ_{i∈C} Σ_{j∈C∖{i}} d(i, j).                       (Eq. 3)

The two agree whenever A and B are single neurons (every first merge of a pair), and in
general D(C) is the pair-count-weighted mean of the heights of all merges inside C's
subtree, so D(C) ≤ h(C) (UPGMA heights never decrease towards the root). Both are
exposed: ``criterion="linkage"`` (default, the dendrogram heights) or ``"eq3"``.

Segmentation (seed §5). Breadth-first search from the root: a node whose cluster distance
is at most ``d_τ = τ · max_cluster_distance`` becomes one cluster of the segmentation and
its subtree is not searched further; otherwise its two children are queued. Leaves (single
neurons) have distance 0, so every neuron ends in exactly one cluster. The maximum cluster
distance is the largest value over all tree nodes (the root height for "linkage").

Tie rule: "at most" (≤), not the seed's "below" (<). With τ = 0 this merges exactly the
clusters at distance 0 — silent neurons (all at distance 0 from each other, Eq. 2's
convention) and exact duplicates or positive multiples — and nothing else. With τ = 1 the
whole layer is one cluster.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.cluster.hierarchy import linkage
from scipy.spatial.distance import squareform

from neuromanip.errors import UserError

Criterion = Literal["linkage", "eq3"]
_CRITERIA = ("linkage", "eq3")
Reading = Literal["layer", "network", "layer_pairwise", "network_pairwise"]
#: Readings of the seed's "maximum cluster distance" (§5) that sets d_τ = τ · max:
#: the largest cluster distance of the layer's own tree (``layer``) or of any layer's tree
#: in the network (``network``), or the largest pairwise Eq. 2 distance of the layer
#: (``layer_pairwise``) or of the network (``network_pairwise``).
READINGS: tuple[Reading, ...] = ("layer", "network", "layer_pairwise", "network_pairwise")


def cluster_tree(distance: ArrayLike) -> NDArray[np.float64]:
    """SciPy average-linkage tree of one layer from its Eq. 2 matrix.

    Args:
        distance: symmetric ``n × n`` Eq. 2 matrix of the layer (dimensionless).

    Returns:
        SciPy linkage matrix, shape ``(n − 1, 4)``: row k merges nodes ``[k, 0]`` and
        ``[k, 1]`` (leaves are ``0 … n−1``, row k's node is ``n + k``) at height
        ``[k, 2]`` (the average-linkage distance), ``[k, 3]`` neurons in the new node.
        A single neuron gives an empty ``(0, 4)`` array.
    """
    d = _check_distance(distance)
    if d.shape[0] == 1:
        return np.zeros((0, 4))
    return np.asarray(linkage(squareform(d, checks=False), method="average"), dtype=np.float64)


def mean_cluster_distance(distance: ArrayLike, members: ArrayLike) -> float:
    """Eq. 3: the mean Eq. 2 distance over ordered pairs of distinct neurons of a cluster.

    A cluster of one neuron has no pairs; its distance is 0 by convention (a leaf).
    """
    d = _check_distance(distance)
    idx = np.asarray(members, dtype=np.int64)
    size = idx.size
    if size < 2:
        return 0.0
    block = d[np.ix_(idx, idx)]
    # Eq. 3: D(C) = Σ_{i≠j} d(i, j) / (|C|·(|C|−1)); the diagonal is zero.
    return float((block.sum() - np.trace(block)) / (size * (size - 1)))


def node_distances(tree: ArrayLike, *, criterion: Criterion = "linkage") -> NDArray[np.float64]:
    """Cluster distance of every tree node: leaves ``0 … n−1`` (0), then one per merge.

    ``"linkage"``: the merge height. ``"eq3"``: Eq. 3 of the node's neurons, from the
    identity D(C) = Σ_v |A_v|·|B_v|·h_v / (|C|·(|C|−1)/2) over the merges v in C's subtree
    (each pair of C is joined at exactly one merge, whose height is the mean of its
    between-pairs).
    """
    z = np.asarray(tree, dtype=np.float64)
    _check_criterion(criterion)
    n = z.shape[0] + 1
    values = np.zeros(2 * n - 1)
    sizes = np.ones(2 * n - 1)
    pair_sum = np.zeros(2 * n - 1)  # Σ d over unordered pairs inside each node
    for k, (a, b, height, count) in enumerate(z):
        ia, ib = int(a), int(b)
        sizes[n + k] = count
        pair_sum[n + k] = pair_sum[ia] + pair_sum[ib] + height * sizes[ia] * sizes[ib]
        if criterion == "linkage":
            values[n + k] = height
        else:
            values[n + k] = pair_sum[n + k] / (count * (count - 1) / 2)
    return values


def segment_layer(
    distance: ArrayLike, tau: float, *, criterion: Criterion = "linkage"
) -> list[NDArray[np.int64]]:
    """τ segmentation of one layer (seed §5): BFS over the average-linkage tree.

    Args:
        distance: the layer's ``n × n`` Eq. 2 matrix.
        tau: threshold fraction τ ∈ [0, 1] of the maximum cluster distance.
        criterion: cluster distance compared with d_τ, ``"linkage"`` or ``"eq3"``
            (module docstring).

    Returns:
        The clusters, each a sorted array of neuron indices, ordered by their smallest
        index; together they partition ``0 … n−1``.
    """
    _check_tau(tau)
    _check_criterion(criterion)
    tree = cluster_tree(distance)
    return segment_tree(tree, tau, criterion=criterion)


def max_cluster_distances(
    trees: Sequence[ArrayLike],
    distances: Sequence[ArrayLike],
    *,
    criterion: Criterion = "linkage",
    reading: Reading = "layer",
) -> list[float]:
    """The "maximum cluster distance" of each layer (seed §5) under ``reading``
    (``READINGS``): from the layers' trees (their node distances by ``criterion``) or
    their Eq. 2 matrices ``distances``, per layer or the largest of the network."""
    if reading not in READINGS:
        raise UserError(f"reading must be one of {list(READINGS)}, got {reading!r}")
    if reading in ("layer", "network"):
        per_layer = [float(node_distances(t, criterion=criterion).max()) for t in trees]
    else:
        per_layer = [float(np.max(np.asarray(d, dtype=np.float64))) for d in distances]
    if reading.startswith("network"):
        return [max(per_layer)] * len(per_layer)
    return per_layer


def segment_tree(
    tree: ArrayLike,
    tau: float,
    *,
    criterion: Criterion = "linkage",
    max_distance: float | None = None,
) -> list[NDArray[np.int64]]:
    """τ segmentation from an existing linkage matrix (see :func:`segment_layer`);
    ``max_distance``: the maximum cluster distance that sets d_τ (default: the tree's
    own, the ``"layer"`` reading of ``max_cluster_distances``)."""
    _check_tau(tau)
    z = np.asarray(tree, dtype=np.float64)
    n = z.shape[0] + 1
    values = node_distances(z, criterion=criterion)
    # d_τ = τ · (maximum cluster distance); leaves are 0, so max ≥ 0.
    d_tau = tau * (float(values.max()) if max_distance is None else float(max_distance))
    clusters: list[NDArray[np.int64]] = []
    queue = deque([2 * n - 2])  # the root (a lone leaf when n = 1)
    while queue:
        node = queue.popleft()
        # Tie rule ≤: a node at exactly d_τ is taken (τ = 0 merges distance-0 clusters).
        if values[node] <= d_tau:
            clusters.append(_leaves(z, node))
        else:
            queue.append(int(z[node - n, 0]))
            queue.append(int(z[node - n, 1]))
    clusters.sort(key=lambda c: int(c[0]))
    return clusters


def segment_layers(
    distances: Sequence[ArrayLike], tau: float, *, criterion: Criterion = "linkage"
) -> list[list[NDArray[np.int64]]]:
    """:func:`segment_layer` for every layer's Eq. 2 matrix (layer-wise distances)."""
    return [segment_layer(d, tau, criterion=criterion) for d in distances]


def _leaves(z: NDArray[np.float64], node: int) -> NDArray[np.int64]:
    """Sorted leaf indices below ``node``."""
    n = z.shape[0] + 1
    found: list[int] = []
    stack = [node]
    while stack:
        k = stack.pop()
        if k < n:
            found.append(k)
        else:
            stack.extend((int(z[k - n, 0]), int(z[k - n, 1])))
    return np.array(sorted(found), dtype=np.int64)


def _check_tau(tau: float) -> None:
    if not (isinstance(tau, int | float | np.floating) and 0.0 <= float(tau) <= 1.0):
        raise UserError(f"tau must be a number in [0, 1], got {tau!r}")


def _check_criterion(criterion: str) -> None:
    if criterion not in _CRITERIA:
        raise UserError(f"criterion must be one of {list(_CRITERIA)}, got {criterion!r}")


def _check_distance(distance: ArrayLike) -> NDArray[np.float64]:
    d = np.asarray(distance, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != d.shape[1] or d.shape[0] == 0:
        raise UserError(f"distance matrix must be square and non-empty, got shape {d.shape}")
    if not np.isfinite(d).all():
        raise UserError("distance matrix contains NaN or infinite values")
    if (d < 0).any():
        raise UserError("distance matrix contains negative distances")
    scale = max(1.0, float(np.abs(d).max()))
    if not np.allclose(d, d.T, rtol=0.0, atol=1e-9 * scale):
        raise UserError("distance matrix is not symmetric")
    if np.abs(np.diag(d)).max() > 1e-9 * scale:
        raise UserError("distance matrix has a non-zero diagonal")
    # Exactly symmetric with a zero diagonal, as SciPy's condensed form expects.
    d = (d + d.T) / 2.0
    np.fill_diagonal(d, 0.0)
    return d
