"""The non-negative lasso of Eq. 5 (Feldotto et al. 2022, section 6), solved for many
targets at once on a shared Gram matrix: min_p ½‖X p − y_m‖² + λ‖p‖₁ s.t. p ≥ 0.

``nonneg_lasso`` takes the data, ``nonneg_lasso_gram`` the Gram products (for callers that
solve many problems on blocks of one Gram matrix); ``lasso_objective`` evaluates Eq. 5.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError

FloatArray = NDArray[np.float64]

PAPER_LAMBDA = 50.0
"""Regularisation strength λ of Eq. 5 used throughout the paper's section 6."""


def _check_lam(lam: float) -> float:
    value = float(lam)
    if not (math.isfinite(value) and value >= 0.0):
        raise UserError(f"lam: {lam!r} is not allowed; use a finite λ ≥ 0 (the paper uses 50)")
    return value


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
