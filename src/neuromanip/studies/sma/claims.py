"""The seed's numbers for the SMA study (seed 002), once, as data: Figure 11's table, its
protocol, the claims of the report and the figure captions. Imports nothing heavy."""

from __future__ import annotations

from typing import Any

from neuromanip.claims import Claim

SEED_FILE = "002_adf472c7f836cf6d.txt"

DESIRED_DEG: tuple[int, ...] = tuple(range(10, 100, 10))  # seed, Fig. 11
#: Fig. 11 of the seed: (desired, minimum, maximum) measured angle over 10 trials (deg).
PAPER_FIG11: tuple[tuple[int, int, int], ...] = (
    (10, 5, 11),
    (20, 18, 23),
    (30, 27, 30),
    (40, 38, 41),
    (50, 47, 52),
    (60, 57, 63),
    (70, 69, 73),
    (80, 76, 81),
    (90, 89, 92),
)
PAPER_TRIALS = 10  # seed: "The measurement is carried out in 10 times"
#: Our goal (not the seed's): every measured angle within +-1 deg of the desired one.
GOAL_BAND_DEG = 1.0


def paper_worst_row() -> tuple[int, int, int]:
    """The row of Fig. 11 with the largest |measured - desired| (the 5 deg band)."""
    return max(PAPER_FIG11, key=lambda r: max(r[0] - r[1], r[2] - r[0]))


def paper_max_abs_error_deg() -> float:
    """The worst |measured - desired| of Fig. 11 (deg): 5, at desired 10 -> 5..11."""
    desired, lo, hi = paper_worst_row()
    return float(max(desired - lo, hi - desired))


#: The paper's values the study writes into results.json beside ours.
PAPER: dict[str, Any] = {
    "paper_fig11_table": [
        {"desired_deg": d, "min_deg": lo, "max_deg": hi} for d, lo, hi in PAPER_FIG11
    ],
    "paper_fig11_trials": PAPER_TRIALS,
    "paper_max_abs_error_deg": paper_max_abs_error_deg(),
}

_WORST = paper_worst_row()
CLAIMS: tuple[Claim, ...] = (
    Claim(
        "max_abs_error_deg",
        f"Fig. 11: worst |measured − desired| over {PAPER_TRIALS} trials (deg)",
        f"{paper_max_abs_error_deg():g} (table: desired {_WORST[0]} → {_WORST[1]}…{_WORST[2]})",
        paper_max_abs_error_deg(),
        "lower",
        fmt="{:.2f}",
    ),
    Claim(
        "max_abs_error_deg",
        f"our goal: every trial within ±{GOAL_BAND_DEG:g}° (deg)",
        f"— (goal ≤ {GOAL_BAND_DEG:g})",
        GOAL_BAND_DEG,
        "at_most",
        fmt="{:.2f}",
    ),
    Claim(
        "drift_max_abs_error_deg_after_first_trial",
        "ambient drifting 15 → 35 °C: worst error after the first staircase (deg)",
        "not stated",
        fmt="{:.2f}",
    ),
    Claim(
        "retune_moves_after_step",
        "moves to re-adapt after a 10 °C ambient step",
        "not stated",
        fmt="{:.0f}",
    ),
)

CAPTIONS: dict[str, str] = {
    "fig8_9_step_responses": "Figures 8–9: a move at the moving duty, then the holding duty.",
    "fig11": "Figure 11: measured angle range over the trials per desired angle.",
    "ambient_scenario": "Ambient 15 → 35 °C drift: our controller, PID and MLP baselines.",
    "reduction_curve": "SVD reduction: tracking error against compute per control step.",
}
