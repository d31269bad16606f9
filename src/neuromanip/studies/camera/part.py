"""The camera part of ``neuromanip reproduce`` (seed 002, section 7, Figures 11 and 13-18):
joint angles from the red markers against the simulator, the conditions that break them,
the pipeline's speed, and the SMA controller's Figure 11 through the camera."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, Row
from neuromanip.runs import to_jsonable
from neuromanip.claims import Claim, StudyPart, range_row

SEED_FILE = "002_adf472c7f836cf6d.txt"
# Single-core seconds on this project's 2-core reference machine (quick: measured 46 s
# wall at load 10, 17 s CPU).
ESTIMATES_S = {"quick": 60.0, "paper": 900.0, "smoke": 20.0}
# The study's configuration per scale (CameraStudyConfig fields; quick: quick_config()).
SCALES: dict[str, dict[str, Any]] = {
    "paper": {"poses": 500, "speed_frames": 300},
    # seconds-long run through every code path (tests, smoke checks); not a result
    "smoke": {
        "poses": 2,
        "speed_frames": 5,
        "loop_hands": 1,
        "loop_train_trials": 0,
        "loop_step_s": 0.5,
        "loop_rest_s": 0.2,
    },
}
PART = StudyPart(
    name="camera",
    title="SMA hand seen by a 160 × 120 camera — red-marker joint angles, closed loop",
    seed=SEED_FILE,
    claims=(
        Claim(
            "median_error_deg",
            "green box: median joint-angle error (deg)",
            "not stated (goal ≤ 1)",
            1.0,
            "at_most",
            fmt="{:.2f}",
        ),
        Claim(
            "max_error_deg",
            "green box: largest joint-angle error (deg)",
            "not stated (goal ≤ 3)",
            3.0,
            "at_most",
            fmt="{:.2f}",
        ),
        Claim("missing_rate", "green box: angles reported missing", "not stated", fmt="{:.1%}"),
        Claim(
            "wrong_rate",
            "green box: measured angles off by more than 3°",
            "— (goal 0: missing, never wrong)",
            0.0,
            "at_most",
            fmt="{:.2%}",
        ),
        Claim(
            "segment_fps",
            "segmentation + angles, frames/s on one core (CPU clock)",
            "— (goal ≥ 2000)",
            2000.0,
            "at_least",
            fmt="{:.0f}",
        ),
        Claim(
            "render_fps",
            "rendering + segmentation, frames/s on one core (CPU clock)",
            "— (goal ≥ 200)",
            200.0,
            "at_least",
            fmt="{:.0f}",
        ),
        Claim(
            "closed_loop_max_error_deg_truth",
            "Fig. 11 with the simulator's angles: worst |error| (deg)",
            "5 (the seed's camera loop)",
            5.0,
            "lower",
            fmt="{:.2f}",
        ),
        Claim(
            "closed_loop_max_error_deg_camera",
            "Fig. 11 with the camera's angles: worst |error| (deg)",
            "5 (the seed's camera loop)",
            5.0,
            "lower",
            fmt="{:.2f}",
        ),
        Claim(
            "closed_loop_max_error_deg_noisy_truth",
            "Fig. 11 with the simulator's angles + 0.2° noise: worst |error| (deg)",
            "not stated",
            fmt="{:.2f}",
        ),
        Claim(
            "closed_loop_max_error_deg_noisy_truth_tolerant",
            "Fig. 11 with the simulator's angles + 0.2° noise, NOISY_SENSOR: worst |error| (deg)",
            "not stated",
            fmt="{:.2f}",
        ),
        Claim(
            "closed_loop_max_error_deg_camera_tolerant",
            "Fig. 11 with the camera's angles, NOISY_SENSOR settings: worst |error| (deg)",
            "5 (the seed's camera loop)",
            5.0,
            "lower",
            fmt="{:.2f}",
        ),
        Claim(
            "closed_loop_one_finger_max_error_deg_truth",
            "Fig. 11, one finger at a time, simulator's angles: worst |error| (deg)",
            "5 (the seed's camera loop)",
            5.0,
            "lower",
            fmt="{:.2f}",
        ),
        Claim(
            "closed_loop_one_finger_max_error_deg_camera",
            "Fig. 11, one finger at a time, camera's angles: worst |error| (deg)",
            "5 (the seed's camera loop)",
            5.0,
            "lower",
            fmt="{:.2f}",
        ),
        Claim(
            "closed_loop_one_finger_max_error_deg_camera_tolerant",
            "Fig. 11, one finger at a time, camera's angles, NOISY_SENSOR: worst |error| (deg)",
            "5 (the seed's camera loop)",
            5.0,
            "lower",
            fmt="{:.2f}",
        ),
        Claim(
            "closed_loop_one_finger_held_tick_rate_moving",
            "closed loop, one finger: control ticks on a held reading (moving joints)",
            "not stated",
            fmt="{:.1%}",
        ),
        Claim(
            "closed_loop_missing_rate",
            "closed loop: camera readings missing (held)",
            "not stated",
            fmt="{:.1%}",
        ),
    ),
    captions={
        "sequence": "Figures 13–18: normal picture, green box, brightness 16, saturation 255, "
        "copper hand; below each, the red mask.",
        "fig18_recognised": "Figure 18: the picture enlarged, recognised joints circled.",
        "errors": "Joint-angle errors per condition (missing fraction below each box).",
        "fig11_closed_loop": "Figure 11 through the camera: measured angle range per desired "
        "angle, simulator's angles vs the camera's, next to the seed's.",
    },
)


def config_for(scale: str) -> Any:
    """The study configuration of ``scale``."""
    from neuromanip.studies.camera.study import CameraStudyConfig, quick_config

    return quick_config() if scale == "quick" else CameraStudyConfig(**SCALES[scale])


def run_piece(out_dir: str, scale: str) -> dict[str, Any]:
    """Run the camera study at ``scale`` (the closed loop is reused when done before)."""
    from neuromanip.studies.camera.study import run_camera_study

    return run_camera_study(config_for(scale), out_dir)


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


def run(out: Path, scale: str, executor: Any) -> PartReport:
    """The camera study as one piece."""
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
        extra_rows=fig11_rows(r),
    )
