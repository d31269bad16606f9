"""The telemanipulation part of ``neuromanip reproduce``: a scripted glove session
replayed through the slave server (SMA hand, PWM controller, camera feedback) in real
time, its tracking error and the operator's command-to-state latency."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport
from neuromanip.claims import Claim, StudyPart

SEED_FILE = "002_adf472c7f836cf6d.txt"
# Single-core seconds on this project's 2-core reference machine; the sessions run in
# real time, so their latency figures depend on what runs beside them.
ESTIMATES_S = {"quick": 45.0, "paper": 120.0, "smoke": 10.0}
SESSIONS = {"pwm_truth": "PWM, true angles", "pwm_camera": "PWM, camera", "pi_truth": "PI"}


def _claims() -> tuple[Claim, ...]:
    claims = []
    for key, label in SESSIONS.items():
        claims.append(
            Claim(
                f"{key}.tracking_rmse_deg",
                f"{label}: tracking RMSE over the driven joints (deg)",
                "not stated",
                fmt="{:.1f}",
            )
        )
    claims += [
        Claim(
            "pwm_truth.latency_ms_p99",
            "command → state latency at the operator, p99 (ms)",
            "— (goal ≤ 20)",
            20.0,
            "at_most",
            fmt="{:.1f}",
        ),
        Claim(
            "pwm_truth.update_hz",
            "state messages per second at the operator",
            "— (goal ≥ 30 drawn; ≥ 100 sent)",
            100.0,
            "at_least",
            fmt="{:.0f}",
        ),
        Claim(
            "pwm_camera.feedback_missing_fraction",
            "camera feedback: readings missing (held)",
            "not stated",
            fmt="{:.1%}",
        ),
    ]
    return tuple(claims)


PART = StudyPart(
    name="tele",
    title="SMA hand telemanipulation — slave server over TCP, DH model, camera feedback",
    seed=SEED_FILE,
    claims=_claims(),
    captions={"tracking": "Figures 2 / 19: the telemanipulated hand, reference vs measured."},
)


def run(out: Path, scale: str, executor: Any) -> PartReport:
    """The replayed operator sessions as one piece."""
    from neuromanip.studies.tele.study import run_piece  # the study's own piece function

    start = time.perf_counter()
    (r,) = executor.map(run_piece, [{"out_dir": str(out / "run"), "scale": scale}])
    seconds = r.get("scenario_s", 0.0)
    ran = [k for k in SESSIONS if r.get(f"{k}.tracking_rmse_deg") is not None]
    return PART.report(
        r,
        out / "run" / "pwm_truth" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"a {seconds:.1f} s demo glove session replayed for {', '.join(ran)}",
        config={"scale": scale, "feedback_used": r.get("pwm_camera.feedback")},
    )
