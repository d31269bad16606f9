"""The SMA-hand part of ``neuromanip reproduce``: PWM control by the generalised network
under changing ambient temperature, the baselines, and SVD complexity reduction."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, Row, StudyPart, number, range_row
from neuromanip.config import at_scale, to_jsonable
from neuromanip.studies.sma.claims import CAPTIONS, CLAIMS, SEED_FILE
from neuromanip.studies.sma.config import SMAStudyConfig

# Single-core seconds on this project's 2-core reference machine.
ESTIMATES_S = {"quick": 40.0, "paper": 300.0, "smoke": 15.0}
NEEDS: tuple[str, ...] = ()


def config_for(scale: str) -> SMAStudyConfig:
    """The study configuration of ``scale`` (``SMAStudyConfig.smoke/quick/paper``)."""
    return at_scale(SMAStudyConfig, scale)


def run_piece(out_dir: str, scale: str) -> dict[str, Any]:
    """Run (or resume) the SMA study at ``scale``; returns its results."""
    from neuromanip.studies.sma.study import run as run_study

    resume = (Path(out_dir) / "config.json").exists()
    return run_study(config_for(scale), out_dir, resume=resume)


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


def run_part(out: Path, scale: str, executor: Any) -> PartReport:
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
    )


def resolved_config(scale: str) -> dict[str, Any]:
    """Every knob the part runs with at ``scale`` (its study config)."""
    return to_jsonable(config_for(scale))


PART = StudyPart(
    name="sma",
    title="SMA-wire humanoid hand — PWM control by a generalised network, SVD reduction",
    seed=SEED_FILE,
    claims=CLAIMS,
    captions=CAPTIONS,
    estimates_s=ESTIMATES_S,
    needs=NEEDS,
    runner=run_part,
    configure=resolved_config,
    extra_rows=fig11_rows,
)
