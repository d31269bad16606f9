"""Figures of the pruning study (seed 001, Figures 2–4), written as PNG + SVG.

* Figure 2: density of Eq. 2 distances (strict upper triangle of D), all-to-all and per
  layer, for random (Xavier), trained and pruned networks, pooled over networks.
* Figure 3: per layer, the average-linkage dendrogram of the first network of each kind,
  titled with the number of clusters the τ segmentation keeps; the threshold
  d_τ = τ · (maximum cluster distance) is drawn across only for the "linkage" criterion
  (Eq. 3 distances are not the dendrogram's heights, so no line marks them).
* Figure 4A: the τ sweep — network size, accuracy right after the reduction, retraining
  episodes until validation. Figure 4B: neurons per layer after each reduction step, with
  the paper's pruned 256/512 shape for reference.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.figures import save_figure

_COLOURS = {"random": "tab:gray", "trained": "tab:blue", "pruned": "tab:red"}


def _plt() -> Any:
    import matplotlib.pyplot as plt  # Agg is selected by neuromanip.figures

    return plt


def _density(ax: Any, values: np.ndarray, kind: str, bins: np.ndarray) -> None:
    if values.size == 0:
        return
    ax.hist(
        values,
        bins=bins,
        density=True,
        histtype="step",
        lw=1.4,
        color=_COLOURS[kind],
        label=f"{kind} (mean {values.mean():.2f})",
    )


def distance_densities(analysis: dict[str, Any], stem: Path) -> list[Path]:
    """Figure 2: all-to-all and layer-wise densities of Eq. 2 distances."""
    plt = _plt()
    kinds: dict[str, Any] = analysis["kinds"]
    depth = max((len(k["layers"]) for k in kinds.values()), default=0)
    cols = max(1, (depth + 1) // 2)
    fig = plt.figure(figsize=(4.0 + 2.6 * cols, 5.0), constrained_layout=True)
    grid = fig.add_gridspec(2, cols + 2)
    ax_all = fig.add_subplot(grid[:, :2])
    everything = [k["all"] for k in kinds.values() if k["all"].size]
    top = max((float(v.max()) for v in everything), default=1.0) or 1.0
    bins = np.linspace(0.0, top, 41)
    for kind, data in kinds.items():
        _density(ax_all, data["all"], kind, bins)
    ax_all.set_title("all-to-all")
    ax_all.set_xlabel("neuron distance d (Eq. 2)")
    ax_all.set_ylabel("density")
    if kinds:
        ax_all.legend(fontsize=7)
    for layer in range(depth):
        ax = fig.add_subplot(grid[layer % 2, 2 + layer // 2])
        for kind, data in kinds.items():
            if layer < len(data["layers"]):
                _density(ax, data["layers"][layer], kind, bins)
        ax.set_title(f"layer {layer + 1}", fontsize=9)
        ax.tick_params(labelsize=7)
    fig.suptitle("Eq. 2 distance densities (seed Fig. 2)")
    return save_figure(fig, stem)


def dendrograms(analysis: dict[str, Any], stem: Path) -> list[Path]:
    """Figure 3: per layer average-linkage dendrograms and the τ segmentation's size."""
    from matplotlib.ticker import MaxNLocator
    from scipy.cluster.hierarchy import dendrogram

    from neuromanip.analysis.clustering import segment_tree

    plt = _plt()
    kinds: dict[str, Any] = analysis["kinds"]
    rows = max(1, len(kinds))
    depth = max((len(k["trees"]) for k in kinds.values()), default=1)
    fig, axes = plt.subplots(rows, depth, figsize=(2.3 * depth, 2.0 * rows + 0.6), squeeze=False)
    # Fixed margins: constrained layout costs seconds on this many small axes.
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.04, top=0.86, wspace=0.3, hspace=0.45)
    tau = float(analysis["tau"])
    criterion = analysis.get("criterion", "linkage")
    for r, (kind, data) in enumerate(kinds.items()):
        for layer in range(depth):
            ax = axes[r][layer]
            if layer >= len(data["trees"]) or len(data["trees"][layer]) == 0:
                ax.set_axis_off()
                continue
            tree = data["trees"][layer]
            dendrogram(
                tree,
                ax=ax,
                no_labels=True,
                color_threshold=0.0,
                above_threshold_color=_COLOURS[kind],
            )
            reference = data["max_distances"][layer]  # the reading of the study's config
            clusters = len(segment_tree(tree, tau, criterion=criterion, max_distance=reference))
            if criterion == "linkage":  # d_τ is on the dendrogram's own scale
                ax.axhline(tau * reference, color="k", ls="--", lw=0.8)
            ax.set_title(
                f"{kind}, layer {layer + 1}: {data['widths'][layer]} -> {clusters}", fontsize=7
            )
            ax.yaxis.set_major_locator(MaxNLocator(3))
            ax.tick_params(labelsize=6)
            if layer == 0:
                ax.set_ylabel("cluster distance", fontsize=7)
    line = "dashed: d_tau; " if criterion == "linkage" else ""
    fig.suptitle(
        f"average-linkage cluster trees (heights: UPGMA merge distance); {line}titles: "
        f"neurons -> clusters at tau = {tau:g} on the {criterion} criterion (seed Fig. 3)",
        fontsize=9,
    )
    return save_figure(fig, stem)


def tau_sweep(results: dict[str, Any], stem: Path) -> list[Path]:
    """Figure 4A: size, accuracy after reduction and retraining duration against τ."""
    plt = _plt()
    rows = results["sweep"]
    taus = [r["tau"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.4), constrained_layout=True)
    size = [np.nan if r["total_neurons"] is None else r["total_neurons"] for r in rows]
    acc = [
        np.nan if r["accuracy_after_reduction"] is None else 100 * r["accuracy_after_reduction"]
        for r in rows
    ]
    axes[0].plot(taus, size, "o-")
    axes[0].axhline(results["initial_total_neurons"], color="k", ls=":", lw=1, label="initial")
    axes[0].set_ylabel("hidden neurons after one step")
    axes[0].legend(fontsize=7)
    axes[1].plot(taus, acc, "o-", color="tab:orange")
    axes[1].axhline(
        100 * results["required_successes"] / results["validation_episodes"],
        color="k",
        ls="--",
        lw=1,
    )
    axes[1].set_ylabel("accuracy before retraining [%]")
    axes[1].set_ylim(0, 100)
    _retraining_panel(axes[2], rows, results["retrain_budget_episodes"])
    for ax in axes:
        ax.set_xlabel("cluster threshold tau")
        ax.axvline(results["paper_tau"], color="tab:gray", lw=0.8)
    fig.suptitle(
        f"tau sweep, {results['n_joints']}-joint arm, width {results['width']} "
        "(seed Fig. 4A; grey: the paper's tau = 0.2)"
    )
    return save_figure(fig, stem)


def _retraining_panel(ax: Any, rows: list[dict[str, Any]], budget: int) -> None:
    """Episodes until each network passes validation again, per τ; a retraining that
    spent its whole budget without passing is drawn as a red cross at the budget."""
    means = []
    for row in rows:
        passed = [r["episodes_to_revalidate"] for r in row["networks"] if r["validated"]]
        failed = [r for r in row["networks"] if not r["validated"]]
        ax.plot([row["tau"]] * len(passed), passed, ".", color="tab:green", alpha=0.6)
        if failed:
            ax.plot([row["tau"]] * len(failed), [budget] * len(failed), "x", color="tab:red")
        means.append(np.mean(passed) if passed else np.nan)
    ax.plot([r["tau"] for r in rows], means, "o-", color="tab:green", label="mean of passed")
    ax.axhline(budget, color="tab:red", ls=":", lw=0.8, label="budget (x: not passed)")
    ax.set_ylabel("episodes until validation again")
    ax.legend(fontsize=7)


def reduction_steps(results: dict[str, Any], stem: Path) -> list[Path]:
    """Figure 4B: neurons per layer after each reduction step (and the paper's shape)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 3.6), constrained_layout=True)
    initial = results["initial_neurons_per_layer"]
    axes[0].plot(range(1, len(initial) + 1), initial, "k:", label="initial")
    totals = [results["initial_total_neurons"]]
    for step in results["steps"]:
        shape = step["neurons_per_layer"]
        axes[0].plot(range(1, len(shape) + 1), shape, "o-", label=f"step {step['step']}")
        totals.append(step["total_neurons"])
    paper = results["paper_pruned_shape_512"]
    axes[0].plot(
        range(1, len(paper) + 1),
        paper,
        "s--",
        color="tab:gray",
        label="paper, 256/512 after 3 steps",
    )
    axes[0].set_xlabel("hidden layer")
    axes[0].set_ylabel("neurons (mean over networks)")
    axes[0].legend(fontsize=7)
    axes[1].plot(range(len(totals)), totals, "o-")
    axes[1].set_xlabel("reduction step")
    axes[1].set_ylabel("hidden neurons (mean)")
    fig.suptitle(
        f"pruning at tau = {results['tau']:g}, {results['n_joints']}-joint arm, "
        f"width {results['width']} (seed Fig. 4B)"
    )
    return save_figure(fig, stem)


def draw_all(analysis: dict[str, Any], results: dict[str, Any], folder: Path) -> list[Path]:
    """Figures 2, 3, 4B and (with a sweep) 4A of a finished study into ``folder``."""
    paths = distance_densities(analysis, folder / "fig2_distance_densities")
    paths += dendrograms(analysis, folder / "fig3_cluster_dendrograms")
    paths += reduction_steps(results, folder / "fig4b_reduction_steps")
    if results["sweep"]:
        paths += tau_sweep(results, folder / "fig4a_tau_sweep")
    return paths
