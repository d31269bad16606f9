"""Batched non-negative lasso (Eq. 5) against scikit-learn, target by target.

Data: activations of the second hidden layer (ReLU) of two random networks (He-initialised,
widths 64 → K and 64 → M) on Eq. 1 observations of a 3-joint arm, N = episodes × steps
inputs (random poses and goals), columns scaled to [0, 1] as ``project`` does. These are
correlated, partly silent-on-some-inputs columns, like real layer activations.

Ours: ``nonneg_lasso`` on all M targets at once (including the two Gram products).
sklearn: ``Lasso(alpha=λ/N, positive=True, fit_intercept=False)`` fitted per target
(sklearn minimises (1/(2N))‖y − Xw‖² + α‖w‖₁, the same minimiser as
½‖y − Xw‖² + λ‖w‖₁ for α = λ/N), three ways:
  * matched: sklearn ``tol`` set to the same duality-gap tolerance as ours
    (sklearn stops at gap ≤ tol·‖y‖²/N in its scaling, ours at gap ≤ tol·½‖y‖²);
  * default: sklearn's default tol = 1e-4;
  * gram: matched tol with the Gram matrix precomputed (``precompute=G``).
sklearn runs on the first ``--sklearn-targets`` targets and its time is extrapolated to
all M (it is a loop over independent targets); ``--sklearn-targets 0`` fits all.
Objective differences are relative, (ours − sklearn) / sklearn, over the fitted targets:
negative means ours is lower.

The issue's goal (``benchmarks/projection.py``): K = M = 300, N = 18,000, objective equal
to sklearn's to 1e-6 relative and >= 20x faster than sklearn fitted target by target. The
verdict compares with the *default*-tolerance sklearn fit (its usual use, and the fastest
of the three); the matched-tolerance rows show the objective agreement. Results go to
``benchmarks/results/projection.json`` with the load average.

    .venv/bin/python benchmarks/projection.py                       # sklearn on 30 targets
    .venv/bin/python benchmarks/projection.py --sklearn-targets 0   # sklearn on all 300
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
from sklearn.linear_model import Lasso
from threadpoolctl import threadpool_limits

from neuromanip.analysis.projection import lasso_objective, nonneg_lasso, scale_columns
from neuromanip.sim.planar_arm import ArmConfig, observation, sample_goals


def layer_activations(obs: np.ndarray, width: int, rng: np.random.Generator) -> np.ndarray:
    """Second hidden layer of a random ReLU network (64 → ``width``) on ``obs``."""
    w1 = rng.normal(size=(obs.shape[1], 64)) * np.sqrt(2.0 / obs.shape[1])
    b1 = rng.normal(size=64) * 0.1
    hidden = np.maximum(obs @ w1 + b1, 0.0)
    w2 = rng.normal(size=(64, width)) * np.sqrt(2.0 / 64)
    b2 = rng.normal(size=width) * 0.1
    return np.maximum(hidden @ w2 + b2, 0.0)


def sklearn_fit(
    X: np.ndarray, Y: np.ndarray, lam: float, tol: float, precompute: np.ndarray | bool
) -> tuple[np.ndarray, float]:
    """Per-target sklearn fits of the Eq. 5 problems: coefficients (K × M'), seconds."""
    n = X.shape[0]
    start = time.perf_counter()
    coefs = []
    for m in range(Y.shape[1]):
        model = Lasso(
            alpha=lam / n,  # Eq. 5's λ in sklearn's 1/(2N) scaling
            positive=True,
            fit_intercept=False,
            tol=tol,
            max_iter=100_000,
            precompute=precompute,
        )
        model.fit(X, Y[:, m])
        coefs.append(model.coef_)
    return np.stack(coefs, axis=1), time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=300, help="sample episodes")
    parser.add_argument("--steps", type=int, default=60, help="steps per episode")
    parser.add_argument("--k", type=int, default=300, help="source neurons K")
    parser.add_argument("--m", type=int, default=300, help="target neurons M")
    parser.add_argument("--lam", type=float, default=50.0, help="Eq. 5 λ (paper: 50)")
    parser.add_argument("--tol", type=float, default=1e-9, help="our relative gap tolerance")
    parser.add_argument(
        "--sklearn-targets", type=int, default=30, help="targets sklearn fits (0: all M)"
    )
    parser.add_argument("--threads", type=int, default=1, help="BLAS threads for both")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    arm = ArmConfig(n_joints=3)
    n = args.episodes * args.steps
    angles = rng.uniform(-arm.joint_limits_rad, arm.joint_limits_rad, size=(n, arm.n_joints))
    obs = observation(angles, sample_goals(arm, rng, n))
    X = scale_columns(layer_activations(obs, args.k, rng))[0]
    Y = scale_columns(layer_activations(obs, args.m, rng))[0]
    fitted = args.m if args.sklearn_targets <= 0 else min(args.sklearn_targets, args.m)
    scale = args.m / fitted

    with threadpool_limits(limits=args.threads):
        start = time.perf_counter()
        ours = nonneg_lasso(X, Y, lam=args.lam, tol=args.tol)
        t_ours = time.perf_counter() - start
        f_ours = lasso_objective(X, Y, ours.coef, lam=args.lam)[:fitted]
        gram = X.T @ X
        rows = []
        variants: list[tuple[str, float, np.ndarray | bool]] = [
            ("matched", args.tol / 2.0, False),
            ("default", 1e-4, False),
            ("gram", args.tol / 2.0, gram),
        ]
        for name, tol, pre in variants:
            coef, seconds = sklearn_fit(X, Y[:, :fitted], args.lam, tol, pre)
            f_sk = lasso_objective(X, Y[:, :fitted], coef, lam=args.lam)
            rel = (f_ours - f_sk) / f_sk
            rows.append((name, seconds * scale, float(rel.max()), float(rel.min())))

    print(
        f"N={n} K={args.k} M={args.m} lam={args.lam} (sklearn alpha={args.lam / n:.3e}) "
        f"threads={args.threads}; sklearn fitted {fitted} of {args.m} targets"
        + (f", times x{scale:g}" if scale != 1 else "")
    )
    print(
        f"ours: {t_ours:.3f} s, {ours.sweeps} sweeps, converged={ours.converged}, "
        f"max rel gap {float((ours.gap / np.maximum(ours.objective, 1e-300)).max()):.1e}, "
        f"nonzeros/target {np.count_nonzero(ours.coef) / args.m:.1f}"
    )
    print(
        f"{'sklearn':<10}{'time (s)':>10}{'speed-up':>10}{'max rel diff':>15}{'min rel diff':>15}"
    )
    for name, seconds, worst, best in rows:
        print(f"{name:<10}{seconds:>10.2f}{seconds / t_ours:>9.1f}x{worst:>15.2e}{best:>15.2e}")
    by_name = {name: (seconds, worst, best) for name, seconds, worst, best in rows}
    # Objective agreement: against the matched-tolerance fit, |relative difference|.
    agreement = max(abs(by_name["matched"][1]), abs(by_name["matched"][2]))
    speedup = by_name["default"][0] / t_ours
    verdict = {
        "objective_rel_diff_max": agreement,
        "objective_goal": 1e-6,
        "objective_ok": agreement <= 1e-6,
        "speedup_vs_default_sklearn": speedup,
        "speedup_vs_matched_sklearn": by_name["matched"][0] / t_ours,
        "speedup_vs_gram_sklearn": by_name["gram"][0] / t_ours,
        "speedup_goal": 20.0,
        "speedup_ok": speedup >= 20.0,
    }
    print(
        f"goal: objective within 1e-6 ({agreement:.1e}: {verdict['objective_ok']}), "
        f">= 20x faster than default sklearn ({speedup:.0f}x: {verdict['speedup_ok']})"
    )
    record = {
        "N": n,
        "K": args.k,
        "M": args.m,
        "lam": args.lam,
        "sklearn_alpha": args.lam / n,
        "threads": args.threads,
        "sklearn_targets_fitted": fitted,
        "sklearn_times_extrapolated_by": scale,
        "ours_s": t_ours,
        "ours_sweeps": ours.sweeps,
        "ours_converged": ours.converged,
        "sklearn": {
            name: {"s": s_, "rel_diff_max": w, "rel_diff_min": b} for name, s_, w, b in rows
        },
        **verdict,
        "load_average_1_5_15": list(os.getloadavg()),
    }
    out = Path(__file__).parent / "results" / "projection.json"
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
