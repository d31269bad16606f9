"""The paper's numbers of the grasp study (seed 000, Matsuoka 1995, section 2), once.

``PAPER`` holds the seed's values; the study writes each into results.json as
``paper_<key>``, ``CLAIMS`` turns them into the ours-vs-paper rows of both the
``reproduce`` report and the run's own ``ours_vs_paper.md``, and the figures and the
command line read them from here. (The slip network's SSE target, 0.006, is typed once
as the network's own default, ``nets.config.TARGET_SSE``.) Light: no torch.
"""

from __future__ import annotations

from typing import Any

from neuromanip.claims import Claim, rows, rows_markdown
from neuromanip.nets.config import TARGET_SSE

SEED_FILE = "000_e6037c9820938bc1.txt"
TITLE = "Matsuoka 1995 — grasp learning: hardness, slip and grasp choice"

PAPER: dict[str, float] = {
    "slip_mean_output_with_slip": 0.9863,
    "slip_mean_output_without_slip": 0.0003,
    "optimal_grasp_rate_after_15": 0.975,
    "new_object_experiments": 10,
    "new_object_epochs": 500,
    "new_object_retrain_s_at_most": 60.0,  # "all of which": the curls and the retraining
    "slip_best_learning_rate": 1.01,
    "slip_best_hidden": 6,
    "hardness_neurons": 6,
    "rpn_iterations": 15,
    "slip_target_sse": TARGET_SSE,  # typed once, as the network's default
}
"""The seed's numbers (section 2)."""

OPTIMAL_RATE = PAPER["optimal_grasp_rate_after_15"]
"""The 97.5 % of section 2.3.1: the level the learners' curves are counted to."""
ONE_TRIAL = 0.025
"""97.5 % is 39 of 40 trials: one trial of 40 is the resolution of the paper's number."""

CLAIMS: tuple[Claim, ...] = (
    Claim(
        "slip_sse_training_trials",
        "slip network on the shear rows: SSE on its training trials",
        f"{PAPER['slip_target_sse']}",
        PAPER["slip_target_sse"],
        "at_most",
    ),
    Claim(
        "slip_sse_training_trials_floor",
        "the least SSE any detector of those inputs reaches on those trials",
        "—",
    ),
    Claim(
        "slip_mean_output_with_slip",
        "slip network on the shear rows: mean output with slip (test objects)",
        f"{PAPER['slip_mean_output_with_slip']}",
        PAPER["slip_mean_output_with_slip"],
        "at_least",
    ),
    Claim(
        "slip_mean_output_without_slip",
        "slip network on the shear rows: mean output without slip (test objects)",
        f"{PAPER['slip_mean_output_without_slip']}",
        PAPER["slip_mean_output_without_slip"],
        "at_most",
    ),
    Claim(
        "slip_mean_output_with_slip_majority_labels",
        "the same network trained on majority labels: mean output with slip",
        f"{PAPER['slip_mean_output_with_slip']}",
        PAPER["slip_mean_output_with_slip"],
        "at_least",
    ),
    Claim(
        "slip_mean_output_without_slip_majority_labels",
        "the same network trained on majority labels: mean output without slip",
        f"{PAPER['slip_mean_output_without_slip']}",
        PAPER["slip_mean_output_without_slip"],
        "at_most",
    ),
    Claim(
        "slip_ambiguous_trial_fraction",
        "training trials whose shear-row inputs occur more often with the other label",
        "—",
    ),
    Claim(
        "slip_ambiguous_trial_fraction_single_row",
        "the same with one reading per finger (the layout before the rows)",
        "—",
    ),
    Claim(
        "slip_mean_output_with_slip_single_row",
        "one reading per finger (the S(x) of the grasping loop): mean output with slip",
        f"{PAPER['slip_mean_output_with_slip']}",
        PAPER["slip_mean_output_with_slip"],
        "at_least",
    ),
    Claim(
        "slip_mean_output_without_slip_single_row",
        "one reading per finger: mean output without slip",
        f"{PAPER['slip_mean_output_without_slip']}",
        PAPER["slip_mean_output_without_slip"],
        "at_most",
    ),
    Claim("slip_accuracy", "slip detection accuracy, one reading per finger", "not stated"),
    Claim("slip_shear_accuracy", "slip detection accuracy, shear rows", "not stated"),
    Claim(
        "slip_shear_converged_epoch",
        "shear rows: the network reaches SSE 0.006 on its patterns' mean labels: epoch",
        "yes",
        fmt="{:.0f}",
    ),
    Claim(
        "slip_converged_epoch",
        f"one reading per finger: the network reaches its SSE target (6–6–6–1, η = "
        f"{PAPER['slip_best_learning_rate']}): epoch",
        "yes",
        fmt="{:.0f}",
    ),
    Claim(
        "paper_optimum_rate_after_15",
        "the grasp r ranks best (the paper's optimum) chosen after 15 iterations "
        "(selector chosen on tuning runs)",
        f"{OPTIMAL_RATE}",
        OPTIMAL_RATE,
        "near",
        tol=ONE_TRIAL,
    ),
    Claim(
        "non_slipping_rate_after_15",
        "beside it: a non-slipping grasp chosen after 15",
        "—",
    ),
    Claim(
        "paper_optimum_rate_after_15_proportional",
        "the paper's optimum after 15, proportional selector P = M / Σ M",
        "—",
    ),
    Claim(
        "paper_optimum_rate_after_15_boltzmann",
        "the paper's optimum after 15, Boltzmann selector",
        "—",
    ),
    Claim(
        "success_grasp_rate_after_15",
        "a successful grasp (no slip, no crush) chosen after 15",
        "—",
    ),
    Claim(
        "multilayer_paper_optimum_rate_after_15",
        "multiple-hidden-layer RPN (Fig. 6): the paper's optimum after 15 (design, η, β on "
        "its own tuning runs)",
        "not measured (the seed chose the classified RPN)",
    ),
    Claim(
        "multilayer_minus_classified_paper_optimum_rate",
        "beyond: multiple-hidden-layer minus classified RPN, the paper's optimum after 15",
        "— (ours ≥ −0.05)",
    ),
    Claim(
        "multilayer_seed_literal_paper_optimum_rate_after_15",
        "the seed-literal multiple-hidden-layer RPN (sigmoid layers, ½ (RC − M)², RC unclipped)",
        "—",
    ),
    Claim(
        "classified_clipped_paper_optimum_rate_after_15",
        "control: the classified RPN with RC clipped to [0, 1] like the multilayer RPN",
        "—",
    ),
    Claim(
        "multilayer_new_class_iterations",
        "new hardness class, multilayer RPN (weights kept): grasps to 97.5 % of the paper's "
        "optimum (median)",
        "“only synaptic weight adjustment”; time “varies … depending on the newly given object”",
        fmt="{:.1f}",
    ),
    Claim(
        "classified_new_class_iterations",
        "new hardness class, classified RPN (a fresh set: restart): grasps to 97.5 % (median)",
        "“start from scratch”",
        fmt="{:.1f}",
    ),
    Claim(
        "classified_clipped_new_class_iterations",
        "the same, the control's restart",
        "—",
        fmt="{:.1f}",
    ),
    Claim(
        "multilayer_new_class_mirrored_iterations",
        "new class with its actions mirrored (what the other classes taught misleads): "
        "multilayer RPN",
        "—",
        fmt="{:.1f}",
    ),
    Claim(
        "classified_new_class_mirrored_iterations",
        "the same, classified RPN's restart",
        "—",
        fmt="{:.1f}",
    ),
    Claim(
        "strict_optimum_rate_after_15",
        "beyond the paper: the least-force holding grasp (our stricter goal) after 15, reward r",
        f"— (ours ≥ {OPTIMAL_RATE})",
        OPTIMAL_RATE,
        "at_least",
    ),
    Claim(
        "reward_classes_ranking_strict_first",
        "classes where the expected r ranks the least-force holding grasp first",
        "—",
        fmt="{:.0f}",
    ),
    Claim(
        "strict_optimum_rate_after_15_grip_reward",
        "beyond: the least-force holding grasp after 15, reward r − λ · grip reading",
        f"— (ours ≥ {OPTIMAL_RATE})",
        OPTIMAL_RATE,
        "at_least",
    ),
    Claim(
        "grip_reward_classes_ranking_strict_first",
        "classes where the expected r − λ · grip reading ranks it first (best λ scanned)",
        "—",
        fmt="{:.0f}",
    ),
    Claim(
        "strict_optimum_rate_after_15_vision_grip_reward",
        "beyond: the same, reward from the camera's slip label − λ · grip reading",
        f"— (ours ≥ {OPTIMAL_RATE})",
        OPTIMAL_RATE,
        "at_least",
    ),
    Claim(
        "vision_grip_reward_classes_ranking_strict_first",
        "classes where that reward ranks it first (best λ scanned)",
        "—",
        fmt="{:.0f}",
    ),
    Claim(
        "new_object_experiments",
        "new object: curls until its neuron settles",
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
        "new_object_total_s",
        "new object: those curls (simulated, 8 s each) + the retraining",
        f"< {PAPER['new_object_retrain_s_at_most']:g} s",
        PAPER["new_object_retrain_s_at_most"],
        "at_most",
        fmt="{:.1f} s",
    ),
    Claim(
        "new_object_retrain_s",
        "new object: the 500 retraining epochs alone (wall clock)",
        "—",
        fmt="{:.2f} s",
    ),
    Claim(
        "hardness_test_distance_over_spacing",
        "test objects fall close to trained neurons (distance / neuron spacing)",
        "qualitative",
    ),
)
"""The ours-vs-paper rows, in the order of the seed's sections. The paper's own goals are
marked against its numbers; ours ("beyond") against a goal of our own, said so."""

CAPTIONS = {
    "fig3_hardness": "Figure 3: curling features and the competitive layer's hardness classes.",
    "fig4_slip_training": "Figure 4: slip network training for several learning rates.",
    "shear_rows": "Shear rows across the slip direction: each row's share of a finger's "
    "load as the object falls, and the training trials per input pattern.",
    "fig7_rpn_weights": "Figure 7: RPN merits of the 8 grasp actions over iterations.",
    "learners": "RPN vs contextual bandits (beyond the paper).",
}


def paper_results() -> dict[str, float]:
    """The seed's numbers as the ``paper_<key>`` entries of results.json."""
    return {f"paper_{key}": value for key, value in PAPER.items()}


def ours_vs_paper_markdown(results: dict[str, Any]) -> str:
    """The rows of ``CLAIMS`` for one run as a Markdown table (``ours_vs_paper.md``)."""
    return rows_markdown(rows(results, CLAIMS))
