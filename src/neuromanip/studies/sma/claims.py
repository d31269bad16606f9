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


def paper_band_deg() -> tuple[float, float]:
    """Fig. 11's band of measured − desired (deg): (−5 at desired 10, +3 at desired 20)."""
    return (
        float(min(lo - d for d, lo, _ in PAPER_FIG11)),
        float(max(hi - d for d, _, hi in PAPER_FIG11)),
    )


#: The paper's values the study writes into results.json beside ours.
PAPER: dict[str, Any] = {
    "paper_fig11_table": [
        {"desired_deg": d, "min_deg": lo, "max_deg": hi} for d, lo, hi in PAPER_FIG11
    ],
    "paper_fig11_trials": PAPER_TRIALS,
    "paper_max_abs_error_deg": paper_max_abs_error_deg(),
    "paper_min_error_deg": paper_band_deg()[0],
    "paper_max_error_deg": paper_band_deg()[1],
}

_WORST = paper_worst_row()
_CORE_CLAIMS: tuple[Claim, ...] = (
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
        "min_error_deg_every_staircase",
        "every staircase at every ambient (retuning from its first, Fig. 11, the first after "
        "the 10 °C step): lowest measured − desired (deg)",
        f"{paper_band_deg()[0]:g} (Fig. 11's band)",
        paper_band_deg()[0],
        "at_least",
        fmt="{:.2f}",
    ),
    Claim(
        "max_error_deg_every_staircase",
        "the same: highest measured − desired (deg)",
        f"+{paper_band_deg()[1]:g} (Fig. 11's band)",
        paper_band_deg()[1],
        "at_most",
        fmt="{:.2f}",
    ),
    Claim(
        "worst_error_deg_after_ambient_step",
        "first staircase after a 10 °C ambient step (20 → 30 °C): worst |error| (deg)",
        "not stated",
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

ABLATION_CLAIMS: tuple[Claim, ...] = (
    Claim(
        "prior_off_staircases_to_1deg",
        "ablation, physical prior off (timing consequents at zero): staircases at 20 °C "
        "until one is within ±1° ('not measured': none of those run)",
        "not stated",
        fmt="{:.0f}",
    ),
    Claim(
        "prior_off_staircases_run",
        "ablation, physical prior off: staircases run at 20 °C (prior_off_max_trials)",
        "not stated",
        fmt="{:.0f}",
    ),
    Claim(
        "prior_off_best_staircase_max_abs_error_deg",
        "ablation, physical prior off: worst |error| of its best staircase (deg)",
        "not stated",
        fmt="{:.2f}",
    ),
    *(
        Claim(
            f"ablation_{name}_max_abs_error_deg_20c",
            f"ablation, {label}: Fig. 11 at 20 °C, worst |error| (deg)",
            "not stated",
            fmt="{:.2f}",
        )
        for name, label in (
            ("full", "the full controller"),
            ("prior_off", "physical prior off"),
            ("observer_off", "thermal observer off"),
            ("edges_off", "edge network frozen"),
            ("multilayer", "the seed's multi-layer timing network (Figs. 7, 10)"),
            ("timed_scheme", "the timed scheme (the first design)"),
        )
    ),
    *(
        Claim(
            f"ablation_{name}_drift_max_abs_error_deg",
            f"ablation, {label}: 15 → 35 °C drift, worst |error| (deg)",
            "not stated",
            fmt="{:.2f}",
        )
        for name, label in (
            ("full", "the full controller"),
            ("observer_off", "thermal observer off"),
            ("edges_off", "edge network frozen"),
            ("multilayer", "multi-layer timing network"),
            ("timed_scheme", "the timed scheme"),
        )
    ),
    *(
        Claim(
            f"{key}_max_abs_error_deg_20c",
            f"one setting (NOISY_SENSOR, derived onset lag), {label}: Fig. 11 at 20 °C, "
            "worst |error| (deg)",
            "not stated",
            fmt="{:.2f}",
        )
        for key, label in (
            ("sensor_exact", "exact angles"),
            ("sensor_noisy", "noisy angles"),
            ("sensor_noisy_delayed", "noisy angles 40 ms late"),
        )
    ),
)

CLAIMS: tuple[Claim, ...] = (*_CORE_CLAIMS, *ABLATION_CLAIMS)

CAPTIONS: dict[str, str] = {
    "fig8_9_step_responses": "Figures 8–9: a move at the moving duty, then the holding duty.",
    "fig11": "Figure 11: measured angle range over the trials per desired angle.",
    "ambient_scenario": "Ambient 15 → 35 °C drift: our controller, PID and MLP baselines.",
    "reduction_curve": "SVD reduction: tracking error against compute per control step.",
    "ablations": "Ablations: worst error of Fig. 11 at 20 °C and of the 15 → 35 °C drift.",
}
