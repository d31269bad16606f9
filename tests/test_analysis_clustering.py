"""Average-linkage trees, Eq. 3 and the τ segmentation (neuromanip.analysis.clustering)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from neuromanip.analysis import (
    activation_distance,
    cluster_tree,
    mean_cluster_distance,
    node_distances,
    segment_layer,
    segment_tree,
)
from neuromanip.errors import UserError

# Neurons a, b, c, d = 0, 1, 2, 3. By hand, average linkage merges {a, b} at 1, then
# {c, d} at 2 (the candidates are d({a,b}, c) = (4 + 5)/2 = 4.5, d({a,b}, d) = (6 + 9)/2
# = 7.5 and d(c, d) = 2), then the root at (4 + 6 + 5 + 9)/4 = 6.
HAND = np.array(
    [
        [0.0, 1.0, 4.0, 6.0],
        [1.0, 0.0, 5.0, 9.0],
        [4.0, 5.0, 0.0, 2.0],
        [6.0, 9.0, 2.0, 0.0],
    ]
)


def clusters_as_lists(clusters: list[np.ndarray]) -> list[list[int]]:
    return [c.tolist() for c in clusters]


def test_average_linkage_heights_by_hand() -> None:
    tree = cluster_tree(HAND)
    np.testing.assert_allclose(tree[:, 2], [1.0, 2.0, 6.0], rtol=1e-15)
    assert sorted(tree[0, :2].tolist()) == [0.0, 1.0]
    assert sorted(tree[1, :2].tolist()) == [2.0, 3.0]
    np.testing.assert_array_equal(tree[:, 3], [2, 2, 4])


def test_linkage_agrees_with_eq3_computed_directly_for_the_merged_clusters() -> None:
    tree = cluster_tree(HAND)
    # Merges of two neurons: the linkage height is Eq. 3 of the merged pair.
    assert mean_cluster_distance(HAND, [0, 1]) == pytest.approx(tree[0, 2], rel=1e-15)
    assert mean_cluster_distance(HAND, [2, 3]) == pytest.approx(tree[1, 2], rel=1e-15)
    # Root: the height is the mean between {a,b} and {c,d}; Eq. 3 over all six pairs is
    # (1 + 4 + 6 + 5 + 9 + 2)/6 = 4.5, the pair-weighted mean 1·1 + 1·2 + 4·6 over 6.
    assert mean_cluster_distance(HAND, [0, 1, 2, 3]) == pytest.approx(4.5, rel=1e-15)
    np.testing.assert_allclose(
        node_distances(tree, criterion="eq3"), [0, 0, 0, 0, 1.0, 2.0, 4.5], rtol=1e-15
    )
    np.testing.assert_allclose(node_distances(tree), [0, 0, 0, 0, 1.0, 2.0, 6.0], rtol=1e-15)
    assert mean_cluster_distance(HAND, [3]) == 0.0


@pytest.mark.parametrize(
    ("tau", "expected"),
    [
        (0.0, [[0], [1], [2], [3]]),
        (0.1, [[0], [1], [2], [3]]),  # d_τ = 0.6
        (1.0 / 6.0, [[0, 1], [2], [3]]),  # d_τ = 1 exactly: the tie rule ≤ merges {a, b}
        (0.2, [[0, 1], [2], [3]]),  # d_τ = 1.2
        (0.4, [[0, 1], [2, 3]]),  # d_τ = 2.4
        (0.99, [[0, 1], [2, 3]]),
        (1.0, [[0, 1, 2, 3]]),
    ],
)
def test_bfs_segmentation_by_hand(tau: float, expected: list[list[int]]) -> None:
    assert clusters_as_lists(segment_layer(HAND, tau)) == expected


def test_bfs_segmentation_with_eq3_criterion() -> None:
    # Maximum Eq. 3 distance 4.5 (the root): τ = 0.3 gives d_τ = 1.35.
    assert clusters_as_lists(segment_layer(HAND, 0.3, criterion="eq3")) == [[0, 1], [2], [3]]
    # τ = 0.5: d_τ = 2.25 ≥ 2 merges {c, d}; the root (4.5) stays split.
    assert clusters_as_lists(segment_layer(HAND, 0.5, criterion="eq3")) == [[0, 1], [2, 3]]


def test_tau_zero_merges_exactly_silent_neurons_and_multiples() -> None:
    rng = np.random.default_rng(11)
    acts = list(rng.random((6, 8, 7)))
    for a in acts:
        a[:, 1] = 0.0
        a[:, 5] = 0.0  # silent, like neuron 1
        a[:, 6] = 2.5 * a[:, 3]  # positive multiple of neuron 3
    d = activation_distance(acts)
    assert clusters_as_lists(segment_layer(d, 0.0)) == [[0], [1, 5], [2], [3, 6], [4]]


def test_single_neuron_layer() -> None:
    assert cluster_tree(np.zeros((1, 1))).shape == (0, 4)
    assert clusters_as_lists(segment_layer(np.zeros((1, 1)), 0.5)) == [[0]]


def test_identical_layer_is_one_cluster_at_any_tau() -> None:
    assert clusters_as_lists(segment_layer(np.zeros((3, 3)), 0.0)) == [[0, 1, 2]]


@pytest.mark.parametrize("tau", [-0.1, 1.5, float("nan")])
def test_tau_outside_unit_interval(tau: float) -> None:
    with pytest.raises(UserError, match="tau must be a number in"):
        segment_layer(HAND, tau)


def test_bad_matrices_and_criterion() -> None:
    with pytest.raises(UserError, match="not symmetric"):
        cluster_tree(np.array([[0.0, 1.0], [2.0, 0.0]]))
    with pytest.raises(UserError, match="square"):
        cluster_tree(np.zeros((2, 3)))
    with pytest.raises(UserError, match="NaN"):
        cluster_tree(np.array([[0.0, np.nan], [np.nan, 0.0]]))
    with pytest.raises(UserError, match="criterion must be one of"):
        segment_layer(HAND, 0.2, criterion="ward")  # type: ignore[arg-type]


@st.composite
def distance_matrices(draw: st.DrawFn) -> np.ndarray:
    n = draw(st.integers(min_value=1, max_value=9))
    values = draw(st.lists(st.integers(0, 5), min_size=n * n, max_size=n * n))
    m = np.array(values, dtype=np.float64).reshape(n, n)
    d = np.triu(m, 1)
    return d + d.T


@settings(max_examples=60, deadline=None)
@given(distance_matrices(), st.floats(0, 1), st.floats(0, 1))
def test_segmentation_is_a_partition_coarsening_with_tau(
    d: np.ndarray, tau_a: float, tau_b: float
) -> None:
    lo, hi = sorted((tau_a, tau_b))
    tree = cluster_tree(d)
    fine, coarse = segment_tree(tree, lo), segment_tree(tree, hi)
    for clusters in (fine, coarse):
        members = np.sort(np.concatenate(clusters))
        np.testing.assert_array_equal(members, np.arange(d.shape[0]))
    # Every cluster at the smaller τ lies inside one cluster at the larger τ.
    label = np.empty(d.shape[0], dtype=int)
    for k, c in enumerate(coarse):
        label[c] = k
    assert all(len(set(label[c].tolist())) == 1 for c in fine)


def test_the_readings_of_the_maximum_cluster_distance() -> None:
    """Two layers of 3 neurons, the second at 4x the first's distances. Average linkage
    joins (0, 1) at 0.2, then 2 at (1.0 + 0.9)/2 = 0.95; Eq. 3 of the root is the mean of
    all pairs (0.2 + 1.0 + 0.9)/3 = 0.7; the largest pair is 1.0."""
    from neuromanip.analysis.clustering import cluster_tree, max_cluster_distances, segment_tree

    a = np.array([[0.0, 0.2, 1.0], [0.2, 0.0, 0.9], [1.0, 0.9, 0.0]])
    layers = [a, 4.0 * a]
    trees = [cluster_tree(d) for d in layers]

    def maxima(reading: str, criterion: str = "eq3") -> list[float]:
        return max_cluster_distances(trees, layers, criterion=criterion, reading=reading)  # type: ignore[arg-type]

    np.testing.assert_allclose(maxima("layer"), [0.7, 2.8])
    np.testing.assert_allclose(maxima("network"), [2.8, 2.8])
    np.testing.assert_allclose(maxima("layer_pairwise"), [1.0, 4.0])
    np.testing.assert_allclose(maxima("network_pairwise"), [4.0, 4.0])
    np.testing.assert_allclose(maxima("layer", "linkage"), [0.95, 3.8])

    def cut(reading: str, tau: float) -> list[list[list[int]]]:
        return [
            [c.tolist() for c in segment_tree(t, tau, criterion="eq3", max_distance=d)]
            for t, d in zip(trees, maxima(reading), strict=True)
        ]

    # τ = 0.5: per layer d_τ = 0.35 and 1.4 split both roots; the network's 2.8 gives the
    # first layer d_τ = 1.4 ≥ its root's 0.7, one cluster.
    assert cut("layer", 0.5) == [[[0, 1], [2]], [[0, 1], [2]]]
    assert cut("network", 0.5) == [[[0, 1, 2]], [[0, 1], [2]]]
    assert cut("network_pairwise", 0.5) == [[[0, 1, 2]], [[0, 1], [2]]]
    # τ = 0.75: the tree's 0.7 gives d_τ = 0.525 < 0.7, the largest pair's 1.0 gives 0.75.
    assert cut("layer", 0.75) == [[[0, 1], [2]], [[0, 1], [2]]]
    assert cut("layer_pairwise", 0.75) == [[[0, 1, 2]], [[0, 1, 2]]]
    with pytest.raises(UserError, match="reading must be one of"):
        max_cluster_distances(trees, layers, reading="global")  # type: ignore[arg-type]
