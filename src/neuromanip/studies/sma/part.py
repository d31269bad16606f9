"""The SMA-hand part of ``neuromanip reproduce``: PWM control by the generalised network
under changing ambient temperature, the baselines, and SVD complexity reduction."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, Row
from neuromanip.runs import to_jsonable
from neuromanip.claims import Claim, StudyPart, number, range_row

SEED_FILE = "002_adf472c7f836cf6d.txt"
# Single-core seconds on this project's 2-core reference machine.
ESTIMATES_S = {"quick": 40.0, "paper": 300.0, "smoke": 15.0}
# The study's configuration per scale (SMAStudyConfig fields; quick is
# SMAStudyConfig.smoke(), every phase in about a minute; paper is full()).
SCALES: dict[str, dict[str, Any]] = {
    # seconds-long run through every code path (tests, smoke checks); not a result
    "smoke": {
        "step_s": 2.0,
        "rest_s": 2.0,
        "train_hands": 1,
        "train_trials": 1,
        "fig11_hands": 2,
        "fig11_ambients_c": (25.0,),
        "retune_max_trials": 1,
        "drift_trials": 1,
        "step_max_trials": 1,
        "baselines": False,
        "svd_thresholds": (0.0, 0.1),
    },
}
PART = StudyPart(
    name="sma",
    title="SMA-wire humanoid hand — PWM control by a generalised network, SVD reduction",
    seed=SEED_FILE,
    claims=(
        Claim(
            "max_abs_error_deg",
            "Fig. 11: worst |measured − desired| over 10 trials (deg)",
            "5 (table: desired 10 → 5…11)",
            5.0,
            "lower",
            fmt="{:.2f}",
        ),
        Claim(
            "max_abs_error_deg",
            "our goal: every trial within ±1° (deg)",
            "— (goal ≤ 1)",
            1.0,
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
    ),
    captions={
        "fig8_9_step_responses": "Figures 8–9: a move at the moving duty, then the holding duty.",
        "fig11": "Figure 11: measured angle range over the trials per desired angle.",
        "ambient_scenario": "Ambient 15 → 35 °C drift: our controller, PID and MLP baselines.",
        "reduction_curve": "SVD reduction: tracking error against compute per control step.",
    },
)


def config_for(scale: str) -> Any:
    """The study configuration of ``scale``."""
    from neuromanip.studies.sma.study import SMAStudyConfig

    if scale == "paper":
        return SMAStudyConfig.full()
    if scale == "quick":
        return SMAStudyConfig.smoke()
    return SMAStudyConfig(**SCALES[scale])


def run_piece(out_dir: str, scale: str) -> dict[str, Any]:
    """Run (or resume) the SMA study at ``scale``; returns its results."""
    from neuromanip.studies.sma.study import run_study

    resume = (Path(out_dir) / "config.json").exists()
    return run_study(config_for(scale), out_dir=out_dir, resume=resume)


def fig11_rows(results: dict[str, Any]) -> list[Row]:
    """Figure 11's table: the paper's min…max per desired angle beside ours (all ambients)."""
    paper = {r["desired_deg"]: r for r in results.get("paper_fig11_table", [])}
    ours: dict[float, list[dict[str, Any]]] = {}
    for r in results.get("fig11_table", []):
        ours.setdefault(r["desired_deg"], []).append(r)
    out = []
    for desired, cells in sorted(ours.items()):
        lo = min(c["min_deg"] for c in cells)
        hi = max(c["max_deg"] for c in cells)
        ambients = ", ".join(f"{c['ambient_c']:.0f}" for c in cells)
        label = f"Fig. 11: desired {desired:.0f}°, measured min…max (ambient {ambients} °C)"
        out.append(range_row(label, paper.get(desired), lo, hi))
    return out


def run(out: Path, scale: str, executor: Any) -> PartReport:
    """The SMA study as one piece; the paper's Figure 11 beside ours."""
    start = time.perf_counter()
    (r,) = executor.map(run_piece, [{"out_dir": str(out / "run"), "scale": scale}])
    trials = number(r, "fig11_trials")
    return PART.report(
        r,
        out / "run" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"{trials or 0:.0f} trials per desired angle at the {scale} scale "
        "(see the run's config)",
        config={"scale": scale, "study": to_jsonable(config_for(scale))},
        extra_rows=fig11_rows(r),
    )
