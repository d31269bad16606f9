"""The telemanipulation study's figure: reference vs measured angles of a session."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

#: The joints drawn (index knuckle and distal knuckle, ring knuckle), with their colours.
TRACKED_JOINTS: tuple[tuple[str, str], ...] = (
    ("index.mcp", "C0"),
    ("index.dip", "C1"),
    ("ring.mcp", "C2"),
)


def plot_tracking(
    t_s: ArrayLike,
    reference_rad: ArrayLike,
    measured_rad: ArrayLike,
    *,
    controller: str,
    feedback: str,
    stem: str | Path,
) -> None:
    """Draw reference (dashed) and measured angles (deg) of ``TRACKED_JOINTS`` over
    simulated time (states (n,), poses (n, 20) rad); save ``stem.png`` and ``stem.svg``."""
    from neuromanip.figures import new_figure, save_figure
    from neuromanip.sim.sma.hand import JOINT_NAMES

    fig, ax = new_figure(7.0, 4.0)
    t = np.asarray(t_s)
    ref, meas = np.degrees(np.asarray(reference_rad)), np.degrees(np.asarray(measured_rad))
    for name, colour in TRACKED_JOINTS:
        j = JOINT_NAMES.index(name)
        ax.plot(t, ref[:, j], "--", color=colour, label=f"{name} reference")
        ax.plot(t, meas[:, j], "-", color=colour, label=f"{name} measured")
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("angle (deg)")
    ax.set_title(f"telemanipulated SMA hand ({controller}, feedback: {feedback})")
    ax.legend(fontsize=7, ncol=3)
    save_figure(fig, stem)
