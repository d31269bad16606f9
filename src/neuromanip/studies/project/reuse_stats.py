"""Statistics of the reuse experiment: t and Welch intervals, a percentile bootstrap, and
the log-rank test on right-censored episodes-to-validate (a run that never passes is
censored at the budget every run shares)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats


def t_interval(values: np.ndarray) -> tuple[float | None, float | None]:
    """The 95 % t interval of the mean of ``values`` (None, None for fewer than two)."""
    if values.size < 2:
        return None, None
    half = stats.t.ppf(0.975, values.size - 1) * values.std(ddof=1) / math.sqrt(values.size)
    return float(values.mean() - half), float(values.mean() + half)


def welch(x: np.ndarray, y: np.ndarray) -> tuple[float | None, float | None, float | None]:
    """Mean difference x − y with its Welch 95 % interval and two-sided p value."""
    if x.size < 2 or y.size < 2:
        return None, None, None
    vx, vy = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se = math.sqrt(vx + vy)
    diff = float(x.mean() - y.mean())
    if se == 0.0:
        return diff, diff, None
    dof = (vx + vy) ** 2 / (vx**2 / (x.size - 1) + vy**2 / (y.size - 1))
    half = float(stats.t.ppf(0.975, dof) * se)
    p = float(2.0 * stats.t.sf(abs(diff) / se, dof))
    return diff - half, diff + half, p


def bootstrap(x: np.ndarray, y: np.ndarray, seed: int) -> tuple[float | None, float | None]:
    """Percentile 95 % interval of the mean difference x − y (10,000 seeded resamples)."""
    if x.size < 2 or y.size < 2:
        return None, None
    rng = np.random.default_rng(seed)
    diffs = rng.choice(x, size=(10_000, x.size)).mean(axis=1) - rng.choice(
        y, size=(10_000, y.size)
    ).mean(axis=1)
    lo, hi = np.percentile(diffs, [2.5, 97.5])
    return float(lo), float(hi)


def censored_episodes(raw: list[int | None], budget_episodes: int) -> stats.CensoredData:
    """Episodes-to-validate as right-censored data: None (never passed) is censored at
    the budget shared by every run."""
    passed = [float(e) for e in raw if e is not None]
    return stats.CensoredData(
        uncensored=passed, right=[float(budget_episodes)] * (len(raw) - len(passed))
    )


def logrank_p(x: list[int | None], y: list[int | None], budget_episodes: int) -> float | None:
    """Two-sided log-rank p value of two conditions' episodes-to-validate (None: censored
    at the budget); None when no run of either passed (the test is then undefined)."""
    if all(e is None for e in [*x, *y]):
        return None
    data = (censored_episodes(v, budget_episodes) for v in (x, y))
    return float(stats.logrank(*data).pvalue)
