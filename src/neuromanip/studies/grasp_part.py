"""The grasp-learning part of ``neuromanip reproduce`` (Matsuoka 1995)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.report import Figure, PartReport, Row, Verdict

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
    from neuromanip.studies.grasp import GraspStudy, GraspStudyConfig

    if scale == "paper":
        config = GraspStudyConfig.full()
    else:
        config = GraspStudyConfig(**(SMOKE if scale == "smoke" else {}))
    return GraspStudy(config, out_dir, resume=(Path(out_dir) / "config.json").exists()).run()


def _verdict(ours: float | None, paper: float, *, higher_is_better: bool, tol: float) -> Verdict:
    if ours is None:
        return "n/a"
    if abs(ours - paper) <= tol:
        return "meets"
    better = ours > paper if higher_is_better else ours < paper
    return "beats" if better else "misses"


def run(out: Path, scale: str, executor: Any) -> PartReport:
    """The grasp study as one piece; rows of the paper's numbers beside ours."""
    start = time.perf_counter()
    study_scale = scale
    (r,) = executor.map(run_piece, [{"out_dir": str(out / "run"), "scale": study_scale}])

    def num(key: str) -> float | None:
        value = r.get(key)
        return float(value) if isinstance(value, int | float) else None

    rows = [
        Row(
            "slip network: mean output with slip",
            "0.9863",
            f"{num('slip_mean_output_with_slip'):.3f}",
            _verdict(num("slip_mean_output_with_slip"), 0.9863, higher_is_better=True, tol=0.01),
        ),
        Row(
            "slip network: mean output without slip",
            "0.0003",
            f"{num('slip_mean_output_without_slip'):.3f}",
            _verdict(
                num("slip_mean_output_without_slip"), 0.0003, higher_is_better=False, tol=0.01
            ),
        ),
        Row("slip detection accuracy", "not stated", f"{num('slip_accuracy'):.3f}"),
        Row(
            "optimal (least-force, holding) grasp chosen after 15 iterations",
            "0.975",
            f"{num('optimal_grasp_rate_after_15'):.3f}",
            _verdict(num("optimal_grasp_rate_after_15"), 0.975, higher_is_better=True, tol=0.0),
        ),
        Row(
            "new object: experiments to relearn",
            "≈ 10",
            f"{num('new_object_experiments'):.0f}",
            "meets" if (num("new_object_experiments") or 99) <= 10 else "misses",
        ),
        Row(
            "new object: retraining time",
            "< 60 s",
            f"{num('new_object_retrain_s'):.2f} s",
            "meets" if (num("new_object_retrain_s") or 1e9) < 60 else "misses",
        ),
    ]
    figures = [
        Figure(out / "run" / "figures" / f"{stem}.png", caption)
        for stem, caption in FIGURES.items()
        if (out / "run" / "figures" / f"{stem}.png").exists()
    ]
    flat = {f"grasp_{k}": v for k, v in r.items() if isinstance(v, int | float | bool)}
    return PartReport(
        name="grasp",
        title=TITLE,
        seed=SEED_FILE,
        sample_sizes=f"grasp study at its {study_scale} scale (see the run's config.json)",
        wall_s=time.perf_counter() - start,
        rows=rows,
        figures=figures,
        config={"scale": study_scale},
        results=flat,
    )
