"""The camera study's numbers to meet, once, as data: the goals the study sets itself
(the seed states none for the camera's accuracy or speed), the seed's Figure 11, the
report's claims and the figure captions.

The seed's Figure 11 (desired angles, measured min and max, through its camera) is the
SMA study's (``studies.sma.claims``); the camera study writes it beside its own.
"""

from __future__ import annotations

from typing import Any

from neuromanip.claims import Claim
from neuromanip.studies.camera.config import ClosedLoopConfig
from neuromanip.studies.sma.claims import DESIRED_DEG, PAPER_FIG11, paper_max_abs_error_deg

__all__ = [
    "CAPTIONS",
    "CLAIMS",
    "DESIRED_DEG",
    "PAPER",
    "PAPER_FIG11",
    "SEED_FILE",
    "SEED_LOOP_MAX_ERROR_DEG",
    "TARGETS",
    "WRONG_DEG",
]

SEED_FILE = "002_adf472c7f836cf6d.txt"

#: A measured angle off by more than this is *wrong* (deg): the goal is missing, never wrong.
WRONG_DEG = 3.0
#: The goals written into results.json as ``targets`` (none is stated by the seed).
TARGETS: dict[str, float] = {
    "median_error_deg": 1.0,
    "max_error_deg": WRONG_DEG,
    "segment_fps": 2000.0,
    "render_fps": 200.0,
    "missing_fraction_all_fingers": 0.10,
    "wrong_reading_fraction": 0.0,
}
#: The seed's closed loop through its camera: Fig. 11's worst |measured - desired| (5 deg).
SEED_LOOP_MAX_ERROR_DEG = paper_max_abs_error_deg()
#: The seed's values the study writes into results.json beside ours.
PAPER: dict[str, Any] = {
    "paper_fig11_table": [
        {"desired_deg": d, "min_deg": lo, "max_deg": hi} for d, lo, hi in PAPER_FIG11
    ],
}

_SEED_LOOP = f"{SEED_LOOP_MAX_ERROR_DEG:g} (the seed's camera loop)"
_NOISE = f"{ClosedLoopConfig.noise_deg:g}°"


def _loop_claim(key: str, quantity: str) -> Claim:
    """A closed-loop worst error against the seed's camera loop."""
    return Claim(key, quantity, _SEED_LOOP, SEED_LOOP_MAX_ERROR_DEG, "lower", fmt="{:.2f}")


_FUSED = "seed's camera + side camera, fused"


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "missing_fraction_all_fingers",
        "Fig. 11 staircase, all fingers flexed alike, watched: moving joints' readings "
        f"missing ({_FUSED})",
        f"not stated (goal ≤ {TARGETS['missing_fraction_all_fingers']:.0%}, issue 17)",
        TARGETS["missing_fraction_all_fingers"],
        "at_most",
        fmt="{:.1%}",
    ),
    Claim(
        "missing_fraction_all_fingers_single_view",
        "Fig. 11 staircase, all fingers flexed alike, watched: moving joints' readings "
        "missing (seed's view)",
        "not stated",
        fmt="{:.1%}",
    ),
    Claim(
        "missing_fraction_alike_poses",
        f"random poses, all fingers flexed alike: moving joints missing ({_FUSED})",
        "not stated",
        fmt="{:.1%}",
    ),
    Claim(
        "missing_fraction_alike_poses_single_view",
        "random poses, all fingers flexed alike: moving joints missing (seed's view)",
        "not stated",
        fmt="{:.1%}",
    ),
    Claim(
        "wrong_reading_fraction",
        f"green box, box + alike + one finger: readings off by more than {WRONG_DEG:g}° ({_FUSED})",
        "— (goal 0: missing, never wrong)",
        0.0,
        "at_most",
        fmt="{:.2%}",
    ),
    Claim(
        "wrong_reading_fraction_single_view",
        f"green box, box + alike + one finger: readings off by more than {WRONG_DEG:g}° "
        "(seed's view)",
        "— (goal 0: missing, never wrong)",
        0.0,
        "at_most",
        fmt="{:.2%}",
    ),
    _loop_claim(
        "closed_loop_worst_error_deg",
        f"Fig. 11, all fingers, through the cameras ({_FUSED}): worst |error| (deg)",
    ),
    _loop_claim(
        "closed_loop_worst_error_deg_single_view",
        "Fig. 11, all fingers, through the seed's camera alone: worst |error| (deg)",
    ),
    Claim(
        "closed_loop_error_missing_deg",
        "its share from readings missing (truth where seen − truth, deg)",
        "not stated",
        fmt="{:.2f}",
    ),
    Claim(
        "closed_loop_error_reading_deg",
        "its share from the readings' errors (camera − truth where seen, deg)",
        "not stated",
        fmt="{:.2f}",
    ),
    Claim(
        "segment_fps_slowest_view",
        "segmentation + angles, frames/s on one core, slowest view (CPU clock)",
        f"— (goal ≥ {TARGETS['segment_fps']:g} per view)",
        TARGETS["segment_fps"],
        "at_least",
        fmt="{:.0f}",
    ),
    Claim(
        "fused_segment_fps_per_view",
        "every view's segmentation + angles + fusion, frames/s × views (CPU clock)",
        f"— (goal ≥ {TARGETS['segment_fps']:g} per view)",
        TARGETS["segment_fps"],
        "at_least",
        fmt="{:.0f}",
    ),
    Claim(
        "median_error_deg",
        "green box: median joint-angle error, fused (deg)",
        f"not stated (goal ≤ {TARGETS['median_error_deg']:g})",
        TARGETS["median_error_deg"],
        "at_most",
        fmt="{:.2f}",
    ),
    Claim(
        "max_error_deg",
        "green box: largest joint-angle error, fused (deg)",
        f"not stated (goal ≤ {TARGETS['max_error_deg']:g})",
        TARGETS["max_error_deg"],
        "at_most",
        fmt="{:.2f}",
    ),
    Claim("missing_rate", "green box: angles reported missing, fused", "not stated", fmt="{:.1%}"),
    Claim(
        "missing_rate_single_view",
        "green box: angles reported missing, seed's view",
        "not stated",
        fmt="{:.1%}",
    ),
    Claim(
        "wrong_rate",
        f"green box: measured angles off by more than {WRONG_DEG:g}°, fused",
        "— (goal 0: missing, never wrong)",
        0.0,
        "at_most",
        fmt="{:.2%}",
    ),
    Claim(
        "segment_fps",
        "segmentation + angles, frames/s on one core, seed's view (CPU clock)",
        f"— (goal ≥ {TARGETS['segment_fps']:g})",
        TARGETS["segment_fps"],
        "at_least",
        fmt="{:.0f}",
    ),
    Claim(
        "render_fps",
        "rendering + segmentation, frames/s on one core (CPU clock)",
        f"— (goal ≥ {TARGETS['render_fps']:g})",
        TARGETS["render_fps"],
        "at_least",
        fmt="{:.0f}",
    ),
    _loop_claim(
        "closed_loop_max_error_deg_truth",
        "Fig. 11 with the simulator's angles: worst |error| (deg)",
    ),
    _loop_claim(
        "closed_loop_max_error_deg_camera",
        "Fig. 11 with the cameras' fused angles: worst |error| (deg)",
    ),
    Claim(
        "closed_loop_max_error_deg_noisy_truth",
        f"Fig. 11 with the simulator's angles + {_NOISE} noise: worst |error| (deg)",
        "not stated",
        fmt="{:.2f}",
    ),
    Claim(
        "closed_loop_max_error_deg_noisy_truth_tolerant",
        f"Fig. 11 with the simulator's angles + {_NOISE} noise, NOISY_SENSOR: worst |error| (deg)",
        "not stated",
        fmt="{:.2f}",
    ),
    _loop_claim(
        "closed_loop_max_error_deg_camera_tolerant",
        "Fig. 11 with the camera's angles, NOISY_SENSOR settings: worst |error| (deg)",
    ),
    _loop_claim(
        "closed_loop_one_finger_max_error_deg_truth",
        "Fig. 11, one finger at a time, simulator's angles: worst |error| (deg)",
    ),
    _loop_claim(
        "closed_loop_one_finger_max_error_deg_camera",
        "Fig. 11, one finger at a time, camera's angles: worst |error| (deg)",
    ),
    _loop_claim(
        "closed_loop_one_finger_max_error_deg_camera_tolerant",
        "Fig. 11, one finger at a time, camera's angles, NOISY_SENSOR: worst |error| (deg)",
    ),
    Claim(
        "closed_loop_one_finger_held_tick_rate_moving",
        "closed loop, one finger: control ticks on a held reading (moving joints)",
        "not stated",
        fmt="{:.1%}",
    ),
    Claim(
        "closed_loop_missing_rate",
        "closed loop: camera readings missing (held), fused",
        "not stated",
        fmt="{:.1%}",
    ),
)

CAPTIONS: dict[str, str] = {
    "sequence": "Figures 13–18: normal picture, green box, brightness 16, saturation 255, "
    "copper hand; below each, the red mask.",
    "fig18_recognised": "Figure 18: the picture enlarged, recognised joints circled.",
    "errors": "Joint-angle errors per condition (missing fraction below each box).",
    "fig11_closed_loop": "Figure 11 through the camera: measured angle range per desired "
    "angle, simulator's angles vs the camera's, next to the seed's.",
    "views": "Every view of the fingers flexed alike (MCP 45°, PIP 20°, DIP 30°): the seed's "
    "camera and the side camera, detected markers circled.",
}
