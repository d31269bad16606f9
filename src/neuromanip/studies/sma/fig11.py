"""Figure 11 phase: per ambient, retune until a staircase is within the band, then
measure the seed's 10 trials and tabulate min..max per desired angle."""

from __future__ import annotations

from typing import Any

import numpy as np

from neuromanip.control.pwm.controller import PWMController
from neuromanip.studies.sma.bench import Bench, step_errors_deg, within_band
from neuromanip.studies.sma.claims import DESIRED_DEG


def retune_and_measure(bench: Bench, controller: PWMController, ambient_c: float) -> dict[str, Any]:
    """At ``ambient_c``: retune ``controller`` (staircases until one is within the band, at
    most ``retune_max_trials``), then measure ``fig11_trials`` trials on ``fig11_hands``
    hand(s), the networks learning on. Returns the retuning record (with the signed
    worst errors of every retuning staircase, the first one included), the Fig. 11 rows
    and the measured errors (deg, (9, trials, hands, joints))."""
    cfg = bench.config
    hand = bench.new_hand(controller.batch, ambient_c)
    tuned, _, _ = bench.staircases(
        controller, hand, cfg.retune_max_trials, ambient_c, stop_when_within=True
    )
    within = bool(tuned) and within_band(tuned[-1], cfg.band_deg)
    retune_err = [step_errors_deg(t) for t in tuned]
    retune = {
        "trials": len(tuned),
        "within_band": within,
        "moves_per_joint": 9 * len(tuned),
        "min_error_deg_per_trial": [float(e.min()) for e in retune_err],
        "max_error_deg_per_trial": [float(e.max()) for e in retune_err],
    }
    wide = bench.with_batch(controller, cfg.fig11_hands)
    hands = bench.new_hand(cfg.fig11_hands, ambient_c)
    measured, _, _ = bench.staircases(wide, hands, cfg.fig11_trials, ambient_c)
    err = np.stack([step_errors_deg(t) for t in measured], axis=1)
    angles = err + np.array(DESIRED_DEG, dtype=np.float64)[:, None, None, None]
    rows = [
        {
            "ambient_c": ambient_c,
            "desired_deg": desired,
            "min_deg": float(angles[k].min()),
            "max_deg": float(angles[k].max()),
            "max_abs_error_deg": float(np.abs(err[k]).max()),
            "trials": cfg.fig11_trials,
            "hands": cfg.fig11_hands,
            "joints": int(err.shape[3]),
        }
        for k, desired in enumerate(DESIRED_DEG)
    ]
    return {"retune": retune, "rows": rows, "errors_deg": err}


def fig11(bench: Bench) -> dict[str, Any]:
    """The Fig. 11 table over ``fig11_ambients_c`` (in order, like a warming room), from
    the trained controller, which keeps learning; saves it as checkpoint ``fig11``."""
    cfg = bench.config
    controller = bench.load_controller("train", batch=cfg.train_hands)
    rows, retune = [], {}
    for amb in cfg.fig11_ambients_c:
        out = retune_and_measure(bench, controller, amb)
        retune[str(amb)] = out["retune"]
        rows.extend(out["rows"])
    bench.save_controller("fig11", controller)
    return {"fig11_table": rows, "retune": retune}
