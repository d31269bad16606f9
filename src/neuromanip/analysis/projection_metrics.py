"""How good and how structured a projection is (Feldotto et al. 2022, section 6.1):
normalised error Ē (Eq. 6), saturation S (Eq. 7), coverage C (Eq. 8), the layer-wise
projection matrix 𝒫 (Eq. 9), and ``layer_errors``, Ē of the Eq. 5 projection from each
source layer onto each target layer. See the notes beside each function for where the
printed equations are read differently and why.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.analysis.lasso import PAPER_LAMBDA, nonneg_lasso_gram
from neuromanip.analysis.scaling import _activations, _pair, _rescale, scale_columns
from neuromanip.errors import UserError

FloatArray = NDArray[np.float64]


def _projection_matrix(P: ArrayLike) -> FloatArray:
    matrix = np.asarray(P, dtype=np.float64)
    if matrix.ndim != 2 or matrix.size == 0:
        raise UserError(f"P: expected a non-empty (K × M) matrix, got shape {matrix.shape}")
    if not np.all(np.isfinite(matrix)) or np.any(matrix < 0.0):
        raise UserError("P: a projection must be finite and non-negative")
    return matrix


def _weights(P: ArrayLike, B: ArrayLike | None) -> FloatArray:
    """The matrix the structure metrics read: P, or β_k P_km when B is given."""
    matrix = _projection_matrix(P)
    if B is None:
        return matrix
    b = _activations("B (source activations)", B)
    if b.shape[1] != matrix.shape[0]:
        raise UserError(f"P has {matrix.shape[0]} rows but B has {b.shape[1]} source neurons")
    return matrix * b.max(axis=0)[:, None]


def _distributions(W: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Columns normalised to sum 1, q_m = w_m / ‖w_m‖₁, and which columns are non-zero.

    Zero columns (p_m = 0: the target is predicted as silent) have no distribution over
    sources; they are returned as 0 and left out of the averages of S, C and 𝒫.
    """
    totals = W.sum(axis=0)
    used = totals > 0.0
    Q = np.divide(W, totals[None, :], out=np.zeros_like(W), where=used[None, :])
    return Q, used


def _entropy_base_k(Q: FloatArray, K: int) -> FloatArray:
    """Entropy −Σ_k q_k log_K q_k of each column (0 log 0 = 0), in [0, 1]."""
    logs = np.log(Q, out=np.zeros_like(Q), where=Q > 0.0)
    return -(Q * logs).sum(axis=0) / math.log(K)


def normalized_error(P: ArrayLike, A: ArrayLike, B: ArrayLike) -> float:
    """Eq. 6: Ē = Σ_m ‖a_m − B p_m‖₁ / ‖A‖₁ on validation activations A (N × M), B (N × K).

    The mean absolute error of the prediction B P over that of the zero projection
    (E(P₀) = ‖A‖₁, the entrywise L1 norm), so P₀ gives 1 and an exact prediction 0. Uses
    the unscaled activations with the rescaled P of ``project``.
    """
    a, b = _pair(A, B)
    matrix = _projection_matrix(P)
    if matrix.shape != (b.shape[1], a.shape[1]):
        raise UserError(
            f"P: expected shape (K × M) = {(b.shape[1], a.shape[1])}, got {matrix.shape}"
        )
    return float(np.abs(a - b @ matrix).sum() / np.abs(a).sum())


def saturation(P: ArrayLike, B: ArrayLike | None = None) -> float:
    """Eq. 7: S = 1/M Σ_m H_K(p_m / ‖p_m‖₁), the mean normalised entropy of the columns.

    As printed, Eq. 7 takes −Σ_k P_km log_K P_km of the raw entries, which lies in [0, 1]
    only when every column sums to 1 (a uniform column of entries c gives −K c log_K c,
    not 1). Following the stated meaning, each column is normalised to a distribution
    first: one-hot columns give 0, uniform columns 1. Zero columns are left out of the
    mean; if every column is zero, S = 0. With K = 1 the entropy is 0 by definition.
    With ``B``, the weights β_k P_km (= α_m P̄_km) are read instead of P, which makes S
    invariant to scaling a source neuron (see ``projection_metrics``).
    """
    W = _weights(P, B)
    K = W.shape[0]
    Q, used = _distributions(W)
    if K == 1 or not used.any():
        return 0.0
    return float(_entropy_base_k(Q[:, used], K).mean())


def coverage(P: ArrayLike, B: ArrayLike | None = None) -> float:
    """Eq. 8: C = −Σ_k κ_k log_K κ_k with κ_k = 1/M Σ_m P_km / ‖p_m‖₁.

    κ is the distribution over source neurons reached by picking a target uniformly and
    passing to a source by p_m / ‖p_m‖₁; C is its entropy in base K, in [0, 1]. The
    printed prefactor 1/K is dropped: κ already sums to 1, and with it a uniform map would
    give C = 1/K instead of the stated 1 (and the reflexive map 1/K instead of 1). Zero
    columns are left out of κ's average; if every column is zero, C = 0 (nothing of the
    source is used). With K = 1, C = 0. ``B`` as in ``saturation``.
    """
    W = _weights(P, B)
    K = W.shape[0]
    Q, used = _distributions(W)
    if K == 1 or not used.any():
        return 0.0
    kappa = Q[:, used].mean(axis=1)
    return float(_entropy_base_k(kappa[:, None], K)[0])


def _layer_index(sizes: Sequence[int], total: int, name: str) -> NDArray[np.intp]:
    counts = np.asarray(sizes)
    if (
        counts.ndim != 1
        or counts.size == 0
        or not np.issubdtype(counts.dtype, np.integer)
        or np.any(counts < 1)
        or int(counts.sum()) != total
    ):
        raise UserError(
            f"{name}: expected positive layer sizes summing to {total} neurons, "
            f"got {np.asarray(sizes).tolist()!r}"
        )
    return np.repeat(np.arange(counts.size), counts)


def layer_projection(
    P: ArrayLike,
    *,
    source_layers: Sequence[int],
    target_layers: Sequence[int],
    B: ArrayLike | None = None,
) -> FloatArray:
    """Eq. 9: 𝒫_ij = 1/|L_j| Σ_{k ∈ L_i} Σ_{m ∈ L_j} P_km / ‖p_m‖₁, shape (I × J).

    The probability of reaching source layer i when starting from a uniformly random
    neuron of target layer j. ``source_layers`` / ``target_layers`` are the layer sizes,
    in the order of P's rows / columns. Zero columns are left out (|L_j| counts the
    target neurons with p_m ≠ 0), so every column of 𝒫 sums to 1, or is 0 when all of
    layer j's columns are zero. ``B`` as in ``saturation``.
    """
    W = _weights(P, B)
    rows = _layer_index(source_layers, W.shape[0], "source_layers")
    cols = _layer_index(target_layers, W.shape[1], "target_layers")
    Q, used = _distributions(W)
    n_i, n_j = int(rows.max()) + 1, int(cols.max()) + 1
    by_source = np.zeros((n_i, W.shape[1]))
    np.add.at(by_source, rows, Q)
    out = np.zeros((n_i, n_j))
    np.add.at(out.T, cols, by_source.T)
    counts = np.bincount(cols[used], minlength=n_j).astype(np.float64)
    return np.divide(out, counts[None, :], out=np.zeros_like(out), where=counts[None, :] > 0)


def projection_metrics(
    P: ArrayLike, A: ArrayLike, B: ArrayLike, *, scale_invariant: bool = True
) -> dict[str, float]:
    """Ē (Eq. 6), S (Eq. 7) and C (Eq. 8) of projection P (K × M) on validation
    activations A (N × M, target) and B (N × K, source).

    Keys ``normalized_error``, ``saturation``, ``coverage``. With ``scale_invariant``
    (default) S and C read the weights β_k P_km, the source neuron's share of the
    prediction at its peak activation: these do not change when a source neuron's
    activations are multiplied by a constant (P_km scales inversely; section 6 asks for
    invariance to neuron scaling), and for a P from ``project`` they are the scaled
    projection α_m P̄_km up to the column factor that the normalisation removes. With
    ``scale_invariant=False`` they read P as printed.
    """
    source = B if scale_invariant else None
    return {
        "normalized_error": normalized_error(P, A, B),
        "saturation": saturation(P, source),
        "coverage": coverage(P, source),
    }


def layer_errors(
    A_fit: ArrayLike,
    B_fit: ArrayLike,
    A_val: ArrayLike,
    B_val: ArrayLike,
    *,
    source_layers: Sequence[int],
    target_layers: Sequence[int],
    lam: float = PAPER_LAMBDA,
    tol: float = 1e-9,
) -> FloatArray:
    """Ē (Eq. 6, on A_val, B_val) of the linear projection (Eq. 5) fit on A_fit, B_fit
    from source layer i alone onto target layer j alone, for every pair: (I × J).

    The same as ``project(A_fit[:, L_j], B_fit[:, L_i])`` scored by ``normalized_error``
    (column scaling is per neuron, so slicing commutes with it), but all 𝐼·𝐽 problems
    share one Gram matrix of the scaled source activations. A source layer silent on the
    fit inputs predicts nothing (Ē = 1); a target layer silent on the validation inputs
    has no Ē (NaN).
    """
    a_fit, b_fit = _pair(A_fit, B_fit)
    a_val, b_val = _pair(A_val, B_val)
    if a_fit.shape[1] != a_val.shape[1] or b_fit.shape[1] != b_val.shape[1]:
        raise UserError(
            f"A_fit/A_val have {a_fit.shape[1]}/{a_val.shape[1]} and B_fit/B_val "
            f"{b_fit.shape[1]}/{b_val.shape[1]} neurons; fit and validation must match"
        )
    rows = _layer_index(source_layers, b_fit.shape[1], "source_layers")
    cols = _layer_index(target_layers, a_fit.shape[1], "target_layers")
    a_bar, alpha = scale_columns(a_fit)
    b_bar, beta = scale_columns(b_fit)
    G = b_bar.T @ b_bar
    C = b_bar.T @ a_bar
    yy = np.einsum("nm,nm->m", a_bar, a_bar)
    out = np.full((int(rows.max()) + 1, int(cols.max()) + 1), np.nan)
    sources = [np.flatnonzero(rows == i) for i in range(out.shape[0])]
    targets = [np.flatnonzero(cols == j) for j in range(out.shape[1])]
    b_parts = [np.ascontiguousarray(b_val[:, src]) for src in sources]
    a_parts = [np.ascontiguousarray(a_val[:, tgt]) for tgt in targets]
    for i, src in enumerate(sources):
        for j, tgt in enumerate(targets):
            total = np.abs(a_parts[j]).sum()
            if total == 0.0:
                continue
            P_bar = nonneg_lasso_gram(
                G[np.ix_(src, src)], C[np.ix_(src, tgt)], yy[tgt], lam=lam, tol=tol
            ).coef
            P = _rescale(P_bar, alpha[tgt], beta[src])
            out[i, j] = np.abs(a_parts[j] - b_parts[i] @ P).sum() / total
    return out
