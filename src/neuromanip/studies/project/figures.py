"""Figures of the projection study (seed 001, Figures 6-7, and the reuse experiment).

* ``fig6a_benchmark``: Ē, S, C of the a-a mappings (the paper's 3-3 baseline) for linear
  (λ = 50 and the benchmark λs) and greedy mapping, from trained and from random
  sources, with the reflexive mapping; bars are means, whiskers ± 1 sd.
* ``fig6b_mappings``: the 3 × 3 tables of Ē, S and C for every mapping a-b (source a,
  target b), trained and random sources.
* ``fig6c_layer_error``: the 6 × 6 table of Ē of layer-to-layer projections for 3-3.
* ``fig6d_transforms``: naive vs balanced input transform, Ē and C per cross-arm cell.
* ``fig7_layer_projections``: the mean Eq. 9 layer-wise projection P of every cell.
* ``reuse_episodes`` / ``reuse_cka``: episodes to validate per reuse condition (95 % t
  interval), and CKA against P over the layer pairs of the reuse mapping.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.figures import save_figure
from neuromanip.studies.project.config import REUSE_CONDITIONS as CONDITIONS

_METRICS = (("normalized_error", "Ē"), ("saturation", "S"), ("coverage", "C"))


def _plt() -> Any:
    import matplotlib.pyplot as plt  # Agg is selected by neuromanip.figures

    return plt


def _stat(cell: dict[str, Any] | None, field: str) -> tuple[float, float]:
    stats = (cell or {}).get(field) or {}
    mean, sd = stats.get("mean"), stats.get("sd")
    return (np.nan if mean is None else mean, 0.0 if sd is None else sd)


def benchmark(results: dict[str, Any], stem: Path) -> list[Path]:
    """Figure 6A: greedy vs linear vs random on the a-a mappings."""
    plt = _plt()
    joints = results["joints"]
    pairs = [f"{a}-{a}" for a in joints if f"{a}-{a}" in results["cells"]]
    lams = sorted(
        {
            k.split("_")[1]
            for c in results["cells"].values()
            for k in c
            if k.startswith("linear_lam")
        }
    )
    variants = [("linear", "trained", "linear λ=50")]
    variants += [(f"linear_{lam}", "trained", f"linear λ={lam[3:]}") for lam in lams]
    variants += [("greedy", "trained", "greedy"), ("linear", "random", "linear, random src")]
    variants += [("greedy", "random", "greedy, random src")]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), layout="constrained")
    width = 0.8 / (len(variants) + 1)
    x = np.arange(len(pairs))
    for ax, (metric, label) in zip(axes, _METRICS, strict=True):
        for v, (variant, kind, name) in enumerate(variants):
            table = results["cells"] if kind == "trained" else results["random_cells"]
            vals = [_stat(table.get(p), f"{variant}_{metric}") for p in pairs]
            ax.bar(
                x + v * width,
                [m for m, _ in vals],
                width,
                yerr=[s for _, s in vals],
                label=name,
                capsize=2,
            )
        if results.get("reflexive"):
            m, _ = _stat(results["reflexive"], f"linear_{metric}")
            ax.axhline(m, color="k", ls=":", lw=1, label="reflexive (linear)")
        ax.set_xticks(x + 0.4 - width / 2, pairs)
        ax.set_title(label)
        ax.set_ylim(0, 1.05)
    axes[0].legend(fontsize=7)
    fig.suptitle("Figure 6A: mapping methods on networks of the same arm (mean ± sd)")
    return save_figure(fig, stem)


def _table(ax: Any, matrix: np.ndarray, labels: list[str], title: str) -> None:
    image = ax.imshow(matrix, vmin=0.0, vmax=1.0, cmap="viridis")
    for (r, c), v in np.ndenumerate(matrix):
        if np.isfinite(v):
            ax.text(c, r, f"{v:.2f}", ha="center", va="center", fontsize=7, color="w")
    ax.set_xticks(range(len(labels)), labels)
    ax.set_yticks(range(len(labels)), labels)
    ax.set_xlabel("target joints")
    ax.set_ylabel("source joints")
    ax.set_title(title, fontsize=9)
    ax.figure.colorbar(image, ax=ax, fraction=0.046)


def mapping_tables(results: dict[str, Any], stem: Path) -> list[Path]:
    """Figure 6B: the 3 × 3 tables of mapping metrics (trained and random sources)."""
    plt = _plt()
    joints = results["joints"]
    labels = [str(j) for j in joints]
    fig, axes = plt.subplots(2, 3, figsize=(12, 7), layout="constrained")
    for row, (table, kind) in enumerate(
        ((results["cells"], "trained"), (results["random_cells"], "random source"))
    ):
        for col, (metric, label) in enumerate(_METRICS):
            M = np.array(
                [
                    [_stat(table.get(f"{a}-{b}"), f"linear_{metric}")[0] for b in joints]
                    for a in joints
                ]
            )
            _table(axes[row, col], M, labels, f"{label}, {kind}")
    fig.suptitle(f"Figure 6B: linear mapping (λ = {results['lam']:g}, {results['transform']})")
    return save_figure(fig, stem)


def layer_error(results: dict[str, Any], stem: Path) -> list[Path]:
    """Figure 6C: Ē of layer-to-layer projections, 3-3 (or the first a-a cell)."""
    plt = _plt()
    cell_key = "3-3" if "3-3" in results["cells"] else next(iter(results["cells"]), None)
    cell = results["cells"].get(cell_key) if cell_key else None
    fig, ax = plt.subplots(figsize=(5, 4.2), layout="constrained")
    if cell and cell.get("layer_error") is not None:
        M = np.array(cell["layer_error"], dtype=np.float64)
        labels = [str(k + 1) for k in range(M.shape[0])]
        _table(ax, M, labels, f"Ē of layer-to-layer linear maps, {cell_key}")
        ax.set_xlabel("target layer")
        ax.set_ylabel("source layer")
    fig.suptitle("Figure 6C")
    return save_figure(fig, stem)


def transforms(results: dict[str, Any], stem: Path) -> list[Path]:
    """Figure 6D: naive vs balanced input transform per cross-arm mapping."""
    plt = _plt()
    pairs = [k for k in results["cells"] if k.split("-")[0] != k.split("-")[1]]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
    x = np.arange(len(pairs))
    main = results["transform"]
    other = "naive" if main == "balanced" else "balanced"
    for ax, (metric, label) in zip(axes, (_METRICS[0], _METRICS[2]), strict=True):
        for v, (field, name) in enumerate(
            ((f"linear_{metric}", main), (f"linear_{other}_{metric}", other))
        ):
            vals = [_stat(results["cells"][p], field) for p in pairs]
            ax.bar(x + 0.4 * v, [m for m, _ in vals], 0.4, yerr=[s for _, s in vals], label=name)
        ax.set_xticks(x + 0.2, pairs)
        ax.set_title(label)
        ax.set_ylim(0, 1.05)
    axes[0].legend()
    fig.suptitle("Figure 6D: input transform (mapping source-target)")
    return save_figure(fig, stem)


def layer_projections(results: dict[str, Any], stem: Path) -> list[Path]:
    """Figure 7: mean Eq. 9 layer-wise projections of every cell."""
    plt = _plt()
    joints = results["joints"]
    n = len(joints)
    fig, axes = plt.subplots(n, n, figsize=(3.2 * n, 3.0 * n), squeeze=False, layout="constrained")
    for r, a in enumerate(joints):
        for c, b in enumerate(joints):
            ax = axes[r, c]
            cell = results["cells"].get(f"{a}-{b}")
            if not cell or cell.get("layer_projection") is None:
                ax.axis("off")
                continue
            M = np.array(cell["layer_projection"], dtype=np.float64)
            ax.imshow(M, vmin=0.0, vmax=max(0.5, float(np.nanmax(M))), cmap="magma")
            ax.set_title(f"{a}-{b}", fontsize=9)
            ax.set_xticks(range(M.shape[1]), [str(k + 1) for k in range(M.shape[1])])
            ax.set_yticks(range(M.shape[0]), [str(k + 1) for k in range(M.shape[0])])
            ax.set_xlabel("target layer", fontsize=7)
            ax.set_ylabel("source layer", fontsize=7)
    fig.suptitle("Figure 7: mean layer-wise projection P (Eq. 9)")
    return save_figure(fig, stem)


def reuse(results: dict[str, Any], folder: Path) -> list[Path]:
    """Episodes to validate per reuse condition, and CKA vs P over layer pairs."""
    plt = _plt()
    data = results.get("reuse") or {}
    paths: list[Path] = []
    if f"{CONDITIONS[0]}_episodes_mean" in data:
        fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
        for k, c in enumerate(CONDITIONS):
            vals = [v if v is not None else data["budget_episodes"] for v in data[f"{c}_episodes"]]
            ax.scatter(np.full(len(vals), k), vals, color="tab:gray", s=12)
            lo, hi = data[f"{c}_episodes_ci95_low"], data[f"{c}_episodes_ci95_high"]
            mean = data[f"{c}_episodes_mean"]
            if lo is not None:
                ax.errorbar(k + 0.15, mean, yerr=[[mean - lo], [hi - mean]], fmt="o", capsize=4)
        names = {
            "scratch": "scratch",
            "best": f"best (layer {data['best_layer']})",
            "worst": f"worst (layer {data['worst_layer']})",
            "all": "all hidden",
        }
        ax.set_xticks(range(len(CONDITIONS)), [names[c] for c in CONDITIONS])
        ax.set_ylabel("training episodes to pass validation")
        ax.set_title(
            f"{data['target_joints']}-joint networks with layers of a "
            f"{data['source_joints']}-joint network (mean, 95 % t CI)",
            fontsize=9,
        )
        paths += save_figure(fig, folder / "reuse_episodes")
    if "curve_curve_episodes" in data:
        paths += _reuse_curves(data, folder / "reuse_curves")
    cell = results["cells"].get(f"{data.get('source_joints')}-{data.get('target_joints')}")
    if cell and cell.get("layer_cka") is not None:
        fig, ax = plt.subplots(figsize=(5, 4), layout="constrained")
        cka = np.array(cell["layer_cka"], dtype=np.float64)
        proj = np.array(cell["layer_projection"], dtype=np.float64)
        ax.scatter(proj.ravel(), cka.ravel(), s=10, label="all layer pairs")
        ax.scatter(np.diag(proj), np.diag(cka), s=30, color="tab:red", label="same layer")
        rho = data.get("cka_vs_projection_all_pairs_rho")
        ax.set_xlabel("mean P_ij (Eq. 9)")
        ax.set_ylabel("mean linear CKA")
        ax.set_title(f"Spearman rho = {rho:.2f}" if rho is not None else "", fontsize=9)
        ax.legend(fontsize=8)
        paths += save_figure(fig, folder / "reuse_cka")
    return paths


def _reuse_curves(data: dict[str, Any], stem: Path) -> list[Path]:
    """Fraction of runs validated (the empirical Kaplan-Meier curve; every censoring is at
    the budget) and mean validation successes against training episodes, per condition."""
    from neuromanip.rl.validation import required_successes

    plt = _plt()
    episodes = np.asarray(data["curve_curve_episodes"], dtype=np.float64)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for c in CONDITIONS:
        label = {
            "best": f"best (layer {data['best_layer']})",
            "worst": f"worst (layer {data['worst_layer']})",
            "all": "all hidden",
        }.get(c, c)
        style = {"scratch": "-", "best": "--", "worst": "-.", "all": ":"}[c]
        left.step(episodes, data[f"curve_{c}_validated_curve"], where="post", label=label,
                  ls=style, lw=1.6)  # fmt: skip
        right.plot(episodes, data[f"curve_{c}_successes_curve"], label=label, lw=1)
    left.set_xlabel("training episodes per network")
    left.set_ylabel(f"fraction of {data['seeds']} runs validated")
    left.set_ylim(-0.02, 1.02)
    right.axhline(required_successes(), color="k", lw=0.8, ls="--", label="pass")
    right.set_xlabel("training episodes per network")
    right.set_ylabel("mean validation successes (of 300)")
    right.legend(fontsize=8)
    fig.suptitle(
        f"Reuse: {data['target_joints']}-joint networks with layers of a "
        f"{data['source_joints']}-joint network, budget {data['budget_episodes']:,} episodes",
        fontsize=10,
    )
    return save_figure(fig, stem)


def draw_all(results: dict[str, Any], folder: Path) -> list[Path]:
    """Every figure of the study into ``folder`` (PNG + SVG)."""
    paths = benchmark(results, folder / "fig6a_benchmark")
    paths += mapping_tables(results, folder / "fig6b_mappings")
    paths += layer_error(results, folder / "fig6c_layer_error")
    if any(k.split("-")[0] != k.split("-")[1] for k in results["cells"]):
        paths += transforms(results, folder / "fig6d_transforms")
    paths += layer_projections(results, folder / "fig7_layer_projections")
    paths += reuse(results, folder)
    return paths
