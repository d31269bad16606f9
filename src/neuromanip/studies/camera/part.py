"""The camera part of ``neuromanip reproduce`` (seed 002, section 7, Figures 11 and 13-18):
joint angles from the red markers against the simulator, the conditions that break them,
the pipeline's speed, and the SMA controller's Figure 11 through the camera.

Its folder: ``DIR/camera/run/`` is the study's run folder (``studies.camera.study``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, Row, StudyPart, range_row
from neuromanip.config import at_scale, to_jsonable
from neuromanip.studies.camera.claims import CAPTIONS, CLAIMS, SEED_FILE
from neuromanip.studies.camera.config import CameraStudyConfig

# Single-core seconds on this project's 2-core reference machine, two views (issue 17:
# quick measured 283 s CPU, 672 s wall at load 9, most of it the closed loop's eight
# camera staircases; smoke 44 s CPU; paper: ten hands per staircase, estimated).
ESTIMATES_S = {"quick": 300.0, "paper": 2500.0, "smoke": 45.0}
NEEDS: tuple[str, ...] = ()


def config_for(scale: str) -> CameraStudyConfig:
    """The study configuration of ``scale`` (``CameraStudyConfig.smoke/quick/paper``)."""
    return at_scale(CameraStudyConfig, scale)


def run_piece(out_dir: str, scale: str) -> dict[str, Any]:
    """Run (or resume, or reuse) the camera study at ``scale``; returns its results."""
    from neuromanip.studies.camera.study import run

    return run(config_for(scale), out_dir, resume=True)


def fig11_rows(results: dict[str, Any]) -> list[Row]:
    """Figure 11 through the camera: the paper's min…max per desired angle beside ours."""
    paper = {r["desired_deg"]: r for r in results.get("paper_fig11_table", [])}
    out = []
    for tag, label in (("", "all fingers"), ("one_finger_", "one finger")):
        out.extend(_rows(results, paper, tag, label))
    return out


def _rows(results: dict[str, Any], paper: dict[Any, Any], tag: str, label: str) -> list[Row]:
    out = []
    for source in ("camera", "camera_tolerant", "noisy_truth", "noisy_truth_tolerant", "truth"):
        for row in results.get(f"closed_loop_{tag}table_{source}", []):
            desired = row["desired_deg"]
            quantity = f"Fig. 11, {label}, via {source}: desired {desired:.0f}°, min…max"
            out.append(range_row(quantity, paper.get(desired), row["min_deg"], row["max_deg"]))
    return out


def run_part(out: Path, scale: str, executor: Any) -> PartReport:
    """The camera study as one piece, in ``out / "run"``."""
    start = time.perf_counter()
    (r,) = executor.map(run_piece, [{"out_dir": str(out / "run"), "scale": scale}])
    hands = r.get("closed_loop_hands", 0)
    return PART.report(
        r,
        out / "run" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"{r.get('poses', 0)} random poses × 12 angles per condition; "
        f"closed loop: {hands} hand(s) per protocol and source ({hands * 8} joints per "
        f"desired angle with all fingers, {hands * 2} with one finger per hand)",
        config={"scale": scale, "study": to_jsonable(config_for(scale))},
    )


def resolved_config(scale: str) -> dict[str, Any]:
    """Every knob the part runs with at ``scale`` (its study config)."""
    return to_jsonable(config_for(scale))


PART = StudyPart(
    name="camera",
    title="SMA hand seen by a 160 × 120 camera — red-marker joint angles, closed loop",
    seed=SEED_FILE,
    claims=CLAIMS,
    captions=CAPTIONS,
    estimates_s=ESTIMATES_S,
    needs=NEEDS,
    runner=run_part,
    configure=resolved_config,
    extra_rows=fig11_rows,
)
