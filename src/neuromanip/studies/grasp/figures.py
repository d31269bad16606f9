"""The grasp study's figures (PNG + SVG): Figures 3, 4 and 7 of the seed, the curling
traces, the shear rows and the learners' curves. Each is drawn when the stage that makes
its data ends."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.figures import new_figure, save_figure
from neuromanip.nets.rpn import N_GRASP_ACTIONS
from neuromanip.nets.slip_mlp import PAPER_LEARNING_RATES, TARGET_SSE
from neuromanip.sim.grasp.shear import row_loads_n
from neuromanip.sim.grasp.tactile import SAMPLE_PERIOD_S, TactileConfig, finger_readings
from neuromanip.studies.grasp.claims import OPTIMAL_RATE, PAPER
from neuromanip.studies.grasp.data import (
    DT_SCALE,
    FORCE_SCALE,
    N_TRAIN,
    OBJECTS,
    GraspData,
    stream_rng,
)
from neuromanip.studies.grasp.grasping import FIG7_CLASS
from neuromanip.studies.grasp.replay import Curves


def curls(folder: Path, data: GraspData, tactile: TactileConfig, seed: int) -> None:
    """One curling experiment per training object: potentiometer and finger2 force."""
    fig, axes = new_figure(10.0, 3.6)
    fig.clf()
    axes = fig.subplots(1, 2)
    t = np.arange(data.curls.travel.shape[1]) * SAMPLE_PERIOD_S
    rng = stream_rng(seed, 70)
    for o in range(N_TRAIN):
        i = int(np.flatnonzero(data.curls.object_index == o)[0])
        s = data.curls.sensed(i, tactile, rng)
        axes[0].plot(t, s.pots[:, 1], lw=1, label=OBJECTS[o].name)
        axes[1].plot(t, finger_readings(s.counts)[:, 1], lw=1)
    axes[0].set_xlabel("time (s)")
    axes[0].set_ylabel("potentiometer p(t) (8-bit)")
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("finger2 force reading (7-bit)")
    axes[0].legend(fontsize=6)
    fig.suptitle("Curling experiments: 3 s curl, 2 s hold, 3 s straighten")
    save_figure(fig, folder / "curls")


def fig3_hardness(folder: Path, h: dict[str, np.ndarray]) -> None:
    """Figure 3: the curl features, the trained neurons and the new object's neuron."""
    fig, ax = new_figure(6.0, 4.5)
    scale = np.array([DT_SCALE, FORCE_SCALE])
    ax.scatter(*(h["x_train"] * scale).T, marker="+", s=60, color="C0", label="training inputs")
    ax.scatter(
        *(h["weights"] * scale).T,
        marker="o",
        s=80,
        facecolors="none",
        edgecolors="C3",
        label="trained neurons",
    )
    ax.scatter(
        *(h["x_test"] * scale).T, marker="*", s=70, color="C2", label="test inputs (not trained)"
    )
    ax.scatter(*(h["x_new"] * scale).T, marker="x", s=40, color="C4", label="new object")
    new_w = h["retrained"][-1] * scale
    ax.scatter(
        [new_w[0]],
        [new_w[1]],
        marker="o",
        s=120,
        facecolors="none",
        edgecolors="C4",
        label="added neuron (retrained)",
    )
    ax.set_xlabel("Δt (units of 1/7 s)")
    ax.set_ylabel("maximum force reading (7-bit)")
    ax.set_title("Figure 3: competitive hardness network")
    ax.legend(fontsize=7, loc="lower right")
    save_figure(fig, folder / "fig3_hardness")


def fig4_slip_training(
    folder: Path,
    histories: dict[tuple[int, float], list[list[float]]],
    hidden_sweep: tuple[int, ...],
) -> None:
    """Figure 4: the slip network's SSE per epoch for each learning rate and width."""
    best_hidden = PAPER["slip_best_hidden"]
    fig, axes = new_figure(11.0, 3.6)
    fig.clf()
    axes = fig.subplots(1, 3, sharey=True)
    for ax, eta in zip(axes, PAPER_LEARNING_RATES, strict=True):
        for hi, hidden in enumerate(hidden_sweep):
            for s, hist in enumerate(histories.get((hidden, eta), [])):
                ax.plot(
                    np.maximum(hist, 1e-6),
                    color=f"C{hi}",
                    lw=1.6 if hidden == best_hidden else 0.8,
                    alpha=0.9 if hidden == best_hidden else 0.5,
                    label=f"hidden {hidden}" if s == 0 else None,
                )
        ax.axhline(TARGET_SSE, color="k", ls="--", lw=0.8)
        ax.set_yscale("log")
        ax.set_title(f"η = {eta:g}")
        ax.set_xlabel("epoch")
    axes[0].set_ylabel("sum-squared error")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Figure 4: slip network training (target SSE {TARGET_SSE:g})")
    save_figure(fig, folder / "fig4_slip_training")


def fig7_rpn_weights(
    folder: Path, weights: dict[tuple[float, float], np.ndarray], optimal: np.ndarray
) -> None:
    """Figure 7: class 3's synaptic weights per (β, η) setting, its optimal action
    (``optimal`` per class) thick; nothing when class 3 has no data."""
    if not weights:
        return
    optimal_action = int(optimal[FIG7_CLASS])
    fig, _ = new_figure(11.0, 3.6)
    fig.clf()
    axes = fig.subplots(1, 3, sharey=True)
    for ax, ((b, e), history) in zip(axes, weights.items(), strict=False):
        for a in range(N_GRASP_ACTIONS):
            ax.plot(history[:, a], lw=2.2 if a == optimal_action else 1.0, label=f"a{a + 1}")
        ax.set_title(f"β = {b:g}, η = {e:g}")
        ax.set_xlabel("iteration")
    axes[0].set_ylabel(f"synaptic weight (class {FIG7_CLASS + 1})")
    axes[0].legend(fontsize=6, ncol=2)
    fig.suptitle(f"Figure 7: classified RPN weights (thick: optimal action a{optimal_action + 1})")
    save_figure(fig, folder / "fig7_rpn_weights")


def learners(folder: Path, curves: dict[str, Curves], rpn_iterations: int) -> None:
    """P(the paper's optimum), P(the strict optimum) and P(a non-slipping action) over
    iterations for every learner."""
    goals = (
        ("paper", "the paper's optimum (best expected r)"),
        ("optimal", "the strict optimum (least force)"),
        ("no_slip", "a non-slipping action"),
    )
    fig, axes = new_figure(13.0, 3.8)
    fig.clf()
    axes = fig.subplots(1, len(goals), sharey=True)
    for name, res in curves.items():
        for ax, (goal, _) in zip(axes, goals, strict=True):
            ax.plot(res[goal].mean(axis=(0, 1)), label=name, lw=1)
    for ax, (_, what) in zip(axes, goals, strict=True):
        ax.axhline(OPTIMAL_RATE, color="k", ls="--", lw=0.8)
        ax.axvline(rpn_iterations, color="k", ls=":", lw=0.8)
        ax.set_xlabel("iterations per class")
        ax.set_title(f"P(choose {what})", fontsize=9)
    axes[0].legend(fontsize=6)
    save_figure(fig, folder / "learners")


def shear_rows(folder: Path, results: dict[str, Any], tactile: TactileConfig) -> None:
    """The shear rows (section 2.2): each row's share of a finger's load against the
    object's fall, and the training trials per input pattern of the rows' network."""
    fig, _ = new_figure(11.0, 3.8)
    fig.clf()
    axes = fig.subplots(1, 2)
    fall_m = np.linspace(0.0, 0.012, 241)
    share = row_loads_n(np.ones((len(fall_m), 1)), fall_m, tactile)[:, 0]
    last = share.shape[1] - 1
    for row in range(share.shape[1]):
        where = " (top)" if row == 0 else " (bottom)" if row == last else ""
        axes[0].plot(fall_m * 1000, share[:, row], label=f"row {row + 1}{where}")
    axes[0].set_xlabel("object's fall since release (mm)")
    axes[0].set_ylabel("row's share of the finger's load")
    axes[0].set_title(
        f"{tactile.shear_rows} rows, {tactile.shear_row_pitch_m * 1000:g} mm apart, "
        f"{tactile.skin_thickness_m * 1000:g} mm skin",
        fontsize=9,
    )
    axes[0].legend(fontsize=7)
    table = results["slip_shear_patterns"]
    names = list(table)
    holds = np.array([table[n][0] for n in names])
    slips = np.array([table[n][1] for n in names])
    x = np.arange(len(names))
    axes[1].bar(x - 0.2, np.maximum(holds, 0.1), width=0.4, color="C0", label="no slip")
    axes[1].bar(x + 0.2, np.maximum(slips, 0.1), width=0.4, color="C3", label="slip")
    axes[1].set_xticks(x, names, rotation=60, fontsize=7)
    axes[1].set_yscale("log")
    axes[1].set_ylim(bottom=0.5)
    axes[1].set_xlabel("rows' 2-level readings (release | 0.28 s later)")
    axes[1].set_ylabel("training trials")
    axes[1].set_title(
        f"ambiguous trials: {results['slip_ambiguous_trial_fraction']:.3f} with rows, "
        f"{results['slip_ambiguous_trial_fraction_single_row']:.3f} one reading per finger",
        fontsize=9,
    )
    axes[1].legend(fontsize=7)
    save_figure(fig, folder / "shear_rows")
