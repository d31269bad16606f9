"""The networks of the projection study, per arm: M networks trained and pruned in
``prune_steps`` reduction steps with retraining (``PruneStudy`` in ``DIR/prune/n{n}``,
reused or resumed; layer removal off), and random (Xavier) baselines with the average
pruned widths of that arm (rounded), as many as the arm has networks."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.policy import load_network
from neuromanip.studies.project.config import ProjectConfig
from neuromanip.studies.prune.seeds import derived_seed
from neuromanip.studies.prune.study import PruneStudy

# Purpose codes of derived seeds (distinct from the pruning study's 0-6).
FIT, VAL, RANDOM_NET = 11, 12, 13


@dataclasses.dataclass
class ArmNetworks:
    """The pruned networks of one arm and its random baselines."""

    n_joints: int
    ids: list[int]
    nets: list[MLPEnsemble]
    random: list[MLPEnsemble]
    mean_widths: list[float]
    prune_results: dict[str, Any]


def revalidated_ids(prune_results: Mapping[str, Any]) -> set[int]:
    """The networks that passed validation again after the last reduction step of a
    pruning study's results (none when it has no steps)."""
    steps = prune_results.get("steps") or []
    if not steps:
        return set()
    return {int(r["network"]) for r in steps[-1]["networks"] if r["validated"]}


def prune_folder(out: Path, n_joints: int) -> Path:
    """Run folder of the pruning study of one arm."""
    return out / "prune" / f"n{n_joints}"


def arm_networks(
    out: Path,
    config: ProjectConfig,
    n_joints: int,
    *,
    trained: Path | None = None,
    log: Callable[[str], None] | None = None,
) -> ArmNetworks:
    """Train (or reuse) and prune the networks of one arm; build its random baselines.

    The networks of a mapping are those pruned after the last step (only those that
    passed validation again with ``only_revalidated``)."""
    arm = config.arm_config(n_joints)
    dqn = config.dqn_config(n_joints)
    folder = prune_folder(out, n_joints)
    study = PruneStudy(
        arm,
        dqn,
        config.prune_config(),
        folder,
        resume=True,
        trained=trained,
        log=log,
    )
    results = study.run(figures=False)
    ids = [int(m) for m in results["networks_pruned"]]
    if config.only_revalidated and results.get("steps"):
        ids = [m for m in ids if m in revalidated_ids(results)]
    last = config.prune_steps - 1
    nets = [load_network(folder / "steps" / f"net{m}_step{last}.safetensors")[0] for m in ids]
    widths = results.get("final_neurons_per_layer") or list(dqn.widths)
    mean_widths = [float(w) for w in widths]
    rounded = [max(1, round(w)) for w in mean_widths]
    random = [
        MLPEnsemble(
            arm.obs_dim,
            rounded,
            3 * n_joints,
            seeds=[derived_seed(config.seed, n_joints, RANDOM_NET, r)],
        )
        for r in range(dqn.networks)
    ]
    return ArmNetworks(n_joints, ids, nets, random, mean_widths, results)
