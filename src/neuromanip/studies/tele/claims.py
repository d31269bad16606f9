"""What the telemanipulation part reports, once, as data: the sessions' labels, the rows
of its ours-vs-paper table and its figure captions.

The seed states no number for telemanipulation (sections 1 and 8 describe the chain of
Fig. 2), so ``PAPER`` is empty and the marked rows are this project's goals (``GOALS``):
the operator sees a command's effect within 20 ms (p99) and receives at least 100 states
a second (30 drawn).
"""

from __future__ import annotations

from neuromanip.claims import Claim

#: The seed's numbers the study writes into its results: none (see the module notes).
PAPER: dict[str, float] = {}
#: Our goals for the operator's loop.
GOALS: dict[str, float] = {"latency_ms_p99": 20.0, "update_hz": 100.0, "drawn_hz": 30.0}
#: The reported sessions and their table labels.
SESSION_LABELS: dict[str, str] = {
    "pwm_truth": "PWM, true angles",
    "pwm_camera": "PWM, camera",
    "pi_truth": "PI",
}

CLAIMS: tuple[Claim, ...] = (
    *(
        Claim(
            f"{key}.tracking_rmse_deg",
            f"{label}: tracking RMSE over the driven joints (deg)",
            "not stated",
            fmt="{:.1f}",
        )
        for key, label in SESSION_LABELS.items()
    ),
    Claim(
        "pwm_truth.latency_ms_p99",
        "command → state latency at the operator, p99 (ms)",
        f"— (goal ≤ {GOALS['latency_ms_p99']:g})",
        GOALS["latency_ms_p99"],
        "at_most",
        fmt="{:.1f}",
    ),
    Claim(
        "pwm_truth.update_hz",
        "state messages per second at the operator",
        f"— (goal ≥ {GOALS['drawn_hz']:g} drawn; ≥ {GOALS['update_hz']:g} sent)",
        GOALS["update_hz"],
        "at_least",
        fmt="{:.0f}",
    ),
    Claim(
        "camera_to_truth_rmse_ratio",
        "PWM: camera-fed tracking RMSE / true-angle feedback's (two views, fused)",
        "— (goal ≤ 1.5, issue 17)",
        1.5,
        "at_most",
        fmt="{:.2f}",
    ),
    Claim(
        "pwm_camera.feedback_missing_fraction",
        "camera feedback: readings missing (held)",
        "not stated",
        fmt="{:.1%}",
    ),
)

CAPTIONS: dict[str, str] = {
    "tracking": "Figures 2 / 19: the telemanipulated hand, reference vs measured.",
}
