"""The reaching study II part of ``neuromanip reproduce``: activation distances,
clustering and pruning by merging neurons, on the reach part's 3-joint network(s)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, Row
from neuromanip.studies.reach import part as reach_part
from neuromanip.claims import Claim, StudyPart

NEEDS = ("reach",)
N_JOINTS = 3
SEED = 0
# Single-core seconds on this project's 2-core reference machine.
ESTIMATES_S = {"quick": 150.0, "paper": 20 * 600.0, "smoke": 10.0}
# PruneConfig fields per scale; the networks are the reach part's (same scale).
SCALES: dict[str, dict[str, Any]] = {
    "quick": {
        "steps": 3,
        "sample_episodes": 300,
        "analysis_episodes": 100,
        "retrain_budget_episodes": 4000,
        "sweep_tau": True,
        "sweep_taus": (0.0, 0.2, 0.4),
        "max_layer_removals": 1,
    },
    "paper": {"sweep_tau": True},
    # seconds-long run through every code path; the smoke networks never pass validation
    "smoke": {
        "steps": 1,
        "sample_episodes": 4,
        "analysis_episodes": 4,
        "retrain_budget_episodes": 8,
        "sweep_tau": True,
        "sweep_taus": (0.0, 0.2),
        "max_layer_removals": 1,
        "include_unvalidated": True,
    },
}
PART = StudyPart(
    name="prune",
    title="Feldotto et al. 2022 — reaching study II: activation distances, pruning by merging",
    seed=reach_part.SEED_FILE,
    claims=(
        Claim("initial_total_neurons", "hidden neurons before pruning", "6 × width", fmt="{:.0f}"),
        Claim(
            "final_total_neurons",
            "hidden neurons after the reduction steps (τ = 0.2)",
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
    ),
    captions={
        "fig2_distance_densities": "Figure 2: Eq. 2 distance densities, random/trained/pruned.",
        "fig3_cluster_dendrograms": "Figure 3: per-layer cluster trees (Eq. 3) and the τ cut.",
        "fig4a_tau_sweep": "Figure 4A: network size, accuracy and retraining against τ.",
        "fig4b_reduction_steps": "Figure 4B: neurons per layer over the reduction steps.",
    },
)


def prune_piece(out_dir: str, train_dir: str, scale: str) -> dict[str, Any]:
    """Prune (or resume) the reach part's networks at ``scale``; returns results.json."""
    from neuromanip.rl.dqn import DQNConfig
    from neuromanip.sim.planar_arm import ArmConfig
    from neuromanip.studies.prune.study import PruneConfig, PruneStudy

    reach = reach_part.SCALES[scale]
    arm = ArmConfig(n_joints=N_JOINTS, **reach.get("arm", {}))
    dqn = DQNConfig(
        width=reach["width"], networks=reach["networks"], seed=SEED, **reach.get("dqn", {})
    )
    out = Path(out_dir)
    # The reach part trained these networks already (transfer tests aside, same config).
    study = PruneStudy(
        arm,
        dqn,
        PruneConfig(**SCALES[scale]),
        out,
        resume=(out / "study.json").exists(),
        trained=train_dir,
    )
    return study.run()


def step_rows(results: dict[str, Any]) -> list[Row]:
    """One row per reduction step: neurons per layer, accuracy before retraining."""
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


def run(out: Path, scale: str, executor: Any) -> PartReport:
    """Prune the reach part's 3-joint network(s) as one piece."""
    start = time.perf_counter()
    s = reach_part.SCALES[scale]
    train_dir = reach_part.piece_dir(out.parent / "reach", N_JOINTS, s["width"], SEED)
    piece = {"out_dir": str(out / "run"), "train_dir": str(train_dir), "scale": scale}
    (r,) = executor.map(prune_piece, [piece])
    chosen = len(r.get("networks_pruned") or [])
    return PART.report(
        r,
        out / "run" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"{chosen} network(s) of {s['width']} neurons per layer on the "
        f"{N_JOINTS}-joint arm; {SCALES[scale].get('sample_episodes', 300)} sample episodes",
        config={"scale": scale, "prune": SCALES[scale]},
        extra_rows=step_rows(r),
    )
