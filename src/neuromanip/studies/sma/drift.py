"""The ambient scenarios: the 15 -> 35 C drift and the 10 C step, for any controller."""

from __future__ import annotations

from typing import Any

import numpy as np

from neuromanip.control.pwm.loop import Controller
from neuromanip.studies.sma.bench import Bench, step_errors_deg, summary, within_band


def drift(bench: Bench, controller: Controller) -> dict[str, Any]:
    """``drift_trials`` staircases while the ambient rises linearly from ``drift_from_c``
    to ``drift_to_c``: per trial, overall and after the first trial."""
    cfg = bench.config
    duration_s = cfg.drift_trials * (cfg.rest_s + 9 * cfg.step_s)
    lo, hi = cfg.drift_from_c, cfg.drift_to_c

    def ambient(t: float) -> float:
        return lo + (hi - lo) * min(max(t / duration_s, 0.0), 1.0)

    hand = bench.new_hand(controller.batch, lo)
    trials, _, _ = bench.staircases(controller, hand, cfg.drift_trials, ambient)
    per_trial = [
        summary(t, cfg.band_deg) | {"ambient_c": float(np.mean([s.ambient_c for s in t]))}
        for t in trials
    ]
    later = [s for t in trials[1:] for s in t] or [s for t in trials for s in t]
    return {
        "per_trial": per_trial,
        "overall": summary([s for t in trials for s in t], cfg.band_deg),
        "after_first_trial": summary(later, cfg.band_deg),
    }


def step(bench: Bench, controller: Controller) -> dict[str, Any]:
    """One staircase at ``step_from_c``, then the ambient jumps to ``step_to_c``: the
    staircases (at most ``step_max_trials``) until one is within the band everywhere."""
    cfg = bench.config
    hand = bench.new_hand(controller.batch, cfg.step_from_c)
    before, t, _ = bench.staircases(controller, hand, 1, cfg.step_from_c)
    after, _, _ = bench.staircases(
        controller,
        hand,
        cfg.step_max_trials,
        cfg.step_to_c,
        stop_when_within=True,
        start_time_s=t,
    )
    within = bool(after) and within_band(after[-1], cfg.band_deg)
    curve = [summary(tr, cfg.band_deg)["max_abs_error_deg"] for tr in after]
    first = step_errors_deg(after[0]) if after else np.full(1, np.nan)
    return {
        # the first staircase after the step, before any retuning at the new ambient
        "first_after": {
            "min_error_deg": float(first.min()),
            "max_error_deg": float(first.max()),
            "max_abs_error_deg": float(np.abs(first).max()),
        },
        "before": summary(before[0], cfg.band_deg),
        "max_abs_error_deg_per_trial_after": curve,
        "retune_trials_after_step": len(after) if within else None,
        # every trial is 9 reference moves per joint; the within trial counts too
        "retune_moves_after_step": 9 * len(after) if within else None,
        "last": summary(after[-1], cfg.band_deg) if after else {},
    }
