"""The camera study's figures (PNG + SVG via ``neuromanip.figures``): the Figure 13-18
picture sequence with its red masks, the joint-angle errors per condition, and Figure 11
through the camera."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.figures import new_figure, save_figure
from neuromanip.studies.camera.claims import DESIRED_DEG, WRONG_DEG
from neuromanip.studies.camera.config import PROTOCOLS, SOURCES

FloatArray = NDArray[np.float64]
COLOURS = (  # per source
    "tab:blue", "tab:orange", "tab:red", "tab:cyan", "tab:olive", "tab:purple", "tab:brown",
    "tab:green",
)  # fmt: skip


def sequence_figure(
    panels: list[tuple[str, str, Any, Any]], info: dict[str, Any], stem: str | Path
) -> None:
    """The pictures (top row) and their red masks (bottom row), one column per
    ``(stem, title, image, mask)`` panel, each mask titled with what ``info[stem]`` found."""
    fig, _ = new_figure(12.0, 4.6)
    fig.clear()
    grid = fig.subplots(2, len(panels))
    for k, (name, title, image, mask) in enumerate(panels):
        grid[0, k].imshow(image, interpolation="nearest")
        grid[0, k].set_title(title, fontsize=8)
        grid[1, k].imshow(mask, cmap="gray", interpolation="nearest")
        found = info[name]
        grid[1, k].set_title(
            f"red: {found['red_blobs']} blobs, {found['angles_measured']} angles", fontsize=8
        )
        for ax in grid[:, k]:
            ax.set_xticks([])
            ax.set_yticks([])
    save_figure(fig, stem)


def views_figure(panels: list[tuple[str, Any, str]], stem: str | Path) -> None:
    """Every view's picture (enlarged, detected markers circled), one column per
    ``(camera name, picture, caption)``."""
    fig, _ = new_figure(4.2 * len(panels), 3.6)
    fig.clear()
    axes = np.atleast_1d(fig.subplots(1, len(panels)))
    for ax, (name, image, caption) in zip(axes, panels, strict=True):
        ax.imshow(image, interpolation="nearest")
        ax.set_title(f"{name}: {caption}", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    save_figure(fig, stem)


def error_figure(errors: dict[str, FloatArray], stem: str | Path) -> None:
    """A box of the joint-angle errors (deg) per condition, the missing fraction below."""
    fig, ax = new_figure(7.0, 3.6)
    names = list(errors)
    data = [e[~np.isnan(e)] for e in errors.values()]
    ax.boxplot([d if d.size else np.array([np.nan]) for d in data], showfliers=True)
    ax.set_xticks(range(1, len(names) + 1), names, rotation=20, fontsize=8)
    ax.axhline(WRONG_DEG, color="r", lw=0.8, ls="--")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_ylabel("joint-angle error (deg)")
    for k, e in enumerate(errors.values()):
        ax.text(k + 1, 0.02, f"missing {np.isnan(e).mean():.0%}", ha="center", fontsize=7)
    save_figure(fig, stem)


def closed_loop_figure(
    loop: dict[str, Any], paper: tuple[tuple[int, int, int], ...], stem: str | Path
) -> None:
    """Fig. 11 both ways, one panel per protocol: min-max of the measured angle per desired
    angle, simulator's and camera's angles, next to the seed's."""
    import matplotlib.pyplot as plt  # after neuromanip.figures chose the Agg backend

    protocols = [p for p in PROTOCOLS if p in loop]
    fig, axes = plt.subplots(
        1, len(protocols), figsize=(5.2 * len(protocols), 4.0), squeeze=False,
        constrained_layout=True,
    )  # fmt: skip
    for ax, protocol in zip(axes[0], protocols, strict=True):
        runs = loop[protocol]
        series = [("paper", [(lo, hi) for _, lo, hi in paper], "0.5")]
        for source, colour in zip(SOURCES, COLOURS, strict=True):
            if source in runs:
                ranges = [(r["min_deg"], r["max_deg"]) for r in runs[source]["table"]]
                series.append((source, ranges, colour))
        width = 9.0 / (len(series) + 1)
        for k, (name, ranges, colour) in enumerate(series):
            for desired, (lo, hi) in zip(DESIRED_DEG, ranges, strict=True):
                x = desired + (k - (len(series) - 1) / 2) * width
                ax.plot([x, x], [lo, hi], color=colour, lw=3, solid_capstyle="butt",
                        label=name if desired == DESIRED_DEG[0] else None)  # fmt: skip
        ax.plot([5, 95], [5, 95], color="k", lw=0.6, ls="--")
        ax.set_xlabel("desired angle (deg)")
        ax.set_ylabel("measured angle, min to max (deg)")
        worst = ", ".join(
            f"{s.replace('_', ' ')} {runs[s]['max_abs_error_deg']:.1f}"
            for s in SOURCES
            if s in runs
        )
        ax.set_title(f"{protocol.replace('_', ' ')}: max |error| (deg)\n{worst}", fontsize=8)
        ax.legend(fontsize=8)
    save_figure(fig, stem)
