"""The figure of reaching study I: validation accuracy during training (PNG + SVG)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.figures import new_figure, save_figure
from neuromanip.studies.reach.claims import PAPER_PASS_LABEL


def learning_curve(
    metrics: list[dict[str, Any]],
    stem: Path,
    *,
    n_joints: int,
    width: int,
    validation_episodes: int,
    required_successes: int,
) -> list[Path]:
    """Each network's validation accuracy against its training episodes, and the pass
    line of the validation test; ``metrics`` are the training's metrics.jsonl records."""
    lines = [r for r in metrics if "validation_successes" in r]
    fig, ax = new_figure()
    if lines:
        episodes = [r["episodes"] for r in lines]
        # a network that passed and left the batch is no longer validated (null: a gap)
        table = np.array([r["validation_successes"] for r in lines], dtype=np.float64)
        for m in range(table.shape[1]):
            ax.plot(episodes, table[:, m] / validation_episodes, lw=1, alpha=0.7)
    ax.axhline(
        required_successes / validation_episodes, color="k", ls="--", lw=1, label=PAPER_PASS_LABEL
    )
    ax.legend(loc="lower right", fontsize=8)
    ax.set_xlabel("training episodes per network")
    ax.set_ylabel(f"validation accuracy ({validation_episodes} episodes)")
    ax.set_title(f"{n_joints}-joint arm, width {width}")
    ax.set_ylim(0, 1)
    return save_figure(fig, stem)
