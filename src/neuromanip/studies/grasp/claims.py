"""The paper's numbers of the grasp study (seed 000, Matsuoka 1995, section 2), once.

``PAPER`` holds the seed's values; the study writes each into results.json as
``paper_<key>``, ``CLAIMS`` turns them into the ours-vs-paper rows of both the
``reproduce`` report and the run's own ``ours_vs_paper.md``, and the figures and the
command line read them from here. (The slip network's SSE target, 0.006, is the
network's own default: ``nets.slip_mlp.TARGET_SSE``.) Light: no torch.
"""

from __future__ import annotations

from typing import Any

from neuromanip.claims import Claim, rows, rows_markdown

SEED_FILE = "000_e6037c9820938bc1.txt"
TITLE = "Matsuoka 1995 — grasp learning: hardness, slip and grasp choice"

PAPER: dict[str, float] = {
    "slip_mean_output_with_slip": 0.9863,
    "slip_mean_output_without_slip": 0.0003,
    "optimal_grasp_rate_after_15": 0.975,
    "new_object_experiments": 10,
    "new_object_epochs": 500,
    "new_object_retrain_s_at_most": 60.0,
    "slip_best_learning_rate": 1.01,
    "slip_best_hidden": 6,
    "hardness_neurons": 6,
    "rpn_iterations": 15,
}
"""The seed's numbers (section 2)."""

OPTIMAL_RATE = PAPER["optimal_grasp_rate_after_15"]
"""The 97.5 % of section 2.3.1: the level the learners' curves are counted to."""

CLAIMS: tuple[Claim, ...] = (
    Claim(
        "slip_mean_output_with_slip",
        "slip network: mean output with slip",
        f"{PAPER['slip_mean_output_with_slip']}",
        PAPER["slip_mean_output_with_slip"],
        "near",
        tol=0.01,
    ),
    Claim(
        "slip_mean_output_without_slip",
        "slip network: mean output without slip",
        f"{PAPER['slip_mean_output_without_slip']}",
        PAPER["slip_mean_output_without_slip"],
        "near",
        tol=0.01,
        higher_is_better=False,
    ),
    Claim("slip_accuracy", "slip detection accuracy", "not stated"),
    Claim(
        "slip_converged_epoch",
        f"slip network reaches its SSE target (6–6–6–1, η = "
        f"{PAPER['slip_best_learning_rate']}): epoch",
        "yes",
        fmt="{:.0f}",
    ),
    Claim(
        "optimal_grasp_rate_after_15",
        "optimal (least-force, holding) grasp chosen after 15 iterations",
        f"{OPTIMAL_RATE}",
        OPTIMAL_RATE,
        "near",
    ),
    Claim(
        "classes_where_reward_ranks_optimal_first",
        "classes where r ranks the least-force holding grasp first",
        "—",
        fmt="{:.0f}",
    ),
    Claim(
        "success_grasp_rate_after_15",
        "a successful grasp (no slip, no crush) chosen after 15",
        "—",
    ),
    Claim(
        "no_slip_grasp_rate_after_15",
        "a non-slipping grasp chosen after 15 (what r rewards)",
        "—",
    ),
    Claim(
        "rpn_boltzmann_no_slip_rate_after_15",
        "a non-slipping grasp chosen after 15, Boltzmann selector (beyond)",
        "—",
    ),
    Claim(
        "new_object_experiments",
        "new object: experiments to relearn",
        f"≈ {PAPER['new_object_experiments']}",
        PAPER["new_object_experiments"],
        "at_most",
        fmt="{:.0f}",
    ),
    Claim(
        "new_object_epochs",
        "new object: retraining epochs",
        f"{PAPER['new_object_epochs']}",
        fmt="{:.0f}",
    ),
    Claim(
        "new_object_retrain_s",
        "new object: retraining time",
        f"< {PAPER['new_object_retrain_s_at_most']:g} s",
        PAPER["new_object_retrain_s_at_most"],
        "at_most",
        fmt="{:.2f} s",
    ),
    Claim(
        "hardness_test_distance_over_spacing",
        "test objects fall close to trained neurons (distance / neuron spacing)",
        "qualitative",
    ),
)
"""The ours-vs-paper rows, in the order of the seed's sections."""

CAPTIONS = {
    "fig3_hardness": "Figure 3: curling features and the competitive layer's hardness classes.",
    "fig4_slip_training": "Figure 4: slip network training for several learning rates.",
    "fig7_rpn_weights": "Figure 7: RPN merits of the 8 grasp actions over iterations.",
    "learners": "RPN vs contextual bandits (beyond the paper).",
}


def paper_results() -> dict[str, float]:
    """The seed's numbers as the ``paper_<key>`` entries of results.json."""
    return {f"paper_{key}": value for key, value in PAPER.items()}


def ours_vs_paper_markdown(results: dict[str, Any]) -> str:
    """The rows of ``CLAIMS`` for one run as a Markdown table (``ours_vs_paper.md``)."""
    return rows_markdown(rows(results, CLAIMS))
