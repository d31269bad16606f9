"""The reaching study III part of ``neuromanip reproduce``: projections between the
networks of the 2-, 3- and 4-joint arms (Eq. 5-9), on the reach part's networks."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, Row, Verdict
from neuromanip.studies.reach import part as reach_part
from neuromanip.claims import Claim, StudyPart

NEEDS = ("reach",)
SEED = 0
# Single-core seconds on this project's 2-core reference machine.
# paper: measured 73 min for train + prune + map at M = 5 and 73 min for the reuse run
# (one core each, side by side).
ESTIMATES_S = {"quick": 120.0, "paper": 2 * 4400.0, "smoke": 15.0}
_SMOKE_REACH = reach_part.SCALES["smoke"]
# ProjectConfig overrides of the study's own scale (quick and paper are the study's).
SMOKE: dict[str, Any] = {
    "joints": _SMOKE_REACH["joints"],
    "width": _SMOKE_REACH["width"],
    "max_steps": _SMOKE_REACH["arm"]["max_steps"],
    "budget_episodes": _SMOKE_REACH["dqn"]["budget_episodes"],
    "dqn_overrides": tuple(
        (k, v) for k, v in _SMOKE_REACH["dqn"].items() if k != "budget_episodes"
    ),
    "include_unvalidated": True,  # the smoke networks never pass validation
    "prune_sample_episodes": 4,
    "prune_analysis_episodes": 4,
    "retrain_budget_episodes": 8,
    "fit_episodes": 4,
    "validation_episodes": 4,
}
FINDINGS = {
    "1_linear_beats_greedy": "(1) linear mapping beats greedy",
    "2_worse_with_joint_difference": "(2) error grows, coverage falls with the joint difference",
    "3_complex_into_simple_better": "(3) complex → simple maps slightly better than the reverse",
    "4_4to2_closest_2to4_worst": "(4) 4-2 (balanced) closest to 3-3, 2-4 worst",
    "5_layerwise_diagonal": "(5) corresponding layers map best, first and last strongest",
}
PART = StudyPart(
    name="project",
    title="Feldotto et al. 2022 — reaching study III: projections between networks",
    seed=reach_part.SEED_FILE,
    claims=(
        Claim(
            "reflexive_greedy_normalized_error_mean",
            "a network onto itself, greedy: normalised error Ē (Eq. 6)",
            "0",
            0.0,
            "at_most",
            tol=1e-9,
        ),
        Claim(
            "reflexive_linear_normalized_error_mean",
            "a network onto itself, linear (λ = 50 shrinks P): Ē",
            "0 (stated for the exact map)",
        ),
        Claim("linear_3_3_normalized_error_mean", "3-3 linear mapping: Ē", "≈ 0.3 (Fig. 6B)"),
        Claim("linear_3_3_coverage_mean", "3-3 linear mapping: coverage C (Eq. 8)", "Fig. 6B"),
        Claim("linear_4_2_normalized_error_mean", "4-2 linear mapping: Ē", "Fig. 6B"),
        Claim("linear_2_4_normalized_error_mean", "2-4 linear mapping: Ē", "Fig. 6B (worst)"),
    ),
    captions={
        "fig6a_benchmark": "Figure 6A: greedy vs linear vs random mappings.",
        "fig6b_mappings": "Figure 6B: Ē, S and C for every mapping a-b.",
        "fig6c_layer_error": "Figure 6C: layer-to-layer mapping errors.",
        "fig6d_transforms": "Figure 6D: naive vs balanced input transform.",
        "fig7_layer_projections": "Figure 7: mean layer-wise projections (Eq. 9).",
        "reuse_episodes": "Beyond the paper: episodes to validate with reused layers.",
        "reuse_curves": "Beyond the paper: runs validated and validation successes "
        "against training episodes, per reuse condition.",
        "reuse_cka": "Beyond the paper: linear CKA against the projection metrics.",
    },
)


def config_for(scale: str) -> Any:
    """The study configuration of ``scale``."""
    from neuromanip.studies.project.study import config_for_scale

    if scale == "smoke":
        return config_for_scale("quick", **SMOKE)
    return config_for_scale(scale)


def project_piece(out_dir: str, reach_dir: str, scale: str) -> dict[str, Any]:
    """Run (or resume) the projection study on the reach part's networks."""
    from neuromanip.studies.project.study import run_study

    config = config_for(scale)
    width = reach_part.SCALES[scale]["width"]
    trained = {n: reach_part.piece_dir(Path(reach_dir), n, width, SEED) for n in config.joints}
    return run_study(out_dir, config, trained=trained)


def finding_rows(results: dict[str, Any]) -> list[Row]:
    """The paper's five findings and whether they hold in our run."""
    out = []
    for key, text in FINDINGS.items():
        holds = results.get(f"finding_{key}")
        ours = "not tested" if holds is None else ("holds" if holds else "does not hold")
        verdict: Verdict = "n/a" if holds is None else ("meets" if holds else "misses")
        out.append(Row(f"finding {text}", "holds", ours, verdict))
    return out


def run(out: Path, scale: str, executor: Any) -> PartReport:
    """The projection study as one piece."""
    start = time.perf_counter()
    piece = {"out_dir": str(out / "run"), "reach_dir": str(out.parent / "reach"), "scale": scale}
    (r,) = executor.map(project_piece, [piece])
    config = config_for(scale)
    return PART.report(
        r,
        out / "run" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"{config.networks} network(s) per arm ({', '.join(map(str, config.joints))}"
        f" joints), {config.prune_steps} pruning step(s), {config.validation_episodes} "
        "validation episodes per target",
        config={"scale": scale, "overrides": SMOKE if scale == "smoke" else {}},
        extra_rows=finding_rows(r),
    )
