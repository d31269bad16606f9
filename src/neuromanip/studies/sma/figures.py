"""The SMA study's figures (PNG and SVG): Figures 8–9, Figure 11 beside the paper's, the
ambient drift scenario and the SVD reduction curve."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.figures import new_figure, save_figure
from neuromanip.studies.sma.claims import DESIRED_DEG, GOAL_BAND_DEG, PAPER_FIG11


def step_responses_figure(demo: dict[str, Any], path: Path) -> None:
    """Figures 8–9: a move at full and at reduced duty, then the holding duty."""
    fig, _ = new_figure(9.0, 4.0)
    fig.clf()
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for key, label in (
        ("duty_1", "move duty 1 (Fig. 8)"),
        ("duty_0.6", "move duty 0.6 (Fig. 9)"),
    ):
        run = demo[key]
        text = f"{label}: {run['start_deg']:.0f} -> 50 deg, pulse {run['pulse_s'] * 1000:.0f} ms"
        ax1.plot(run["t"], run["angle_deg"], label=text)
        ax2.plot(run["t"], run["duty"], label=label)
    ax1.axhline(50, color="grey", lw=0.8, ls="--")
    ax1.set_ylabel("index knuckle angle (deg)")
    ax1.legend(fontsize=8)
    ax2.set_ylabel("PWM duty")
    ax2.set_xlabel("time from the move's start (s)")
    save_figure(fig, path)


def fig11_figure(table: list[dict[str, Any]], path: Path) -> None:
    """Figure 11: measured - desired, min..max per desired angle, ours per ambient next
    to the paper's."""
    fig, ax = new_figure(7.0, 4.5)
    desired = np.array(DESIRED_DEG)
    p_lo = np.array([lo for _, lo, _ in PAPER_FIG11])
    p_hi = np.array([hi for _, _, hi in PAPER_FIG11])
    ax.fill_between(
        desired,
        p_lo - desired,
        p_hi - desired,
        color="tab:red",
        alpha=0.2,
        label="paper min..max",
    )
    ambients = sorted({r["ambient_c"] for r in table})
    for i, amb in enumerate(ambients):
        rows = [r for r in table if r["ambient_c"] == amb]
        lo = np.array([r["min_deg"] - r["desired_deg"] for r in rows])
        hi = np.array([r["max_deg"] - r["desired_deg"] for r in rows])
        x = desired + (i - (len(ambients) - 1) / 2) * 1.2
        ax.vlines(x, lo, hi, lw=3, color=f"C{i}", label=f"ours, {amb:g} C")
    ax.axhline(GOAL_BAND_DEG, color="k", lw=0.6, ls=":")
    ax.axhline(-GOAL_BAND_DEG, color="k", lw=0.6, ls=":")
    ax.set_xlabel("desired angle (deg)")
    ax.set_ylabel("measured - desired (deg), min..max of 10 trials")
    ax.legend(fontsize=8)
    save_figure(fig, path)


def ambient_figure(comparison: dict[str, Any], path: Path) -> None:
    """The 15 -> 35 C scenario: worst error per staircase, per controller."""
    fig, ax = new_figure(7.0, 4.0)
    for name, block in comparison.items():
        rows = block["drift"]["per_trial"]
        ax.plot(
            [r["ambient_c"] for r in rows],
            [r["max_abs_error_deg"] for r in rows],
            "o-",
            label=name,
        )
    ax.axhline(GOAL_BAND_DEG, color="k", lw=0.6, ls=":")
    ax.set_yscale("log")
    ax.set_xlabel("ambient during the staircase (C)")
    ax.set_ylabel("max |error| of the staircase (deg)")
    ax.set_title("ambient drifting 15 -> 35 C")
    ax.legend(fontsize=8)
    save_figure(fig, path)


def reduction_figure(levels: list[dict[str, Any]], path: Path) -> None:
    """Compression against accuracy: tracking error per SVD level's complexity."""
    fig, ax = new_figure(6.0, 4.0)
    ax.plot(
        [lv["complexity"] for lv in levels],
        [lv["tracking"]["max_abs_error_deg"] for lv in levels],
        "o-",
        label="max |error|",
    )
    ax.plot(
        [lv["complexity"] for lv in levels],
        [lv["tracking"]["rms_error_deg"] for lv in levels],
        "s--",
        label="rms error",
    )
    for lv in levels:
        ax.annotate(
            f"{lv['threshold']:g}",
            (lv["complexity"], lv["tracking"]["max_abs_error_deg"]),
            fontsize=7,
        )
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("P_c: products per evaluation of the timing network (Eq. 11-13)")
    ax.set_ylabel("tracking error, Fig. 11 staircase at 20 C (deg)")
    ax.legend(fontsize=8)
    save_figure(fig, path)


def ablations_figure(block: dict[str, Any], path: Path) -> None:
    """What each part contributes: worst |error| of Fig. 11 at 20 C and of the drift, per
    configuration (log scale; the goal's 1 deg and the paper's 5 deg marked)."""
    names = [n for n, row in block.items() if isinstance(row, dict)]
    fig, ax = new_figure(7.5, 4.0)
    x = np.arange(len(names))
    for k, (key, label) in enumerate(
        (
            ("fig11_max_abs_error_deg", "Fig. 11 at 20 C"),
            ("drift_max_abs_error_deg", "drift 15 -> 35 C"),
        )
    ):
        values = [max(block[n][key], 1e-3) for n in names]
        ax.bar(x + (k - 0.5) * 0.38, values, width=0.38, label=label, color=f"C{k}")
    ax.axhline(GOAL_BAND_DEG, color="k", lw=0.6, ls=":", label="goal 1 deg")
    ax.axhline(5.0, color="tab:red", lw=0.6, ls="--", label="paper's worst 5 deg")
    ax.set_yscale("log")
    ax.set_xticks(x, [n.replace("_", " ") for n in names], fontsize=8)
    ax.set_ylabel("worst |error| (deg)")
    ax.legend(fontsize=8)
    save_figure(fig, path)


def draw_figures(
    folder: Path,
    fig11: dict[str, Any],
    comparison: dict[str, Any],
    svd: dict[str, Any],
    demo: dict[str, Any],
    ablated: dict[str, Any] | None = None,
) -> None:
    """Every figure of the study into ``folder`` (the ablations' when that phase ran)."""
    step_responses_figure(demo, folder / "fig8_9_step_responses")
    fig11_figure(fig11["fig11_table"], folder / "fig11")
    ambient_figure(comparison, folder / "ambient_scenario")
    reduction_figure(svd["svd_levels"], folder / "reduction_curve")
    if ablated:
        ablations_figure(ablated, folder / "ablations")
