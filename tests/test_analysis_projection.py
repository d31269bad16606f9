"""Projections between networks (seed 001, section 6, Eq. 5–9): exact known answers."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import neuromanip.analysis
import neuromanip.analysis.projection
from neuromanip.analysis.lasso import lasso_objective, nonneg_lasso, nonneg_lasso_gram
from neuromanip.analysis.projection import METHODS, cross_distance, project
from neuromanip.analysis.projection_metrics import (
    coverage,
    layer_errors,
    layer_projection,
    normalized_error,
    projection_metrics,
    saturation,
)
from neuromanip.analysis.scaling import scale_columns
from neuromanip.errors import UserError
from neuromanip.sim.planar_arm import ArmConfig, fingertip, observation
from neuromanip.sim.planar_inputs import INPUT_TRANSFORMS, transform_angles, transform_observations


def relu_activations(rng: np.random.Generator, n: int, width: int, inputs: int = 6) -> np.ndarray:
    """Correlated, non-negative activations like a ReLU layer's: (n × width)."""
    x = rng.normal(size=(n, inputs))
    hidden = np.maximum(x @ rng.normal(size=(inputs, 24)), 0.0)
    return np.maximum(hidden @ rng.normal(size=(24, width)) / 5 + 0.2 * rng.normal(size=width), 0)


# --- scaling and silent neurons --------------------------------------------------------


def test_scale_columns_divides_by_maxima_and_leaves_silent_columns_zero() -> None:
    X = np.array([[1.0, 0.0, 4.0], [2.0, 0.0, 1.0]])
    scaled, maxima = scale_columns(X)
    np.testing.assert_array_equal(maxima, [2.0, 0.0, 4.0])
    np.testing.assert_array_equal(scaled, [[0.5, 0.0, 1.0], [1.0, 0.0, 0.25]])


@pytest.mark.parametrize("method", METHODS)
def test_silent_source_rows_and_silent_target_columns_are_zero(method: str) -> None:
    rng = np.random.default_rng(0)
    A = relu_activations(rng, 400, 5)
    B = relu_activations(rng, 400, 6)
    A[:, 2] = 0.0  # silent target
    B[:, 4] = 0.0  # silent source
    P = project(A, B, method=method, lam=1.0)  # type: ignore[arg-type]
    assert np.all(np.isfinite(P))
    assert np.all(P[4] == 0.0)
    assert np.all(P[:, 2] == 0.0)
    assert np.any(P > 0.0)


# --- greedy mapping ---------------------------------------------------------------------


def test_greedy_hand_set_picks_nearest_source_and_rescales() -> None:
    # Scaled: target 0 = [1, .5, 0] equals source 1 / 4; target 1 = [0, 1, 1] equals
    # source 0 / 2. P_km = α_m / β_k at the chosen source.
    A = np.array([[2.0, 0.0], [1.0, 3.0], [0.0, 3.0]])
    B = np.array([[0.0, 4.0, 1.0], [2.0, 2.0, 1.0], [2.0, 0.0, 1.0]])
    P = project(A, B, method="greedy")
    expected = np.zeros((3, 2))
    expected[1, 0] = 2.0 / 4.0
    expected[0, 1] = 3.0 / 2.0
    np.testing.assert_array_equal(P, expected)
    np.testing.assert_allclose(B @ P, A)


def test_greedy_uses_the_given_distance_matrix() -> None:
    rng = np.random.default_rng(1)
    A = relu_activations(rng, 50, 3)
    B = relu_activations(rng, 50, 4)
    distance = np.array([[5.0, 0.0, 5.0], [0.0, 5.0, 5.0], [5.0, 5.0, 5.0], [5.0, 5.0, 0.0]])
    P = project(A, B, method="greedy", distance=distance)
    np.testing.assert_array_equal(np.flatnonzero(P.T), [1, 4, 11])  # sources 1, 0, 3


def test_cross_distance_matches_eq2_written_out() -> None:
    rng = np.random.default_rng(2)
    A = relu_activations(rng, 30, 3)
    B = relu_activations(rng, 30, 4)
    lengths = [10, 5, 15]
    a_bar, b_bar = A / A.max(0), B / B.max(0)
    starts = np.cumsum([0, *lengths])
    expected = np.zeros((4, 3))
    for k in range(4):
        for m in range(3):
            norms = [
                np.linalg.norm(a_bar[s:e, m] - b_bar[s:e, k]) for s, e in itertools.pairwise(starts)
            ]
            expected[k, m] = np.mean(norms)
    np.testing.assert_allclose(cross_distance(A, B, episode_lengths=lengths), expected, rtol=1e-9)
    pooled = np.linalg.norm(b_bar[:, :, None] - a_bar[:, None, :], axis=0)
    np.testing.assert_allclose(cross_distance(A, B), pooled, rtol=1e-9)


def test_cross_distance_equal_episodes_batched_path_matches_eq2_written_out() -> None:
    # Equal episode lengths take the batched path; compare with the sum written out.
    rng = np.random.default_rng(12)
    A = relu_activations(rng, 40, 3)
    B = relu_activations(rng, 40, 5)
    a_bar, b_bar = A / A.max(0), B / B.max(0)
    expected = np.zeros((5, 3))
    for k in range(5):
        for m in range(3):
            expected[k, m] = np.mean(
                [np.linalg.norm(a_bar[s : s + 8, m] - b_bar[s : s + 8, k]) for s in range(0, 40, 8)]
            )
    np.testing.assert_allclose(cross_distance(A, B, episode_lengths=[8] * 5), expected, rtol=1e-9)
    # Identical columns are at distance exactly 0 on the batched path too.
    assert cross_distance(A, A, episode_lengths=[8] * 5)[1, 1] == 0.0


def test_greedy_per_episode_distance_differs_from_pooled_norm() -> None:
    # Two episodes of two steps. Source 0 matches the target in episode 1 and is off by 1
    # in episode 2 (Eq. 2 mean 0.5, pooled norm 1); source 1 is off by 0.6 in both
    # (mean 0.6, pooled 0.6·√2 ≈ 0.85). Eq. 2 picks source 0, the pooled norm source 1.
    A = np.array([[1.0], [0.0], [1.0], [0.0]])
    B = np.array([[1.0, 1.0], [0.0, 0.6], [1.0, 1.0], [1.0, 0.6]])
    by_episode = project(A, B, method="greedy", episode_lengths=[2, 2])
    pooled = project(A, B, method="greedy")
    np.testing.assert_array_equal(by_episode, [[1.0], [0.0]])
    np.testing.assert_array_equal(pooled, [[0.0], [1.0]])


# --- the non-negative lasso of Eq. 5 ----------------------------------------------------


def test_nonneg_lasso_orthogonal_columns_closed_form() -> None:
    # Disjoint supports: G is diagonal, so p_k = max(0, (c_k − λ) / G_kk) exactly.
    X = np.zeros((6, 3))
    X[0:2, 0] = [1.0, 2.0]
    X[2:4, 1] = [3.0, 1.0]
    X[4:6, 2] = [1.0, 1.0]
    Y = np.array([[4.0, 1.0, 0.0, 0.0, 2.0, 1.0], [0.0, 0.0, 6.0, 2.0, 0.0, 0.0]]).T
    lam = 2.0
    G = np.diag(X.T @ X)
    C = X.T @ Y
    expected = np.maximum(0.0, (C - lam) / G[:, None])
    result = nonneg_lasso(X, Y, lam=lam)
    assert result.converged
    np.testing.assert_allclose(result.coef, expected, rtol=1e-12, atol=1e-14)
    assert expected[2, 1] == 0.0 and expected[1, 0] == 0.0  # the constraint is active


def test_nonneg_lasso_large_lambda_gives_exactly_zero() -> None:
    rng = np.random.default_rng(3)
    X = relu_activations(rng, 200, 8)
    Y = relu_activations(rng, 200, 4)
    lam = float((X.T @ Y).max())  # the gradient at p = 0 is λ − c ≥ 0: zero is optimal
    result = nonneg_lasso(X, Y, lam=lam)
    assert result.converged and result.sweeps == 0
    np.testing.assert_array_equal(result.coef, 0.0)


@pytest.mark.parametrize("lam", [50.0, 5.0, 0.5])
def test_nonneg_lasso_matches_sklearn_objective(lam: float) -> None:
    from sklearn.linear_model import Lasso

    rng = np.random.default_rng(4)
    N, K, M = 1500, 24, 6
    X = scale_columns(relu_activations(rng, N, K))[0]
    Y = scale_columns(relu_activations(rng, N, M))[0]
    ours = nonneg_lasso(X, Y, lam=lam)
    # sklearn minimises (1/(2N))‖y − Xw‖² + α‖w‖₁: the same minimiser for α = λ / N.
    theirs = np.stack(
        [
            Lasso(alpha=lam / N, positive=True, fit_intercept=False, tol=1e-12, max_iter=100_000)
            .fit(X, Y[:, m])
            .coef_
            for m in range(M)
        ],
        axis=1,
    )
    f_ours = lasso_objective(X, Y, ours.coef, lam=lam)
    f_theirs = lasso_objective(X, Y, theirs, lam=lam)
    assert ours.converged
    assert np.all(f_ours <= f_theirs * (1 + 1e-9))
    np.testing.assert_allclose(f_ours, f_theirs, rtol=1e-8)
    np.testing.assert_allclose(ours.objective, f_ours, rtol=1e-9)
    assert np.all(ours.gap <= 1e-9 * f_ours)
    np.testing.assert_allclose(ours.coef, theirs, atol=1e-5)


def test_nonneg_lasso_satisfies_kkt_conditions() -> None:
    rng = np.random.default_rng(5)
    X = scale_columns(relu_activations(rng, 800, 30))[0]
    Y = scale_columns(relu_activations(rng, 800, 10))[0]
    lam = 3.0
    P = nonneg_lasso(X, Y, lam=lam).coef
    grad = X.T @ (X @ P - Y) + lam
    scale = (X * X).sum(0).max()
    assert np.all(P >= 0.0)
    assert np.all(np.abs(grad[P > 0]) <= 1e-8 * scale)
    assert np.all(grad[P == 0] >= -1e-8 * scale)
    assert 0 < np.count_nonzero(P) < P.size  # sparse but not empty: the test can fail


def test_nonneg_lasso_duplicate_sources_keep_the_optimum() -> None:
    # A duplicated source column makes G singular; the optimal value is unchanged.
    rng = np.random.default_rng(12)
    X = scale_columns(relu_activations(rng, 1000, 12))[0]
    Y = scale_columns(relu_activations(rng, 1000, 8))[0]
    doubled = np.concatenate([X, X[:, :4]], axis=1)
    single, double = nonneg_lasso(X, Y, lam=2.0), nonneg_lasso(doubled, Y, lam=2.0)
    assert single.converged and double.converged
    np.testing.assert_allclose(double.objective, single.objective, rtol=1e-9)
    np.testing.assert_allclose(
        double.coef[:12] + np.pad(double.coef[12:], ((0, 8), (0, 0))), single.coef, atol=1e-6
    )


def test_nonneg_lasso_warns_when_the_sweep_cap_is_reached() -> None:
    rng = np.random.default_rng(6)
    X = relu_activations(rng, 300, 20)
    Y = relu_activations(rng, 300, 5)
    with pytest.warns(RuntimeWarning, match="did not reach"):
        result = nonneg_lasso(X, Y, lam=0.1, max_sweeps=1, polish=False)
    assert not result.converged and result.sweeps == 1


def test_coordinate_descent_alone_reaches_the_polished_optimum() -> None:
    rng = np.random.default_rng(13)
    X = scale_columns(relu_activations(rng, 1000, 16))[0]
    Y = scale_columns(relu_activations(rng, 1000, 6))[0]
    polished = nonneg_lasso(X, Y, lam=2.0)
    plain = nonneg_lasso(X, Y, lam=2.0, polish=False)
    assert plain.converged and plain.sweeps > polished.sweeps
    np.testing.assert_allclose(plain.objective, polished.objective, rtol=1e-8)


# --- reflexive mapping and the metrics' stated values ------------------------------------


def test_reflexive_greedy_is_identity_with_zero_error_and_full_coverage() -> None:
    rng = np.random.default_rng(7)
    A = relu_activations(rng, 600, 12)
    np.testing.assert_array_equal(np.diag(cross_distance(A, A)), 0.0)
    P = project(A, A, method="greedy")
    np.testing.assert_array_equal(P, np.eye(12))
    metrics = projection_metrics(P, A, A)
    assert metrics["normalized_error"] == 0.0
    assert metrics["saturation"] == 0.0
    assert metrics["coverage"] == pytest.approx(1.0, abs=1e-12)


def test_reflexive_linear_without_regularisation_is_identity() -> None:
    rng = np.random.default_rng(8)
    A = relu_activations(rng, 600, 10)
    P = project(A, A, method="linear", lam=0.0)
    np.testing.assert_allclose(P, np.eye(10), atol=1e-12)
    metrics = projection_metrics(P, A, A)
    assert metrics["normalized_error"] < 1e-12
    assert metrics["saturation"] < 1e-9
    assert metrics["coverage"] == pytest.approx(1.0, abs=1e-9)


def test_reflexive_linear_error_grows_with_regularisation() -> None:
    # λ > 0 shrinks p towards 0: the reflexive error is exact only for λ = 0 and grows
    # with λ, but the diagonal stays the strongest entry of every column.
    rng = np.random.default_rng(9)
    A = relu_activations(rng, 5000, 10)
    errors = []
    for lam in (0.0, 5.0, 50.0):
        P = project(A, A, lam=lam)
        assert np.all(np.argmax(P, axis=0) == np.arange(10))
        errors.append(normalized_error(P, A, A))
    assert errors[0] < 1e-12 < errors[1] < errors[2] < 1.0


def test_zero_projection_has_unit_error_and_no_saturation_or_coverage() -> None:
    rng = np.random.default_rng(10)
    A = relu_activations(rng, 100, 4)
    B = relu_activations(rng, 100, 5)
    metrics = projection_metrics(np.zeros((5, 4)), A, B)
    assert metrics == {"normalized_error": 1.0, "saturation": 0.0, "coverage": 0.0}


def test_all_targets_from_one_source_give_zero_coverage_and_saturation() -> None:
    P = np.zeros((6, 4))
    P[2] = [0.5, 1.0, 3.0, 0.1]
    assert coverage(P) == 0.0
    assert saturation(P) == 0.0


def test_uniform_projection_gives_full_saturation_and_coverage() -> None:
    P = np.full((7, 3), 0.3)  # columns sum to 2.1, not 1: Eq. 7 as printed would not give 1
    assert saturation(P) == pytest.approx(1.0, abs=1e-12)
    assert coverage(P) == pytest.approx(1.0, abs=1e-12)


def test_saturation_and_coverage_hand_computed() -> None:
    # K = 2. Column 0 one-hot (H = 0), column 1 uniform (H = 1), column 2 zero (left out).
    P = np.array([[2.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    assert saturation(P) == pytest.approx(0.5, abs=1e-15)
    kappa = np.array([0.75, 0.25])  # mean of (1, 0) and (0.5, 0.5)
    assert coverage(P) == pytest.approx(-(kappa * np.log2(kappa)).sum(), abs=1e-15)


def test_normalized_error_hand_computed() -> None:
    A = np.array([[1.0, 2.0], [3.0, 0.0]])
    B = np.array([[1.0], [2.0]])
    P = np.array([[1.0, 1.0]])  # prediction [[1, 1], [2, 2]]: |errors| 0, 1, 1, 2
    assert normalized_error(P, A, B) == pytest.approx(4.0 / 6.0, abs=1e-15)


def test_metrics_are_invariant_to_scaling_a_source_neuron() -> None:
    rng = np.random.default_rng(11)
    A = relu_activations(rng, 800, 6)
    B = relu_activations(rng, 800, 8)
    B_scaled = B * np.array([1.0, 10.0, 0.1, 1.0, 3.0, 1.0, 1.0, 0.5])
    P = project(A, B, lam=1.0)
    P_scaled = project(A, B_scaled, lam=1.0)
    np.testing.assert_allclose(B_scaled @ P_scaled, B @ P, rtol=1e-7, atol=1e-9)
    ours, scaled = projection_metrics(P, A, B), projection_metrics(P_scaled, A, B_scaled)
    for key in ours:
        assert scaled[key] == pytest.approx(ours[key], rel=1e-7)
    raw = projection_metrics(P_scaled, A, B_scaled, scale_invariant=False)
    assert raw["saturation"] != pytest.approx(ours["saturation"], rel=1e-3)


def test_layer_projection_hand_computed() -> None:
    # Source layers of sizes (2, 1), target layers (1, 2); target 2 has p = 0.
    P = np.array([[1.0, 1.0, 0.0], [1.0, 0.0, 0.0], [2.0, 3.0, 0.0]])
    layers = layer_projection(P, source_layers=[2, 1], target_layers=[1, 2])
    # Target 0: q = (.25, .25, .5); target 1: q = (.25, 0, .75); target 2 left out.
    np.testing.assert_allclose(layers, [[0.5, 0.25], [0.5, 0.75]], rtol=1e-15)


def test_layer_projection_of_identity_is_identity() -> None:
    sizes = [4, 3, 5]
    layers = layer_projection(np.eye(12), source_layers=sizes, target_layers=sizes)
    np.testing.assert_array_equal(layers, np.eye(3))


# --- input transformations --------------------------------------------------------------


def test_naive_transform_is_the_papers_d1_and_fills_angles_not_features() -> None:
    theta = np.array([[0.3, -0.7]])
    np.testing.assert_array_equal(
        transform_angles(theta, source_joints=4, method="naive"), [[0.3, -0.7, 0.0, 0.0]]
    )
    obs = observation(theta, np.array([[0.2, 0.5]]))
    out = transform_observations(obs, source_joints=4, method="naive")
    np.testing.assert_allclose(out[0, 4:], [0.0, 1.0, 0.0, 1.0, 0.2, 0.5], atol=1e-15)
    np.testing.assert_allclose(out[0, :4], obs[0, :4], atol=1e-15)
    dropped = transform_angles(np.array([0.1, 0.2, 0.3, 0.4]), source_joints=2, method="naive")
    np.testing.assert_array_equal(dropped, [0.1, 0.2])


def test_balanced_transform_4_from_2_is_the_papers_d2() -> None:
    theta = np.array([0.3, -0.7])
    np.testing.assert_array_equal(
        transform_angles(theta, source_joints=4, method="balanced"), [0.3, 0.0, -0.7, 0.0]
    )


@pytest.mark.parametrize("target", [2, 3, 4])
@pytest.mark.parametrize("source", [2, 3, 4])
def test_balanced_transform_keeps_the_fingertip(source: int, target: int) -> None:
    rng = np.random.default_rng(100 * source + target)
    target_arm, source_arm = ArmConfig(n_joints=target), ArmConfig(n_joints=source)
    limits = target_arm.joint_limits_rad
    theta = rng.uniform(-limits, limits, size=(500, target))
    goal = rng.uniform(-1.0, 1.0, size=(500, 2))
    out = transform_observations(observation(theta, goal), source_joints=source, method="balanced")
    assert out.shape == (500, 2 * source + 2)
    np.testing.assert_array_equal(out[:, -2:], goal)
    mapped = np.arctan2(out[:, 0 : 2 * source : 2], out[:, 1 : 2 * source : 2])
    np.testing.assert_allclose(
        fingertip(mapped, source_arm.link_lengths_m),
        fingertip(theta, target_arm.link_lengths_m),
        atol=1e-9,
    )


@pytest.mark.parametrize(("source", "target"), [(4, 2), (2, 4), (3, 2), (2, 3), (3, 4), (4, 3)])
def test_naive_transform_moves_the_fingertip(source: int, target: int) -> None:
    rng = np.random.default_rng(7 * source + target)
    theta = rng.uniform(-1.0, 1.0, size=(200, target))
    mapped = transform_angles(theta, source_joints=source, method="naive")
    error = np.linalg.norm(
        fingertip(mapped, ArmConfig(n_joints=source).link_lengths_m)
        - fingertip(theta, ArmConfig(n_joints=target).link_lengths_m),
        axis=-1,
    )
    assert error.mean() > 0.01


@pytest.mark.parametrize("method", INPUT_TRANSFORMS)
def test_transform_with_equal_joint_count_is_identity(method: str) -> None:
    theta = np.array([[0.1, -2.0, 2.5]])
    out = transform_angles(theta, source_joints=3, method=method)  # type: ignore[arg-type]
    np.testing.assert_array_equal(out, theta)


# --- bad input --------------------------------------------------------------------------


def test_unknown_names_list_the_valid_ones() -> None:
    A = np.ones((3, 2))
    with pytest.raises(UserError, match="linear, greedy"):
        project(A, A, method="cubic")  # type: ignore[arg-type]
    with pytest.raises(UserError, match="naive, balanced"):
        transform_angles(np.zeros(2), source_joints=3, method="clever")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("A", "B", "kwargs", "message"),
    [
        (np.ones((4, 2)), np.ones((5, 3)), {}, "same inputs"),
        (np.ones((4, 2)), np.ones((4, 3)), {"lam": -1.0}, "λ ≥ 0"),
        (np.zeros((4, 2)), np.ones((4, 3)), {}, "all activations are zero"),
        (np.ones((4, 2)), np.zeros((4, 3)), {}, "all activations are zero"),
        (np.full((4, 2), np.nan), np.ones((4, 3)), {}, "NaN"),
        (-np.ones((4, 2)), np.ones((4, 3)), {}, "non-negative"),
        (np.ones(4), np.ones((4, 3)), {}, "matrix"),
        (np.ones((4, 2)), np.ones((4, 3)), {"method": "greedy", "distance": np.ones((2, 3))}, "K"),
        (np.ones((4, 2)), np.ones((4, 3)), {"distance": np.ones((3, 2))}, "greedy"),
        (np.ones((4, 2)), np.ones((4, 3)), {"method": "greedy", "episode_lengths": [2, 1]}, "sum"),
    ],
)
def test_bad_input_raises_a_clear_user_error(
    A: np.ndarray, B: np.ndarray, kwargs: dict[str, object], message: str
) -> None:
    with pytest.raises(UserError, match=message):
        project(A, B, **kwargs)  # type: ignore[arg-type]


def test_metric_inputs_are_checked() -> None:
    A, B = np.ones((3, 2)), np.ones((3, 4))
    with pytest.raises(UserError, match="shape"):
        normalized_error(np.ones((2, 4)), A, B)
    with pytest.raises(UserError, match="non-negative"):
        saturation(-np.ones((4, 2)))
    with pytest.raises(UserError, match="summing to 4"):
        layer_projection(np.ones((4, 2)), source_layers=[2, 1], target_layers=[2])
    assert math.isclose(coverage(np.ones((1, 3))), 0.0)  # K = 1: entropy defined as 0


# --- layer-to-layer errors on one Gram matrix ------------------------------------------


def test_layer_errors_equal_project_on_layer_slices() -> None:
    rng = np.random.default_rng(21)
    A_fit, B_fit = relu_activations(rng, 300, 7), relu_activations(rng, 300, 6)
    A_val, B_val = relu_activations(rng, 200, 7), relu_activations(rng, 200, 6)
    src, tgt = [2, 4], [3, 4]
    got = layer_errors(A_fit, B_fit, A_val, B_val, source_layers=src, target_layers=tgt, lam=0.5)
    s_edges, t_edges = np.cumsum([0, *src]), np.cumsum([0, *tgt])
    for i, j in itertools.product(range(2), range(2)):
        bs, ts = slice(s_edges[i], s_edges[i + 1]), slice(t_edges[j], t_edges[j + 1])
        P = project(A_fit[:, ts], B_fit[:, bs], lam=0.5)
        expected = normalized_error(P, A_val[:, ts], B_val[:, bs])
        assert math.isclose(got[i, j], expected, rel_tol=1e-9, abs_tol=1e-12)


def test_layer_errors_of_a_layer_onto_itself_without_regularisation_is_zero() -> None:
    rng = np.random.default_rng(22)
    X = relu_activations(rng, 100, 5)
    got = layer_errors(X, X, X, X, source_layers=[5], target_layers=[5], lam=0.0, tol=1e-12)
    assert got[0, 0] < 1e-9


def test_nonneg_lasso_gram_equals_nonneg_lasso() -> None:
    rng = np.random.default_rng(23)
    X, Y = relu_activations(rng, 200, 6), relu_activations(rng, 200, 4)
    direct = nonneg_lasso(X, Y, lam=1.0)
    gram = nonneg_lasso_gram(X.T @ X, X.T @ Y, (Y * Y).sum(axis=0), lam=1.0)
    np.testing.assert_array_equal(direct.coef, gram.coef)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lam": -1.0}, "λ ≥ 0"),
        ({"source_layers": [2, 2]}, "summing to 3"),
        ({"A_val": np.ones((5, 2))}, "fit and validation"),
        ({"B_val": np.ones((4, 3))}, "same inputs"),
        ({"A_fit": np.zeros((6, 4))}, "all activations are zero"),
    ],
)
def test_layer_errors_bad_input(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {
        "A_fit": np.ones((6, 4)),
        "B_fit": np.ones((6, 3)),
        "A_val": np.ones((5, 4)),
        "B_val": np.ones((5, 3)),
        "source_layers": [1, 2],
        "target_layers": [2, 2],
    }
    args.update(kwargs)
    with pytest.raises(UserError, match=message):
        layer_errors(**args)  # type: ignore[arg-type]


def test_nonneg_lasso_gram_bad_input() -> None:
    with pytest.raises(UserError, match="K × K"):
        nonneg_lasso_gram(np.ones((3, 2)), np.ones((3, 1)), np.ones(1), lam=1.0)
    with pytest.raises(UserError, match="one value per target"):
        nonneg_lasso_gram(np.eye(3), np.ones((3, 2)), np.ones(3), lam=1.0)
    with pytest.raises(UserError, match="λ ≥ 0"):
        nonneg_lasso_gram(np.eye(3), np.ones((3, 2)), np.ones(2), lam=float("nan"))


def test_the_old_projection_module_and_the_package_still_name_everything() -> None:
    """The split keeps ``analysis.projection``'s public names (re-exported) and the
    package's lazy ``__all__`` resolves, the function ``projection_metrics`` included."""
    old = neuromanip.analysis.projection
    for name in (
        "INPUT_TRANSFORMS",
        "METHODS",
        "PAPER_LAMBDA",
        "InputTransform",
        "LassoResult",
        "Method",
        "coverage",
        "cross_distance",
        "lasso_objective",
        "layer_errors",
        "layer_projection",
        "nonneg_lasso",
        "nonneg_lasso_gram",
        "normalized_error",
        "project",
        "projection_metrics",
        "saturation",
        "scale_columns",
        "transform_angles",
        "transform_observations",
    ):
        assert hasattr(old, name), name
    for name in neuromanip.analysis.__all__:
        assert getattr(neuromanip.analysis, name) is not None, name
    assert neuromanip.analysis.projection_metrics is projection_metrics
    assert neuromanip.analysis.transform_observations is transform_observations
