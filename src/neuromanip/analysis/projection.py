"""Projections of neuron activation between networks (Feldotto et al. 2022, section 6).

A projection P (K × M, non-negative) predicts the activations a ∈ ℝ^M of a *target*
network from the activations b ∈ ℝ^K of a *source* network on the same input:
â = bᵀP, or for N inputs at once Â = B P with A (N × M) and B (N × K).

Scaling (section 6)
    Columns are scaled to [0, 1] by their maxima, Ā = A / α and B̄ = B / β (α_m, β_k the
    column maxima), the projection P̄ is found between Ā and B̄ and rescaled to the
    original activations by P_km = α_m / β_k · P̄_km.

    *Silent columns* (maximum 0: the neuron never fires, activations being ≥ 0) are
    divided by 1 instead of 0, so their scaled column stays all zero and no NaN appears.
    A silent source neuron can predict nothing: its row of P is 0 (it is excluded from the
    greedy arg min, and the lasso leaves it at 0). A silent target neuron is predicted
    exactly by p_m = 0, and gets that column in both methods (α_m = 0 in the rescaling).

Methods
    ``"greedy"``: each target neuron copies the single source neuron nearest in the
    Eq. 2 distance (P̄_km = 1 for k = arg min_i d(m, i), else 0).
    ``"linear"``: the non-negative lasso of Eq. 5 for every target neuron, solved for all
    M targets together on the shared Gram matrix (``nonneg_lasso``).

The Eq. 5 solver is in ``analysis.lasso``, the metrics (Eq. 6–9) and ``layer_errors`` in
``analysis.projection_metrics``, the input transformations between arms of different joint
counts in ``sim.planar_inputs``; their public names are re-exported here.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.analysis.lasso import PAPER_LAMBDA as PAPER_LAMBDA
from neuromanip.analysis.lasso import LassoResult as LassoResult
from neuromanip.analysis.lasso import _check_lam
from neuromanip.analysis.lasso import lasso_objective as lasso_objective
from neuromanip.analysis.lasso import nonneg_lasso as nonneg_lasso
from neuromanip.analysis.lasso import nonneg_lasso_gram as nonneg_lasso_gram
from neuromanip.analysis.projection_metrics import coverage as coverage
from neuromanip.analysis.projection_metrics import layer_errors as layer_errors
from neuromanip.analysis.projection_metrics import layer_projection as layer_projection
from neuromanip.analysis.projection_metrics import normalized_error as normalized_error
from neuromanip.analysis.projection_metrics import projection_metrics as projection_metrics
from neuromanip.analysis.projection_metrics import saturation as saturation
from neuromanip.analysis.scaling import _pair, _rescale
from neuromanip.analysis.scaling import scale_columns as scale_columns
from neuromanip.errors import UserError
from neuromanip.sim.planar_inputs import INPUT_TRANSFORMS as INPUT_TRANSFORMS
from neuromanip.sim.planar_inputs import InputTransform as InputTransform
from neuromanip.sim.planar_inputs import transform_angles as transform_angles
from neuromanip.sim.planar_inputs import transform_observations as transform_observations

FloatArray = NDArray[np.float64]

Method = Literal["linear", "greedy"]
METHODS: tuple[str, ...] = get_args(Method)

_UNIT_ROUNDOFF = 2.0**-53


# --------------------------------------------------------------------------------------
# Greedy mapping
# --------------------------------------------------------------------------------------


def _episode_bounds(episode_lengths: Sequence[int] | ArrayLike, n: int) -> NDArray[np.int64]:
    lengths = np.asarray(episode_lengths)
    if (
        lengths.ndim != 1
        or lengths.size == 0
        or not np.issubdtype(lengths.dtype, np.integer)
        or np.any(lengths < 1)
        or int(lengths.sum()) != n
    ):
        raise UserError(
            f"episode_lengths: expected positive integers summing to the {n} inputs (rows), "
            f"got {np.asarray(episode_lengths).tolist()!r}"
        )
    return np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)


def cross_distance(
    A: ArrayLike,
    B: ArrayLike,
    *,
    episode_lengths: Sequence[int] | ArrayLike | None = None,
) -> FloatArray:
    """Eq. 2 distance between every source neuron k and target neuron m, shape (K × M).

    Both networks' columns are scaled by their maxima over all inputs (Z of Eq. 2). With
    ``episode_lengths`` (consecutive rows of A and B form the episodes, in order),
    d(m, k) = 1/|𝓔| Σ_E ‖ā_m^(E) − b̄_k^(E)‖₂ exactly as Eq. 2; without it the inputs
    count as one episode, d(m, k) = ‖ā_m − b̄_k‖₂ over all N rows. Units: the scaled
    activations are dimensionless, so is d (at most √T for episodes of T steps).

    Squared distances are computed as ‖ā‖² + ‖b̄‖² − 2 b̄ᵀā (one matrix product per
    episode), with the norms reduced by that identity's rounding bound 4(T + 2)u
    (u = 2⁻⁵³, T steps in the episode) as in ``analysis.distance``, then clipped at 0
    before the square root: identical scaled columns are at distance exactly 0. Silent
    neurons count as all-zero series, as there.
    """
    a, b = _pair(A, B)
    a_bar, _ = scale_columns(a)
    b_bar, _ = scale_columns(b)
    if episode_lengths is None:
        bounds = np.array([0, a.shape[0]], dtype=np.int64)
    else:
        bounds = _episode_bounds(episode_lengths, a.shape[0])
    total = np.zeros((b.shape[1], a.shape[1]))
    lengths = np.diff(bounds)
    if np.all(lengths == lengths[0]):
        # Equal episodes: batched products over chunks of episodes (same arithmetic).
        steps = int(lengths[0])
        a_ep = a_bar.reshape(-1, steps, a_bar.shape[1])
        b_ep = b_bar.reshape(-1, steps, b_bar.shape[1])
        shrink = 1.0 - 4.0 * (steps + 2) * _UNIT_ROUNDOFF
        chunk = max(1, int(2**22 // max(1, b.shape[1] * a.shape[1])))
        for e0 in range(0, a_ep.shape[0], chunk):
            a_c, b_c = a_ep[e0 : e0 + chunk], b_ep[e0 : e0 + chunk]
            squared = (
                shrink * np.einsum("enk,enk->ek", b_c, b_c)[:, :, None]
                + shrink * np.einsum("enm,enm->em", a_c, a_c)[:, None, :]
                - 2.0 * np.matmul(b_c.transpose(0, 2, 1), a_c)
            )
            total += np.sqrt(np.maximum(squared, 0.0)).sum(axis=0)
        return total / (bounds.size - 1)
    for start, stop in itertools.pairwise(bounds):
        a_e, b_e = a_bar[start:stop], b_bar[start:stop]
        shrink = 1.0 - 4.0 * (stop - start + 2) * _UNIT_ROUNDOFF
        squared = (
            shrink * np.einsum("nk,nk->k", b_e, b_e)[:, None]
            + shrink * np.einsum("nm,nm->m", a_e, a_e)[None, :]
            - 2.0 * (b_e.T @ a_e)
        )
        total += np.sqrt(np.maximum(squared, 0.0))
    return total / (bounds.size - 1)


def _greedy(alpha: FloatArray, beta: FloatArray, distance: FloatArray) -> FloatArray:
    """P̄^g (K × M): 1 at the nearest non-silent source of each firing target, else 0."""
    candidate = np.where((beta > 0.0)[:, None], distance, np.inf)
    nearest = np.argmin(candidate, axis=0)
    P_bar = np.zeros_like(distance)
    firing = np.flatnonzero(alpha > 0.0)
    P_bar[nearest[firing], firing] = 1.0
    return P_bar


# --------------------------------------------------------------------------------------
# The projection
# --------------------------------------------------------------------------------------


def project(
    A: ArrayLike,
    B: ArrayLike,
    *,
    method: Method = "linear",
    lam: float = PAPER_LAMBDA,
    distance: ArrayLike | None = None,
    episode_lengths: Sequence[int] | ArrayLike | None = None,
    tol: float = 1e-9,
    max_sweeps: int = 10_000,
) -> FloatArray:
    """Projection P (K × M, ≥ 0) predicting target activations A (N × M) from source
    activations B (N × K) on the same N inputs: Â = B P (section 6).

    Columns are scaled to [0, 1] by their maxima first and P is rescaled afterwards,
    P_km = α_m / β_k · P̄_km (see the module notes for silent neurons).

    ``method="linear"``: Eq. 5 with regularisation ``lam`` (λ, in units of the scaled
    activations squared; the paper's 50), solved by ``nonneg_lasso`` to ``tol``. The loss
    is summed, not averaged, over the N inputs, so a given λ shrinks less as N grows: the
    paper's 50 goes with its N (300 episodes of up to 60 steps).
    ``method="greedy"``: P̄_km = 1 for the source k nearest to target m in the Eq. 2
    distance: ``distance`` (K × M) if given (e.g. from the distance module), else
    ``cross_distance(A, B, episode_lengths=...)``.
    """
    if method not in METHODS:
        raise UserError(
            f"method: {method!r} is not a projection method; valid methods are {', '.join(METHODS)}"
        )
    a, b = _pair(A, B)
    lam = _check_lam(lam)
    a_bar, alpha = scale_columns(a)
    b_bar, beta = scale_columns(b)
    if method == "greedy":
        if distance is None:
            dist = cross_distance(a, b, episode_lengths=episode_lengths)
        else:
            dist = np.asarray(distance, dtype=np.float64)
            if dist.shape != (b.shape[1], a.shape[1]) or np.any(np.isnan(dist)):
                raise UserError(
                    f"distance: expected a (K × M) = {(b.shape[1], a.shape[1])} matrix "
                    f"without NaN, got shape {dist.shape}"
                )
        P_bar = _greedy(alpha, beta, dist)
    else:
        if distance is not None:
            raise UserError("distance: only method='greedy' uses a distance matrix")
        # Eq. 5: min ½‖B̄p − a_m/α_m‖² + λ‖p‖₁, p ≥ 0, for every target m at once.
        P_bar = nonneg_lasso(b_bar, a_bar, lam=lam, tol=tol, max_sweeps=max_sweeps).coef
    # Section 6: P_km = α_m / β_k · P̄_km fits the unscaled activations.
    return _rescale(P_bar, alpha, beta)
