"""The reaching study II part of ``neuromanip reproduce``: activation distances,
clustering and pruning by merging neurons, on the reach part's 3-joint network(s).

Its folder: ``DIR/prune/run/`` is the study's run folder; its ``train/`` adopts the
reach part's finished networks (``DIR/reach/n3_w{width}_s0``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, StudyPart
from neuromanip.config import at_scale, to_jsonable
from neuromanip.studies.prune.claims import CAPTIONS, CLAIMS, TITLE, step_rows
from neuromanip.studies.prune.config import N_JOINTS, PruneConfig, networks_at_scale
from neuromanip.studies.reach.claims import SEED_FILE

NEEDS = ("reach",)
# Single-core seconds on this project's 2-core reference machine.
ESTIMATES_S = {"quick": 150.0, "paper": 20 * 600.0, "smoke": 10.0}


def config_for(scale: str) -> PruneConfig:
    """The pruning configuration of ``scale`` (``PruneConfig.smoke/quick/paper``)."""
    return at_scale(PruneConfig, scale)


def prune_piece(out_dir: str, train_dir: str, scale: str) -> dict[str, Any]:
    """Prune (or resume) the reach part's networks at ``scale``; returns results.json."""
    from neuromanip.studies.prune.study import run

    networks = networks_at_scale(scale)
    out = Path(out_dir)
    # The reach part trained these networks already (transfer tests aside, same config).
    return run(
        config_for(scale),
        out,
        resume=(out / "study.json").exists(),
        arm=networks.arm_config(N_JOINTS),
        dqn=networks.dqn_config(),
        trained=train_dir,
    )


def run_part(out: Path, scale: str, executor: Any) -> PartReport:
    """Prune the reach part's 3-joint network(s) as one piece, in ``out / "run"``."""
    start = time.perf_counter()
    networks = networks_at_scale(scale)
    train_dir = out.parent / "reach" / networks.arm_folder(N_JOINTS)
    piece = {"out_dir": str(out / "run"), "train_dir": str(train_dir), "scale": scale}
    (r,) = executor.map(prune_piece, [piece])
    chosen = len(r.get("networks_pruned") or [])
    config = config_for(scale)
    return PART.report(
        r,
        out / "run" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"{chosen} network(s) of {networks.width} neurons per layer on the "
        f"{N_JOINTS}-joint arm; {config.sample_episodes} sample episodes",
        config={"scale": scale, "prune": to_jsonable(config)},
    )


def resolved_config(scale: str) -> dict[str, Any]:
    """Every knob the part runs with at ``scale``: ``PruneConfig`` and the networks'
    resolved ``ArmConfig`` and ``DQNConfig``."""
    networks = networks_at_scale(scale)
    return to_jsonable(
        {
            "prune": config_for(scale),
            "arm": networks.arm_config(N_JOINTS),
            "dqn": networks.dqn_config(),
        }
    )


PART = StudyPart(
    name="prune",
    title=TITLE,
    seed=SEED_FILE,
    claims=CLAIMS,
    captions=CAPTIONS,
    estimates_s=ESTIMATES_S,
    needs=NEEDS,
    runner=run_part,
    configure=resolved_config,
    extra_rows=step_rows,
)
