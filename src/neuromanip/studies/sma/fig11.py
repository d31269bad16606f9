"""Figure 11 phase: per ambient, retune until a staircase is within the band, then
measure the seed's 10 trials and tabulate min..max per desired angle."""

from __future__ import annotations

from typing import Any

import numpy as np

from neuromanip.studies.sma.bench import Bench, step_errors_deg, within_band
from neuromanip.studies.sma.claims import DESIRED_DEG


def fig11(bench: Bench) -> dict[str, Any]:
    """The Fig. 11 table over ``fig11_ambients_c`` (in order, like a warming room), from
    the trained controller, which keeps learning; saves it as checkpoint ``fig11``."""
    cfg = bench.config
    controller = bench.load_controller("train", batch=cfg.train_hands)
    rows, retune = [], {}
    for amb in cfg.fig11_ambients_c:
        hand = bench.new_hand(cfg.train_hands, amb)
        tuned, _, _ = bench.staircases(
            controller, hand, cfg.retune_max_trials, amb, stop_when_within=True
        )
        within = bool(tuned) and within_band(tuned[-1], cfg.band_deg)
        retune[str(amb)] = {
            "trials": len(tuned),
            "within_band": within,
            "moves_per_joint": 9 * len(tuned),
        }
        wide = bench.with_batch(controller, cfg.fig11_hands)
        hands = bench.new_hand(cfg.fig11_hands, amb)
        measured, _, _ = bench.staircases(wide, hands, cfg.fig11_trials, amb)
        # (9, trials, hands, joints)
        err = np.stack([step_errors_deg(t) for t in measured], axis=1)
        angles = err + np.array(DESIRED_DEG, dtype=np.float64)[:, None, None, None]
        for k, desired in enumerate(DESIRED_DEG):
            rows.append(
                {
                    "ambient_c": amb,
                    "desired_deg": desired,
                    "min_deg": float(angles[k].min()),
                    "max_deg": float(angles[k].max()),
                    "max_abs_error_deg": float(np.abs(err[k]).max()),
                    "trials": cfg.fig11_trials,
                    "hands": cfg.fig11_hands,
                    "joints": int(err.shape[3]),
                }
            )
    bench.save_controller("fig11", controller)
    return {"fig11_table": rows, "retune": retune}
