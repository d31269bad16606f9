"""The telemanipulation part of ``neuromanip reproduce``: a scripted glove session
replayed through the slave server (SMA hand, PWM controller, camera feedback) in real
time, its tracking error and the operator's command-to-state latency."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, StudyPart
from neuromanip.studies.tele.claims import CAPTIONS, CLAIMS, SESSION_LABELS

SEED_FILE = "002_adf472c7f836cf6d.txt"
# Single-core seconds on this project's 2-core reference machine; the sessions run in
# real time, so their latency figures depend on what runs beside them.
ESTIMATES_S = {"quick": 45.0, "paper": 120.0, "smoke": 10.0}


def run_part(out: Path, scale: str, executor: Any) -> PartReport:
    """The replayed operator sessions as one piece, in ``out/run``."""
    from neuromanip.studies.tele.study import run_piece

    start = time.perf_counter()
    (r,) = executor.map(run_piece, [{"out_dir": str(out / "run"), "scale": scale}])
    seconds = r.get("scenario_s", 0.0)
    ran = [k for k in SESSION_LABELS if r.get(f"{k}.tracking_rmse_deg") is not None]
    return PART.report(
        r,
        out / "run" / "pwm_truth" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"a {seconds:.1f} s demo glove session replayed for {', '.join(ran)}",
        config={"scale": scale, "feedback_used": r.get("pwm_camera.feedback")},
    )


def resolved_config(scale: str) -> dict[str, Any]:
    """Every knob the part runs with at ``scale`` (``TeleStudyConfig``)."""
    from neuromanip.config import at_scale, to_jsonable
    from neuromanip.studies.tele.config import TeleStudyConfig

    return dict(to_jsonable(at_scale(TeleStudyConfig, scale)))


PART = StudyPart(
    name="tele",
    title="SMA hand telemanipulation — slave server over TCP, DH model, camera feedback",
    seed=SEED_FILE,
    claims=CLAIMS,
    captions=CAPTIONS,
    estimates_s=ESTIMATES_S,
    needs=(),
    runner=run_part,
    configure=resolved_config,
)
