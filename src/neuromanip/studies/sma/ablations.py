"""Ablations phase: what each part of the controller contributes, measured on one protocol.

Each configuration (``ABLATIONS``: the full controller first) is trained from its start at
20 C (``train_trials`` staircases; the prior-off one until a staircase is within the band,
at most ``prior_off_max_trials``), then Fig. 11 at 20 C (``fig11.retune_and_measure``) and
the 15 -> 35 C drift (``drift.drift``), the networks learning throughout. The full
controller runs the same protocol, so every row compares like with like.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from neuromanip.studies.sma.bench import Bench, summary
from neuromanip.studies.sma.drift import drift
from neuromanip.studies.sma.fig11 import retune_and_measure

#: name -> what it changes in PWMConfig (``multilayer``'s hidden size: the study config)
ABLATIONS: dict[str, dict[str, Any]] = {
    "full": {},
    "prior_off": {"physical_prior": False},
    "observer_off": {"observer": False},
    "edges_off": {"learn_edges": False},
    "multilayer": {"timing_hidden": None},
    "timed_scheme": {"move_scheme": "timed"},
}
ABLATION_AMBIENT_C = 20.0


def ablation(bench: Bench, name: str) -> dict[str, Any]:
    """One configuration of ``ABLATIONS`` through training, Fig. 11 at 20 C and the drift."""
    cfg = bench.config
    overrides = dict(ABLATIONS[name])
    if "timing_hidden" in overrides:
        overrides["timing_hidden"] = cfg.ablation_timing_hidden
    bench = dataclasses.replace(bench, pwm=dataclasses.replace(bench.pwm, **overrides))
    controller = bench.new_pwm(cfg.train_hands)
    hand = bench.new_hand(cfg.train_hands, ABLATION_AMBIENT_C)
    prior_off = name == "prior_off"
    trials, _, _ = bench.staircases(
        controller,
        hand,
        cfg.prior_off_max_trials if prior_off else cfg.train_trials,
        ABLATION_AMBIENT_C,
        stop_when_within=prior_off,
    )
    curve = [summary(t, cfg.band_deg)["max_abs_error_deg"] for t in trials]
    # the first staircase with every step of every joint within the band (1-based)
    first = next((i + 1 for i, worst in enumerate(curve) if worst <= cfg.band_deg), None)
    measured = retune_and_measure(bench, controller, ABLATION_AMBIENT_C)
    err = measured["errors_deg"]
    drifted = drift(bench, controller)
    return {
        "changes": overrides,
        "train_max_abs_error_deg_per_trial": curve,
        "staircases_to_band": first,
        "staircases_run": len(trials),
        "fig11_max_abs_error_deg": float(np.abs(err).max()),
        "fig11_min_error_deg": float(err.min()),
        "fig11_max_error_deg": float(err.max()),
        "drift_max_abs_error_deg": drifted["overall"]["max_abs_error_deg"],
        "drift_max_abs_error_deg_after_first_trial": drifted["after_first_trial"][
            "max_abs_error_deg"
        ],
        "drift_within_1deg_fraction": drifted["overall"]["within_band_fraction"],
    }


def ablations(bench: Bench) -> dict[str, Any]:
    """Every configuration of ``ABLATIONS``, by name."""
    return {name: ablation(bench, name) for name in ABLATIONS}


def flat_ablation_keys(block: dict[str, Any]) -> dict[str, Any]:
    """results.json's flat keys of the ablations phase (``ablation_<name>_<number>``)."""
    out: dict[str, Any] = {}
    for name, row in block.items():
        if not isinstance(row, dict):
            continue
        out[f"ablation_{name}_max_abs_error_deg_20c"] = row["fig11_max_abs_error_deg"]
        out[f"ablation_{name}_drift_max_abs_error_deg"] = row["drift_max_abs_error_deg"]
        out[f"ablation_{name}_drift_max_abs_error_deg_after_first_trial"] = row[
            "drift_max_abs_error_deg_after_first_trial"
        ]
    prior = block.get("prior_off")
    if isinstance(prior, dict):
        out["prior_off_staircases_to_1deg"] = prior["staircases_to_band"]  # None: never
        out["prior_off_staircases_run"] = prior["staircases_run"]
        out["prior_off_best_staircase_max_abs_error_deg"] = min(
            prior["train_max_abs_error_deg_per_trial"], default=None
        )
    full = block.get("full")
    if isinstance(full, dict):
        out["full_staircases_to_1deg"] = full["staircases_to_band"]
    return out
