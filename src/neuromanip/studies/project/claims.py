"""The paper's side of reaching study III (seed 001, section 6, Figures 6-7), once, as
data: the numbers written beside ours (``PAPER``), the claims, the five findings and the
figure captions. Imports nothing heavy."""

from __future__ import annotations

from typing import Any

from neuromanip.claims import Claim, Row, Verdict

PAPER_NETWORKS = 5
PAPER_LAMBDA = 50.0
#: Figure 6: the pruned shape of the 256-wide random baselines.
PAPER_RANDOM_SHAPE = (46, 22, 16, 13, 8, 20)
PAPER_PRUNE_STEPS = 3
PAPER_TAU = 0.2
PAPER_EPISODES = 300  # m of X^V

#: The paper's numbers as the study writes them into results.json.
PAPER: dict[str, Any] = {
    "paper_networks": PAPER_NETWORKS,
    "paper_lambda": PAPER_LAMBDA,
    "paper_random_shape_256": list(PAPER_RANDOM_SHAPE),
}

TITLE = "Feldotto et al. 2022 — reaching study III: projections between networks"
CLAIMS: tuple[Claim, ...] = (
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
        f"a network onto itself, linear (λ = {PAPER_LAMBDA:g} shrinks P): Ē",
        "0 (stated for the exact map)",
    ),
    Claim("linear_3_3_normalized_error_mean", "3-3 linear mapping: Ē", "≈ 0.3 (Fig. 6B)"),
    Claim("linear_3_3_coverage_mean", "3-3 linear mapping: coverage C (Eq. 8)", "Fig. 6B"),
    Claim("linear_4_2_normalized_error_mean", "4-2 linear mapping: Ē", "Fig. 6B"),
    Claim("linear_2_4_normalized_error_mean", "2-4 linear mapping: Ē", "Fig. 6B (worst)"),
)
#: The paper's findings (1)-(5) of section 6.2, by the key of ``findings``.
FINDINGS: dict[str, str] = {
    "1_linear_beats_greedy": "(1) linear mapping beats greedy",
    "2_worse_with_joint_difference": "(2) error grows, coverage falls with the joint difference",
    "3_complex_into_simple_better": "(3) complex → simple maps slightly better than the reverse",
    "4_4to2_closest_2to4_worst": "(4) 4-2 (balanced) closest to 3-3, 2-4 worst",
    "5_layerwise_diagonal": "(5) corresponding layers map best, first and last strongest",
}
CAPTIONS: dict[str, str] = {
    "fig6a_benchmark": "Figure 6A: greedy vs linear vs random mappings.",
    "fig6b_mappings": "Figure 6B: Ē, S and C for every mapping a-b.",
    "fig6c_layer_error": "Figure 6C: layer-to-layer mapping errors.",
    "fig6d_transforms": "Figure 6D: naive vs balanced input transform.",
    "fig7_layer_projections": "Figure 7: mean layer-wise projections (Eq. 9).",
    "reuse_episodes": "Beyond the paper: episodes to validate with reused layers.",
    "reuse_curves": "Beyond the paper: runs validated and validation successes "
    "against training episodes, per reuse condition.",
    "reuse_cka": "Beyond the paper: linear CKA against the projection metrics.",
}


def finding_rows(results: dict[str, Any]) -> list[Row]:
    """The paper's five findings and whether they hold in our run."""
    out = []
    for key, text in FINDINGS.items():
        holds = results.get(f"finding_{key}")
        ours = "not tested" if holds is None else ("holds" if holds else "does not hold")
        verdict: Verdict = "n/a" if holds is None else ("meets" if holds else "misses")
        out.append(Row(f"finding {text}", "holds", ours, verdict))
    return out
