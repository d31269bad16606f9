"""Linear centred kernel alignment (CKA) between two sets of neuron activations.

Kornblith et al. (2019), "Similarity of neural network representations revisited", Eq. 5
with linear kernels: for activations X (N × p) and Y (N × q) of two layers on the same N
inputs, with every column centred (mean over the inputs subtracted),

    CKA(X, Y) = ‖Yᵀ X‖²_F / (‖Xᵀ X‖_F · ‖Yᵀ Y‖_F)  ∈ [0, 1].

It is 1 for X = Y, invariant to orthogonal transforms and isotropic scaling of either
side (not to arbitrary invertible linear maps), and 0 when every centred column of X is
orthogonal to every centred column of Y. In the reaching study it stands beside the
Eq. 5-9 projection metrics as a second, assumption-free measure of how alike two layers
are (the projection is non-negative and sparse, CKA is neither).

The three p × p, q × q and q × p Gram products are formed once (the work is
O(N (p + q)²), independent of N afterwards); they are computed in float64.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError


def _centred(name: str, values: ArrayLike) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] < 2 or array.shape[1] == 0:
        raise UserError(
            f"{name}: expected an (inputs × neurons) matrix with at least 2 inputs, "
            f"got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise UserError(f"{name}: activations contain NaN or infinity")
    return array - array.mean(axis=0, keepdims=True)


def linear_cka(X: ArrayLike, Y: ArrayLike) -> float:
    """Linear CKA of activations X (N × p) and Y (N × q) on the same N inputs, in [0, 1].

    Raises ``UserError`` for mismatched N, NaN/inf, or a side whose centred activations
    are all zero (every neuron constant over the inputs: CKA is undefined).
    """
    x = _centred("X", X)
    y = _centred("Y", Y)
    if x.shape[0] != y.shape[0]:
        raise UserError(
            f"X has {x.shape[0]} inputs (rows) but Y has {y.shape[0]}; "
            "both must hold activations for the same inputs"
        )
    xx = np.linalg.norm(x.T @ x)
    yy = np.linalg.norm(y.T @ y)
    if xx == 0.0 or yy == 0.0:
        side = "X" if xx == 0.0 else "Y"
        raise UserError(f"{side}: every neuron is constant over these inputs; CKA is undefined")
    cross = float(np.sum((y.T @ x) ** 2))
    return float(np.clip(cross / float(xx * yy), 0.0, 1.0))


def layer_cka(
    X: ArrayLike,
    Y: ArrayLike,
    *,
    x_layers: list[int] | tuple[int, ...],
    y_layers: list[int] | tuple[int, ...],
) -> NDArray[np.float64]:
    """CKA between every layer i of X (columns split by ``x_layers``) and layer j of Y.

    Returns an (I × J) matrix; a pair where one layer is constant over the inputs (all
    its neurons silent, say) gets NaN. Layer sizes must sum to the column counts.
    """
    x = np.asarray(X, dtype=np.float64)
    y = np.asarray(Y, dtype=np.float64)
    for name, arr, sizes in (("x_layers", x, x_layers), ("y_layers", y, y_layers)):
        if arr.ndim != 2 or any(int(s) < 1 for s in sizes) or sum(sizes) != arr.shape[1]:
            raise UserError(
                f"{name}: expected positive layer sizes summing to the "
                f"{arr.shape[1] if arr.ndim == 2 else '?'} columns, got {list(sizes)}"
            )
    if x.shape[0] != y.shape[0] or x.shape[0] < 2:
        raise UserError(f"X and Y must hold the same inputs (≥ 2), got {x.shape}, {y.shape}")
    # One centring and three Gram products for every pair (blocks of them).
    xc = _centred("X", x)
    yc = _centred("Y", y)
    xx, yy, yx = xc.T @ xc, yc.T @ yc, yc.T @ xc
    xe = np.concatenate([[0], np.cumsum(x_layers)])
    ye = np.concatenate([[0], np.cumsum(y_layers)])
    out = np.full((len(x_layers), len(y_layers)), np.nan)
    for i in range(len(x_layers)):
        xi = slice(int(xe[i]), int(xe[i + 1]))
        nx = np.linalg.norm(xx[xi, xi])
        for j in range(len(y_layers)):
            yj = slice(int(ye[j]), int(ye[j + 1]))
            ny = np.linalg.norm(yy[yj, yj])
            if nx > 0.0 and ny > 0.0:
                cross = float(np.sum(yx[yj, xi] ** 2))
                out[i, j] = min(max(cross / (nx * ny), 0.0), 1.0)
    return out
