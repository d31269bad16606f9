"""The grasp-learning part of ``neuromanip reproduce`` (Matsuoka 1995)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport
from neuromanip.claims import Claim, StudyPart

SEED_FILE = "000_e6037c9820938bc1.txt"
TITLE = "Matsuoka 1995 — grasp learning: hardness, slip and grasp choice"
FIGURES = {
    "fig3_hardness": "Figure 3: curling features and the competitive layer's hardness classes.",
    "fig4_slip_training": "Figure 4: slip network training for several learning rates.",
    "fig7_rpn_weights": "Figure 7: RPN merits of the 8 grasp actions over iterations.",
    "learners": "RPN vs contextual bandits (beyond the paper).",
}
# Single-core seconds on this project's 2-core reference machine.
ESTIMATES_S = {"quick": 60.0, "paper": 1200.0, "smoke": 15.0}
# seconds-long run through every code path (tests, smoke checks); not a result
SMOKE: dict[str, Any] = {
    "curl_repeats": 1,
    "grasp_repeats": 1,
    "slip_hidden_sweep": (6,),
    "slip_seeds": 1,
    "slip_max_epochs": 200,
    "raw_epochs": 50,
    "rpn_runs": 2,
    "rpn_sweep_eta": (1.0,),
    "rpn_sweep_beta": (1.0,),
    "learner_iterations": 15,
}


def run_piece(out_dir: str, scale: str) -> dict[str, Any]:
    """Run (or resume) the grasp study at ``scale``; returns its results."""
    from neuromanip.studies.grasp.study import GraspStudy, GraspStudyConfig

    if scale == "paper":
        config = GraspStudyConfig.full()
    else:
        config = GraspStudyConfig(**(SMOKE if scale == "smoke" else {}))
    return GraspStudy(config, out_dir, resume=(Path(out_dir) / "config.json").exists()).run()


PART = StudyPart(
    name="grasp",
    title=TITLE,
    seed=SEED_FILE,
    claims=(
        Claim(
            "slip_mean_output_with_slip",
            "slip network: mean output with slip",
            "0.9863",
            0.9863,
            "near",
            tol=0.01,
        ),
        Claim(
            "slip_mean_output_without_slip",
            "slip network: mean output without slip",
            "0.0003",
            0.0003,
            "near",
            tol=0.01,
            higher_is_better=False,
        ),
        Claim("slip_accuracy", "slip detection accuracy", "not stated"),
        Claim(
            "optimal_grasp_rate_after_15",
            "optimal (least-force, holding) grasp chosen after 15 iterations",
            "0.975",
            0.975,
            "near",
        ),
        Claim(
            "new_object_experiments",
            "new object: experiments to relearn",
            "≈ 10",
            10,
            "at_most",
            fmt="{:.0f}",
        ),
        Claim(
            "new_object_retrain_s",
            "new object: retraining time",
            "< 60 s",
            60.0,
            "at_most",
            fmt="{:.2f} s",
        ),
    ),
    captions=FIGURES,
)


def run(out: Path, scale: str, executor: Any) -> PartReport:
    """The grasp study as one piece; rows of the paper's numbers beside ours."""
    start = time.perf_counter()
    (r,) = executor.map(run_piece, [{"out_dir": str(out / "run"), "scale": scale}])
    return PART.report(
        r,
        out / "run" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"grasp study at its {scale} scale (see the run's config.json)",
        config={"scale": scale},
    )
