"""The paper's side of reaching study I (seed 001, sections 3-5), once, as data: the
title, the seed file, what the paper says of the trained networks, and the rows and
captions of the report. Imports nothing heavy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from neuromanip.claims import Claim, Figure, Row

SEED_FILE = "001_c794cfec99105def.txt"
TITLE = "Feldotto et al. 2022 — reaching study I: DQN to the validation test"
#: Networks trained per setting in the paper.
PAPER_NETWORKS = 20
#: The validation test (rl.validation computes k = 279 of 300 from it).
PAPER_PASS = "≥ 279/300"
PAPER_PASS_LABEL = "pass: 279/300 (binomial test, accuracy > 0.9 at alpha = 0.05)"

#: No fixed-key claims: the rows depend on the arms of the scale (``arm_rows``).
CLAIMS: tuple[Claim, ...] = ()
CAPTIONS: dict[str, str] = {
    "learning_curve": "Validation accuracy during training, {n}-joint arm "
    "({networks} network(s), width {width}).",
}


def _mean(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return sum(present) / len(present) if present else None


def _lowest(values: list[int | None]) -> str:
    present = [v for v in values if v is not None]
    return str(min(present)) if present else "–"


def arm_rows(n_joints: int, width: int, r: dict[str, Any]) -> list[Row]:
    """The report rows of one arm's training results ``r``: the ✓ is the confirmed pass
    (the paper's test and a confirmation on 300 goals never used before), the first pass
    and its episodes beside it."""
    counted, first = sum(r["passed"]), sum(r["validated"])
    first_pass = f"first pass {first}/{r['networks']} (validation {min(r['successes'])}/300)"
    if r["confirm_pass"]:
        label = f"networks passing validation ({PAPER_PASS}), confirmed on 300 fresh goals"
        ours = (
            f"{counted}/{r['networks']} confirmed (confirmation "
            f"{_lowest(r['confirmation_successes'])}/300, held-out "
            f"{_lowest(r['test_successes'])}/300); {first_pass}"
        )
    else:
        label = f"networks passing validation ({PAPER_PASS}), first pass (not confirmed)"
        ours = f"{first_pass}, held-out {_lowest(r['test_successes'])}/300"
    rows = [
        Row(
            f"{n_joints}-joint arm, width {width}: {label}",
            "all presented networks pass",
            ours,
            "meets" if counted == r["networks"] else "misses",
        )
    ]
    if r["mean_episodes_to_confirm"] is not None or r["mean_episodes_to_validate"] is not None:
        to_confirm = r["mean_episodes_to_confirm"]
        to_first = r["mean_episodes_to_validate"]
        wall_confirm = _mean(r.get("wall_s_to_confirm", []))
        wall_first = _mean(r.get("wall_s_to_validate", []))
        ours = f"{to_confirm:.0f} episodes" if to_confirm is not None else "not confirmed"
        if wall_confirm is not None:
            ours += f" in {wall_confirm:.0f} s"
        if to_first is not None:
            ours += f" (first pass {to_first:.0f}"
            ours += f" in {wall_first:.0f} s)" if wall_first is not None else ")"
        rows.append(
            Row(
                f"{n_joints}-joint arm: training duration (episodes to the confirmed pass)",
                "not stated as a number for this setting",
                ours + f"; run {r['wall_s']:.0f} s",
            )
        )
    if "mujoco_success_rate_mean" in r:
        rows.append(
            Row(
                f"{n_joints}-joint arm: policy transferred to the dynamic (MuJoCo) arm",
                "exemplary behaviours transferred (qualitative)",
                f"success {r['mujoco_success_rate_mean']:.2f} on MuJoCo vs "
                f"{r['fast_success_rate_mean']:.2f} on the fast arm, same goals",
            )
        )
    return rows


def reach_rows(source: dict[str, Any]) -> list[Row]:
    """The rows of every arm: ``source`` is ``{"width": w, "arms": {"<n>": results}}``."""
    out: list[Row] = []
    for n, r in source.get("arms", {}).items():
        out.extend(arm_rows(int(n), int(source["width"]), r))
    return out


def arm_figure(folder: Path, n_joints: int, width: int, r: dict[str, Any]) -> Figure:
    """The learning curve of one arm's run folder, with its caption."""
    caption = CAPTIONS["learning_curve"].format(n=n_joints, networks=r["networks"], width=width)
    return Figure(folder / "figures" / "learning_curve.png", caption)
