"""Linear CKA: exact answers (identity, invariances, hand-computed cases) and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from neuromanip.analysis.cka import layer_cka, linear_cka
from neuromanip.errors import UserError


def _acts(seed: int, n: int = 200, p: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.maximum(rng.normal(size=(n, 4)) @ rng.normal(size=(4, p)), 0.0)


def test_cka_of_a_matrix_with_itself_is_one() -> None:
    X = _acts(0)
    assert math.isclose(linear_cka(X, X), 1.0, rel_tol=1e-12)


def test_cka_is_invariant_to_orthogonal_transform_and_isotropic_scaling() -> None:
    X, Y = _acts(1), _acts(2, p=5)
    base = linear_cka(X, Y)
    Q, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(7, 7)))
    assert math.isclose(linear_cka(X @ Q, Y), base, rel_tol=1e-10)
    assert math.isclose(linear_cka(3.7 * X, 0.01 * Y), base, rel_tol=1e-10)
    assert math.isclose(linear_cka(Y, X), base, rel_tol=1e-12)  # symmetric
    # A constant offset per column is removed by centring.
    assert math.isclose(linear_cka(X + 5.0, Y), base, rel_tol=1e-10)
    # Not invariant to an anisotropic rescaling of the columns (so the test can fail).
    D = np.diag([1.0, 10.0, 0.1, 1.0, 3.0, 1.0, 0.5])
    assert abs(linear_cka(X @ D, Y) - base) > 1e-3


def test_cka_hand_computed_one_dimensional_case() -> None:
    # Centred x = (-1, 0, 1), y = (-1, 1, 0): x·y = 1, |x|² = |y|² = 2, CKA = cos² = 1/4.
    x = np.array([[1.0], [2.0], [3.0]])
    y = np.array([[1.0], [3.0], [2.0]])
    assert math.isclose(linear_cka(x, y), 0.25, rel_tol=1e-14)


def test_cka_hand_computed_two_features() -> None:
    # X = one-hot of 4 inputs over 2 groups, Y = a feature equal to X's first column.
    # Centred X columns: (.5, .5, -.5, -.5) and its negative; XᵀX = [[1, -1], [-1, 1]],
    # ‖XᵀX‖_F = 2; Y centred = first column, YᵀY = 1, YᵀX = (1, -1), ‖·‖² = 2: CKA = 1.
    X = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    assert math.isclose(linear_cka(X, X[:, :1]), 1.0, rel_tol=1e-14)
    # A feature orthogonal to both after centring: (1, -1, 1, -1) gives CKA = 0.
    Z = np.array([[1.0], [-1.0], [1.0], [-1.0]])
    assert linear_cka(X, Z) == 0.0


def test_layer_cka_splits_columns_and_marks_constant_layers() -> None:
    X = _acts(4, p=6)
    out = layer_cka(X, X, x_layers=[2, 4], y_layers=[2, 4])
    assert out.shape == (2, 2)
    np.testing.assert_allclose(np.diag(out), 1.0, rtol=1e-12)
    assert math.isclose(out[0, 1], linear_cka(X[:, :2], X[:, 2:]), rel_tol=1e-12)
    constant = np.hstack([X, np.ones((X.shape[0], 3))])
    marked = layer_cka(constant, X, x_layers=[6, 3], y_layers=[6])
    assert math.isnan(marked[1, 0]) and math.isclose(marked[0, 0], 1.0, rel_tol=1e-12)


@pytest.mark.parametrize(
    ("X", "Y", "message"),
    [
        (np.ones((4, 2)), np.ones((5, 3)), "same inputs"),
        (np.ones((4, 2)), np.arange(12.0).reshape(4, 3), "constant"),
        (np.full((4, 2), np.nan), np.ones((4, 3)), "NaN"),
        (np.ones(4), np.ones((4, 3)), "matrix"),
    ],
)
def test_bad_input_raises_a_clear_user_error(X: np.ndarray, Y: np.ndarray, message: str) -> None:
    with pytest.raises(UserError, match=message):
        linear_cka(X, Y)


def test_layer_sizes_are_checked() -> None:
    with pytest.raises(UserError, match="summing"):
        layer_cka(np.ones((3, 4)), np.ones((3, 2)), x_layers=[2, 1], y_layers=[2])
