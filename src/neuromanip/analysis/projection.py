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

Input transformations (``transform_observations``) turn Eq. 1 observations of the
target arm into inputs of a source network trained on an arm with another joint count.
Metrics: normalised error Ē (Eq. 6), saturation S (Eq. 7), coverage C (Eq. 8) and the
layer-wise projection matrix 𝒫 (Eq. 9); see the notes beside each function for where
the printed equations are read differently and why.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import warnings
from collections.abc import Sequence
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError
from neuromanip.sim.planar_arm import fingertip, observation

FloatArray = NDArray[np.float64]

Method = Literal["linear", "greedy"]
METHODS: tuple[str, ...] = get_args(Method)
InputTransform = Literal["naive", "balanced"]
INPUT_TRANSFORMS: tuple[str, ...] = get_args(InputTransform)

_UNIT_ROUNDOFF = 2.0**-53

PAPER_LAMBDA = 50.0
"""Regularisation strength λ of Eq. 5 used throughout the paper's section 6."""


# --------------------------------------------------------------------------------------
# Input checks and column scaling
# --------------------------------------------------------------------------------------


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


def _check_lam(lam: float) -> float:
    value = float(lam)
    if not (math.isfinite(value) and value >= 0.0):
        raise UserError(f"lam: {lam!r} is not allowed; use a finite λ ≥ 0 (the paper uses 50)")
    return value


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
# Linear mapping: the non-negative lasso of Eq. 5, all targets at once
# --------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class LassoResult:
    """Solution of ``nonneg_lasso`` for all targets."""

    coef: FloatArray
    """(K × M) minimisers p_m ≥ 0 stacked as columns."""
    objective: FloatArray
    """(M,) ½‖X p_m − y_m‖² + λ‖p_m‖₁ at ``coef`` (units of y²)."""
    gap: FloatArray
    """(M,) duality gap, an upper bound on objective − optimum (λ > 0; see ``nonneg_lasso``)."""
    sweeps: int
    """Coordinate-descent sweeps run (over the targets not yet converged)."""
    converged: bool
    """Whether every target met the tolerance within ``max_sweeps``."""


def _primal_dual(
    G: FloatArray, C: FloatArray, yy: FloatArray, P: FloatArray, lam: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Primal objective, duality gap and KKT violation of every column of P, from G, C.

    With r = y − Xp: ‖r‖² = yᵀy − 2cᵀp + pᵀGp and Xᵀr = c − Gp. The dual point
    θ = s·r with s = min(1, λ / max_k (Xᵀr)_k) is feasible for the non-negative lasso
    (Xᵀθ ≤ λ), with dual value yᵀθ − ½‖θ‖², so primal − dual bounds the suboptimality.
    """
    GP = G @ P
    cp = np.einsum("km,km->m", C, P)
    rr = np.maximum(yy - 2.0 * cp + np.einsum("km,km->m", P, GP), 0.0)
    primal = 0.5 * rr + lam * P.sum(axis=0)
    grad = GP - C + lam  # ∂/∂p of the objective
    corr_max = np.max(C - GP, axis=0)  # max_k (Xᵀr)_k
    if lam > 0.0:
        s = np.where(corr_max > lam, lam / np.maximum(corr_max, 1e-300), 1.0)
        dual = s * (yy - cp) - 0.5 * s * s * rr
        gap = np.maximum(primal - dual, 0.0)
    else:
        gap = np.full_like(primal, np.inf)
    violation = np.where(P > 0.0, np.abs(grad), np.maximum(-grad, 0.0)).max(axis=0)
    return primal, gap, violation


def _polish(
    G: FloatArray, C: FloatArray, P: FloatArray, lam: float, slack: float, rounds: int = 32
) -> None:
    """Replace each column of P by the exact solution on its support, where that is valid.

    An active-set refinement started from the support S that coordinate descent found: on
    S the optimum solves G_SS p_S = c_S − λ. Entries of that solution that are not positive
    leave S; otherwise the entry off S with the most negative gradient (below −``slack``,
    the allowance for rounding) joins S; otherwise the KKT conditions hold and the column
    is replaced. At most ``rounds`` solves per column; columns that do not finish are left
    to coordinate descent (the duality gap, not this step, decides convergence).
    """
    for m in range(P.shape[1]):
        support = np.flatnonzero(P[:, m] > 0.0)
        for _ in range(rounds):
            if support.size == 0:
                break
            try:
                p_s = np.linalg.solve(G[np.ix_(support, support)], C[support, m] - lam)
            except np.linalg.LinAlgError:
                break
            if not np.all(p_s > 0.0):
                support = support[p_s > 0.0]
                continue
            grad = G[:, support] @ p_s - C[:, m] + lam
            grad[support] = 0.0
            worst = int(np.argmin(grad))
            if grad[worst] < -slack:
                support = np.sort(np.append(support, worst))
                continue
            P[:, m] = 0.0
            P[support, m] = p_s
            break


def nonneg_lasso(
    X: ArrayLike,
    Y: ArrayLike,
    *,
    lam: float,
    tol: float = 1e-9,
    max_sweeps: int = 10_000,
    check_every: int = 10,
    polish: bool = True,
) -> LassoResult:
    """Solve min_p ½‖X p − y_m‖² + λ‖p‖₁ s.t. p ≥ 0 for every column y_m of Y (Eq. 5).

    X is (N × K), Y (N × M); returns the (K × M) minimisers. All targets share the Gram
    matrix G = XᵀX (K × K) and C = XᵀY (K × M), so after two matrix products the work is
    independent of N:

    1. Cyclic coordinate descent over the K rows of P, vectorised across targets:
       p_k ← max(0, p_k − (G_k· P − C_k· + λ) / G_kk) (the exact minimiser in coordinate k).
    2. Every ``check_every`` sweeps, each column is replaced by the exact solution of an
       active-set refinement of its current support when that satisfies the KKT
       conditions (``_polish``; ``polish=False`` leaves coordinate descent alone), and
       convergence is checked.
    3. A target is done when its duality gap is at most ``tol · ½‖y_m‖²`` (λ > 0; the gap
       bounds the objective's distance to the optimum), or, for λ = 0 where this dual
       bound is not available, when its largest KKT violation is at most
       ``tol · max_k G_kk``. Done targets drop out of later sweeps.

    Scikit-learn's ``Lasso(positive=True, fit_intercept=False)`` minimises
    (1/(2N))‖y − Xw‖² + α‖w‖₁ = (1/N)·[½‖y − Xw‖² + (αN)‖w‖₁], so it has the same
    minimiser for α = λ / N (``benchmarks/projection.py`` compares the two).
    Columns of X that are all zero (G_kk = 0) keep p_k = 0. Warns (``RuntimeWarning``)
    when ``max_sweeps`` is reached before every target converged.
    """
    lam = _check_lam(lam)
    x = np.asarray(X, dtype=np.float64)
    y = np.asarray(Y, dtype=np.float64)
    if x.ndim != 2 or y.ndim != 2 or x.shape[0] != y.shape[0]:
        raise UserError(f"nonneg_lasso: X {x.shape} and Y {y.shape} must be (N × K), (N × M)")
    if not (tol > 0.0 and max_sweeps >= 1 and check_every >= 1):
        raise UserError("nonneg_lasso: tol must be > 0, max_sweeps and check_every ≥ 1")
    return nonneg_lasso_gram(
        x.T @ x,
        x.T @ y,
        np.einsum("nm,nm->m", y, y),
        lam=lam,
        tol=tol,
        max_sweeps=max_sweeps,
        check_every=check_every,
        polish=polish,
    )


def nonneg_lasso_gram(
    G: ArrayLike,
    C: ArrayLike,
    yy: ArrayLike,
    *,
    lam: float,
    tol: float = 1e-9,
    max_sweeps: int = 10_000,
    check_every: int = 10,
    polish: bool = True,
) -> LassoResult:
    """``nonneg_lasso`` from the Gram products G = XᵀX (K × K), C = XᵀY (K × M) and
    yy = (‖y_m‖²)_m (M,): the same solver and stopping rule, for callers that solve many
    problems on blocks of one Gram matrix (``layer_errors``)."""
    lam = _check_lam(lam)
    G = np.asarray(G, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    yy = np.asarray(yy, dtype=np.float64)
    if G.ndim != 2 or G.shape[0] != G.shape[1] or C.ndim != 2 or C.shape[0] != G.shape[0]:
        raise UserError(f"nonneg_lasso_gram: G {G.shape} and C {C.shape} must be (K × K), (K × M)")
    if yy.shape != (C.shape[1],):
        raise UserError(f"nonneg_lasso_gram: yy {yy.shape} must hold one value per target")
    if not (tol > 0.0 and max_sweeps >= 1 and check_every >= 1):
        raise UserError("nonneg_lasso: tol must be > 0, max_sweeps and check_every ≥ 1")
    diag = np.diag(G).copy()
    rows = np.flatnonzero(diag > 0.0)
    kkt_tol = tol * max(float(diag.max(initial=0.0)), 1.0)
    K, M = C.shape
    P = np.zeros((K, M))

    def undone(cols: NDArray[np.intp]) -> NDArray[np.intp]:
        _, gap, violation = _primal_dual(G, C[:, cols], yy[cols], P[:, cols], lam)
        done = gap <= tol * 0.5 * yy[cols] if lam > 0.0 else violation <= kkt_tol
        return cols[~done]

    todo = undone(np.arange(M))
    sweeps = 0
    while todo.size and sweeps < max_sweeps:
        P_t = P[:, todo]
        C_t = C[:, todo]
        for _ in range(min(check_every, max_sweeps - sweeps)):
            for k in rows:
                grad_k = G[k] @ P_t - C_t[k] + lam
                np.maximum(P_t[k] - grad_k / diag[k], 0.0, out=P_t[k])
            sweeps += 1
        if polish:
            _polish(G, C_t, P_t, lam, kkt_tol)
        P[:, todo] = P_t
        todo = undone(todo)
    objective, gap, _ = _primal_dual(G, C, yy, P, lam)
    if todo.size:
        warnings.warn(
            f"nonneg_lasso: {todo.size} of {M} targets did not reach tol={tol:g} within "
            f"max_sweeps={max_sweeps}",
            RuntimeWarning,
            stacklevel=2,
        )
    return LassoResult(
        coef=P, objective=objective, gap=gap, sweeps=sweeps, converged=todo.size == 0
    )


def lasso_objective(X: ArrayLike, Y: ArrayLike, P: ArrayLike, *, lam: float) -> FloatArray:
    """Eq. 5 objective ½‖X p_m − y_m‖² + λ‖p_m‖₁ of every column, shape (M,), computed
    directly from the (N × K) data (not the Gram matrix)."""
    coef = np.asarray(P, dtype=np.float64)
    residual = np.asarray(Y, dtype=np.float64) - np.asarray(X, dtype=np.float64) @ coef
    return 0.5 * np.einsum("nm,nm->m", residual, residual) + lam * np.abs(coef).sum(axis=0)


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


# --------------------------------------------------------------------------------------
# Input transformations between arms of different joint counts
# --------------------------------------------------------------------------------------


def _arc_pose(tip: FloatArray, n_joints: int, bend_sign: FloatArray) -> FloatArray:
    """Angles (a, b, …, b) of an n-joint arm of unit reach whose fingertip is ``tip``.

    Links of length 1/n at absolute angles a + i·b (i = 0 … n−1) sum to a vector of length
    ρ(b) = sin(n b/2) / (n sin(b/2)) at angle a + (n−1) b/2; ρ falls monotonically from 1
    to 0 on b ∈ [0, 2π/n], so ρ(b) = |tip| is solved by bisection (60 halvings: exact to
    float64). Angles are measured from the vertical, as in ``sim.planar_arm``.
    """
    radius = np.clip(np.linalg.norm(tip, axis=-1), 0.0, 1.0)
    heading = np.arctan2(tip[..., 0], tip[..., 1])
    lo = np.zeros_like(radius)
    hi = np.full_like(radius, 2.0 * math.pi / n_joints)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        half = 0.5 * mid
        rho = np.where(half > 0.0, np.sin(n_joints * half) / (n_joints * np.sin(half)), 1.0)
        too_straight = rho > radius
        lo = np.where(too_straight, mid, lo)
        hi = np.where(too_straight, hi, mid)
    bend = bend_sign * 0.5 * (lo + hi)
    first = heading - 0.5 * (n_joints - 1) * bend
    return np.concatenate(
        [first[..., None], np.repeat(bend[..., None], n_joints - 1, axis=-1)], axis=-1
    )


def transform_angles(
    angles_rad: ArrayLike, *, source_joints: int, method: InputTransform
) -> FloatArray:
    """Map target-arm joint angles θ′ (..., n_t) to source-arm angles θ (..., n_s) (rad).

    The inputs come from episodes of the target network; the source network receives the
    result. The paper's mapping "a-b" has source a and target b, so its 4-2 is 4 ← 2 here.
    Both arms are the homogeneous arms of ``sim.planar_arm``: equal links and the same
    total reach (relative angles, measured from the vertical).

    ``"naive"`` (Figure 6 D1): θ_i = θ′_i for the joints both arms have; source joints the
    target lacks are set to angle 0 (the feature pair becomes sin 0 = 0, cos 0 = 1, not
    two zero features); target joints the source lacks are dropped. For 4 ← 2 this is the
    paper's θ₁ = θ₁′, θ₂ = θ₂′, θ₃ = θ₄ = 0.

    ``"balanced"`` (Figure 6 D2): the source arm takes a pose with the target's fingertip.
    * n_s = n_t: unchanged.
    * n_s a multiple r·n_t (4 ← 2): target joint j is copied to the source joint at the
      same place along the arm, θ_{(j−1)r+1} = θ′_j, the other source joints are 0, so
      every target link is replaced by r straight source links of the same total length:
      the paper's θ₁ = θ₁′, θ₃ = θ₂′, θ₂ = θ₄ = 0. Exact fingertip.
    * otherwise (3 ← 2, 4 ← 3, and every n_s < n_t: 2 ← 3, 2 ← 4, 3 ← 4): the target's
      bend is duplicated evenly over the source joints, θ = (a, b, …, b), with b solved so
      that the source fingertip equals the target's (``_arc_pose``) and the sign of b that
      of the target's net bend θ′₂ + … + θ′_n (+ when 0). Exact fingertip: any point the
      target reaches lies within the common reach. Joint limits are not applied (|b| can
      pass 160° only for the 2-joint source and fingertips nearer than 0.17 reach).
    """
    if method not in INPUT_TRANSFORMS:
        raise UserError(
            f"input transform: {method!r} is not known; valid transforms are "
            f"{', '.join(INPUT_TRANSFORMS)}"
        )
    theta = np.asarray(angles_rad, dtype=np.float64)
    if theta.ndim < 1 or theta.shape[-1] < 1:
        raise UserError(f"angles_rad: expected shape (..., n_joints), got {theta.shape}")
    n_t = theta.shape[-1]
    n_s = int(source_joints)
    if n_s < 1:
        raise UserError(f"source_joints: {source_joints!r} is not allowed; use n ≥ 1")
    batch = theta.shape[:-1]
    if n_s == n_t:
        return theta.copy()
    if method == "naive" or (n_s > n_t and n_s % n_t == 0):
        out = np.zeros((*batch, n_s))
        if method == "naive":
            common = min(n_s, n_t)
            out[..., :common] = theta[..., :common]
        else:
            out[..., :: n_s // n_t] = theta
        return out
    tip = fingertip(theta, np.full(n_t, 1.0 / n_t))
    net_bend = theta[..., 1:].sum(axis=-1)
    sign = np.where(net_bend < 0.0, -1.0, 1.0)
    return _arc_pose(tip, n_s, sign)


def transform_observations(
    obs: ArrayLike, *, source_joints: int, method: InputTransform
) -> FloatArray:
    """Turn Eq. 1 observations of the target arm (..., 2 n_t + 2) into inputs of a network
    trained on an ``source_joints``-joint arm (..., 2 n_s + 2).

    The layout is [sin θ1, cos θ1, …, sin θn, cos θn, x*, y*] (``sim.planar_arm.
    observation``); angles are recovered as atan2(sin, cos), mapped by
    ``transform_angles`` and encoded again; the goal (x*, y*) (m) is passed unchanged.
    """
    x = np.asarray(obs, dtype=np.float64)
    if x.ndim < 1 or x.shape[-1] < 4 or x.shape[-1] % 2:
        raise UserError(f"obs: expected Eq. 1 observations of shape (..., 2n + 2), got {x.shape}")
    n_t = (x.shape[-1] - 2) // 2
    sincos = x[..., : 2 * n_t].reshape(*x.shape[:-1], n_t, 2)
    theta = np.arctan2(sincos[..., 0], sincos[..., 1])
    mapped = transform_angles(theta, source_joints=source_joints, method=method)
    return observation(mapped, x[..., 2 * n_t :])


# --------------------------------------------------------------------------------------
# Metrics (section 6.1)
# --------------------------------------------------------------------------------------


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
