"""The paper's side of reaching study II (seed 001, §4-5), once, as data: the numbers the
study writes beside its own (``PAPER``), the report's claims and figure captions, and the
rows of the reduction steps and the τ sweep. Imports nothing heavy."""

from __future__ import annotations

from typing import Any

from neuromanip.claims import Claim, Row

PAPER_TAU = 0.2
PAPER_STEPS = 3
PAPER_NETWORKS = 20
PAPER_SAMPLE_EPISODES = 300  # m of the reduction's sample (§5)
PAPER_ANALYSIS_EPISODES = 500  # m of the Figure 2/3 analysis
#: Figure 4B: neurons per layer of the 512-wide networks after three steps at τ = 0.2.
PAPER_PRUNED_SHAPE_512 = (51.6, 21.0, 15.9, 12.6, 10.2, 16.7)
PAPER_INITIAL_TOTAL_NEURONS_48 = 323
PAPER_INITIAL_TOTAL_NEURONS_48_NOTE = (
    "The seed gives 'initial size of all networks: 323 neurons' for the tau sweep of "
    "48-wide networks on the 3-joint arm. Six hidden layers of 48 hold 288 hidden "
    "neurons (our initial_total_neurons); with the 8 inputs of Eq. 1 and the 3n = 9 "
    "outputs the network has 305. 323 = 8 + 288 + 27 matches a count that includes the "
    "inputs and a 3^3 = 27-way joint-action output layer, which the seed's stated 3n "
    "outputs contradict; this reading is our inference, the seed does not say. So 323 "
    "is not comparable with our hidden-neuron totals; compare initial_total_neurons_with_io "
    "(inputs + hidden + outputs) instead."
)

#: The paper's numbers as the study writes them into results.json.
PAPER: dict[str, Any] = {
    "paper_tau": PAPER_TAU,
    "paper_pruned_shape_512": list(PAPER_PRUNED_SHAPE_512),
    "paper_pruned_total_512": round(sum(PAPER_PRUNED_SHAPE_512), 1),
    "paper_initial_total_neurons_48": PAPER_INITIAL_TOTAL_NEURONS_48,
    "paper_initial_total_neurons_48_note": PAPER_INITIAL_TOTAL_NEURONS_48_NOTE,
    "paper_networks": PAPER_NETWORKS,
    "paper_sample_episodes": PAPER_SAMPLE_EPISODES,
    "paper_analysis_episodes": PAPER_ANALYSIS_EPISODES,
}

TITLE = "Feldotto et al. 2022 — reaching study II: activation distances, pruning by merging"
CLAIMS: tuple[Claim, ...] = (
    Claim("initial_total_neurons", "hidden neurons before pruning", "6 × width", fmt="{:.0f}"),
    Claim(
        "final_total_neurons",
        f"hidden neurons after the reduction steps (τ = {PAPER_TAU})",
        "48-wide: not given; 512-wide → 128 (Fig. 4B)",
        fmt="{:.1f}",
    ),
    Claim(
        "final_validated",
        "pruned networks pass validation again",
        "yes (all)",
        1.0,
        "at_least",
        fmt="{:.0f}",
    ),
    Claim(
        "layers_removed",
        "hidden layers removable while passing (beyond the paper)",
        "— (future work)",
        fmt="{:.1f}",
    ),
)
CAPTIONS: dict[str, str] = {
    "fig2_distance_densities": "Figure 2: Eq. 2 distance densities, random/trained/pruned.",
    "fig3_cluster_dendrograms": "Figure 3: per-layer cluster trees (Eq. 3) and the τ cut.",
    "fig4a_tau_sweep": "Figure 4A: network size, accuracy and retraining against τ.",
    "fig4b_reduction_steps": "Figure 4B: neurons per layer over the reduction steps.",
}


def step_rows(results: dict[str, Any]) -> list[Row]:
    """One row per reduction step (neurons per layer, accuracy before retraining) and
    per τ of the sweep."""
    out = []
    for k, step in enumerate(results.get("steps", []), start=1):
        layers = " ".join(f"{v:.1f}" for v in step.get("neurons_per_layer", []))
        accuracy = step.get("accuracy_after_reduction")
        episodes = step.get("episodes_to_revalidate")
        ours = f"[{layers}]; accuracy before retraining " + (
            "–" if accuracy is None else f"{accuracy:.2f}"
        )
        ours += "; retrained " + ("–" if episodes is None else f"{episodes:.0f} episodes")
        out.append(Row(f"step {k}: neurons per layer", "shrinks per step (Fig. 4B)", ours))
    for row in results.get("sweep", []):
        tau = row.get("tau")
        total = row.get("total_neurons")
        change = row.get("accuracy_change")
        if tau is None or total is None:
            continue
        paper = "only silent neurons, no loss" if tau == 0 else "smaller, more retraining"
        ours = f"{total:.1f} neurons; accuracy change " + (
            "–" if change is None else f"{change:+.2f}"
        )
        out.append(Row(f"τ sweep: τ = {tau:.2f}", paper, ours))
    return out
