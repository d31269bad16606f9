"""Activations for a projection (section 6): the checks on target and source activation
matrices and the column scaling to [0, 1] by their maxima, with its inverse on P.

Silent columns (maximum 0) are divided by 1 instead of 0, so their scaled column stays all
zero; a silent source's row of P is 0 after rescaling (see ``analysis.projection``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError

FloatArray = NDArray[np.float64]


def _activations(name: str, values: ArrayLike) -> FloatArray:
    """``values`` as a finite, non-negative (N × n) float64 matrix, else ``UserError``."""
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] == 0 or array.shape[1] == 0:
        raise UserError(
            f"{name}: expected a non-empty (inputs × neurons) matrix, got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise UserError(f"{name}: activations contain NaN or infinity")
    if np.any(array < 0.0):
        raise UserError(
            f"{name}: activations must be non-negative (ReLU outputs); "
            f"the smallest is {array.min():g}"
        )
    if not np.any(array > 0.0):
        raise UserError(f"{name}: all activations are zero; no neuron fires on these inputs")
    return array


def _pair(A: ArrayLike, B: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Checked target A (N × M) and source B (N × K) on the same N inputs."""
    a = _activations("A (target activations)", A)
    b = _activations("B (source activations)", B)
    if a.shape[0] != b.shape[0]:
        raise UserError(
            f"A has {a.shape[0]} inputs (rows) but B has {b.shape[0]}; "
            "both must hold activations for the same inputs"
        )
    return a, b


def scale_columns(X: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Scale each column of X (N × n, ≥ 0) to [0, 1] by its maximum.

    Returns ``(X̄, maxima)``: X̄ = X / maxima with silent columns (maximum 0) divided by 1
    instead, so they stay all zero; ``maxima`` (n,) holds the true maxima, 0 for silent
    columns. These are α (target) or β (source) of section 6.
    """
    array = np.asarray(X, dtype=np.float64)
    maxima = array.max(axis=0)
    safe = np.where(maxima > 0.0, maxima, 1.0)
    return array / safe, maxima


def _rescale(P_bar: FloatArray, alpha: FloatArray, beta: FloatArray) -> FloatArray:
    """P_km = α_m / β_k · P̄_km (section 6); rows of silent sources (β_k = 0) are 0."""
    ratio = np.divide(
        alpha[None, :],
        beta[:, None],
        out=np.zeros((beta.size, alpha.size)),
        where=(beta > 0.0)[:, None],
    )
    return P_bar * ratio
