"""The reaching study I part of ``neuromanip reproduce``: networks on 2-, 3- and 4-joint
arms trained to the paper's validation test, then tried on the MuJoCo arm."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from neuromanip.claims import Figure, PartReport, Row
from neuromanip.rl.dqn import DQNConfig
from neuromanip.sim.planar_arm import ArmConfig

SEED_FILE = "001_c794cfec99105def.txt"
TITLE = "Feldotto et al. 2022 — reaching study I: DQN to the validation test"

# Single-core seconds on this project's 2-core reference machine (three arms).
ESTIMATES_S = {"quick": 460.0, "paper": 20 * 3 * 250.0, "smoke": 10.0}

SCALES: dict[str, dict[str, Any]] = {
    "quick": {"joints": (2, 3, 4), "width": 48, "networks": 1, "transfer_episodes": 100},
    "paper": {"joints": (2, 3, 4), "width": 48, "networks": 20, "transfer_episodes": 300},
    # seconds-long run through every code path (tests, smoke checks); not a result
    "smoke": {
        "joints": (2, 3),
        "width": 16,
        "networks": 1,
        "transfer_episodes": 2,
        "arm": {"max_steps": 20},
        "dqn": {"envs_per_network": 4, "batch_size": 16, "budget_episodes": 16},
    },
}


def train_piece(
    n_joints: int,
    width: int,
    networks: int,
    seed: int,
    out_dir: str,
    transfer_episodes: int,
    arm_overrides: dict[str, Any],
    dqn_overrides: dict[str, Any],
) -> dict[str, Any]:
    """Train (or resume, or reuse) one arm's networks; returns its results.json content."""
    from neuromanip.studies.reach.training import ReachTraining

    arm = ArmConfig(n_joints=n_joints, **arm_overrides)
    dqn = DQNConfig(width=width, networks=networks, seed=seed, **dqn_overrides)
    training = ReachTraining(arm, dqn, out_dir, resume=True, transfer_episodes=transfer_episodes)
    return training.run()


def piece_dir(out: Path, n_joints: int, width: int, seed: int) -> Path:
    """Run folder of one arm's training."""
    return out / f"n{n_joints}_w{width}_s{seed}"


def run(out: Path, scale: str, executor: Any, seed: int = 0) -> PartReport:
    """Train every arm of the scale through ``executor``; the part's report."""
    import time

    s = SCALES[scale]
    start = time.perf_counter()
    pieces = [
        {
            "n_joints": n,
            "width": s["width"],
            "networks": s["networks"],
            "seed": seed,
            "out_dir": str(piece_dir(out, n, s["width"], seed)),
            "transfer_episodes": s["transfer_episodes"],
            "arm_overrides": s.get("arm", {}),
            "dqn_overrides": s.get("dqn", {}),
        }
        for n in s["joints"]
    ]
    outputs = executor.map(train_piece, pieces)
    results: dict[str, Any] = {}
    rows: list[Row] = []
    figures: list[Figure] = []
    for n, r in zip(s["joints"], outputs, strict=True):
        key = f"reach_n{n}"
        passed = sum(r["validated"])
        results.update(
            {
                f"{key}_validated_fraction": r["validated_fraction"],
                f"{key}_successes_min": min(r["successes"]),
                f"{key}_mean_episodes_to_validate": r["mean_episodes_to_validate"],
                f"{key}_wall_s": r["wall_s"],
                f"{key}_mujoco_success_rate": r.get("mujoco_success_rate_mean"),
                f"{key}_fast_success_rate": r.get("fast_success_rate_mean"),
            }
        )
        tests = [t for t in r["test_successes"] if t is not None]
        rows.append(
            Row(
                f"{n}-joint arm, width {s['width']}: networks passing validation (≥ 279/300)",
                "all presented networks pass",
                f"{passed}/{r['networks']} (validation {min(r['successes'])}/300, "
                f"held-out {min(tests) if tests else '–'}/300)",
                "meets" if passed == r["networks"] else "misses",
            )
        )
        if r["mean_episodes_to_validate"] is not None:
            rows.append(
                Row(
                    f"{n}-joint arm: training duration (episodes to pass)",
                    "not stated as a number for this setting",
                    f"{r['mean_episodes_to_validate']:.0f} episodes, {r['wall_s']:.0f} s",
                )
            )
        if "mujoco_success_rate_mean" in r:
            rows.append(
                Row(
                    f"{n}-joint arm: policy transferred to the dynamic (MuJoCo) arm",
                    "exemplary behaviours transferred (qualitative)",
                    f"success {r['mujoco_success_rate_mean']:.2f} on MuJoCo vs "
                    f"{r['fast_success_rate_mean']:.2f} on the fast arm, same goals",
                )
            )
        figures.append(
            Figure(
                Path(pieces[len(figures)]["out_dir"]) / "figures" / "learning_curve.png",
                f"Validation accuracy during training, {n}-joint arm "
                f"({r['networks']} network(s), width {s['width']}).",
            )
        )
    return PartReport(
        name="reach",
        title=TITLE,
        seed=SEED_FILE,
        sample_sizes=(
            f"{s['networks']} network(s) per arm, 300 validation episodes, "
            f"{s['transfer_episodes']} MuJoCo transfer episodes per network"
        ),
        wall_s=time.perf_counter() - start,
        rows=rows,
        figures=figures,
        config={"scale": s, "seed": seed},
        results=results,
    )
