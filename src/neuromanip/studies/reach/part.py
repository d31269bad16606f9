"""The reaching study I part of ``neuromanip reproduce``: networks on 2-, 3- and 4-joint
arms trained to the paper's validation test, then tried on the MuJoCo arm.

Its folder: ``DIR/reach/n{n}_w{width}_s{seed}/``, one ``ReachTraining`` run folder per
arm (the pieces run side by side through the executor); prune and project read them."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import Figure, PartReport, StudyPart
from neuromanip.config import SCALES as SCALE_NAMES
from neuromanip.config import at_scale, to_jsonable
from neuromanip.studies.reach.claims import (
    CAPTIONS,
    CLAIMS,
    SEED_FILE,
    TITLE,
    arm_figure,
    reach_rows,
)
from neuromanip.studies.reach.config import ReachStudyConfig

# Single-core seconds on this project's 2-core reference machine (three arms).
ESTIMATES_S = {"quick": 460.0, "paper": 20 * 3 * 250.0, "smoke": 10.0}
NEEDS: tuple[str, ...] = ()


def config_for(scale: str) -> ReachStudyConfig:
    """The study configuration of ``scale`` (``ReachStudyConfig.smoke/quick/paper``)."""
    return at_scale(ReachStudyConfig, scale)


def _scale_view(config: ReachStudyConfig) -> dict[str, Any]:
    return {
        "joints": config.joints,
        "width": config.width,
        "networks": config.networks,
        "transfer_episodes": config.transfer_episodes,
        "arm": dict(config.arm_overrides),
        "dqn": dict(config.dqn_overrides),
    }


#: Each scale's settings as plain values (the pieces' arguments), read by older callers.
SCALES: dict[str, dict[str, Any]] = {s: _scale_view(config_for(s)) for s in SCALE_NAMES}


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
    from neuromanip.studies.reach.study import train_arm

    config = ReachStudyConfig(
        joints=(n_joints,),
        width=width,
        networks=networks,
        seed=seed,
        transfer_episodes=transfer_episodes,
        arm_overrides=tuple(arm_overrides.items()),
        dqn_overrides=tuple(dqn_overrides.items()),
    )
    return train_arm(config, n_joints, out_dir)


def piece_dir(out: Path, n_joints: int, width: int, seed: int) -> Path:
    """Run folder of one arm's training."""
    return out / f"n{n_joints}_w{width}_s{seed}"


def run_part(out: Path, scale: str, executor: Any) -> PartReport:
    """Train every arm of the scale through ``executor``; the part's report."""
    from neuromanip.studies.reach.study import arm_numbers

    config = config_for(scale)
    start = time.perf_counter()
    pieces: list[dict[str, Any]] = [
        {
            "n_joints": n,
            "width": config.width,
            "networks": config.networks,
            "seed": config.seed,
            "out_dir": str(out / config.arm_folder(n)),
            "transfer_episodes": config.transfer_episodes,
            "arm_overrides": dict(config.arm_overrides),
            "dqn_overrides": dict(config.dqn_overrides),
        }
        for n in config.joints
    ]
    outputs = executor.map(train_piece, pieces)
    results: dict[str, Any] = {}
    source: dict[str, Any] = {"width": config.width, "arms": {}}
    figures: list[Figure] = []
    for piece, r in zip(pieces, outputs, strict=True):
        n = piece["n_joints"]
        results.update(arm_numbers(n, r))
        source["arms"][str(n)] = r
        figures.append(arm_figure(Path(piece["out_dir"]), n, config.width, r))
    return PartReport(
        name="reach",
        title=TITLE,
        seed=SEED_FILE,
        sample_sizes=(
            f"{config.networks} network(s) per arm, 300 validation episodes, "
            f"{config.transfer_episodes} MuJoCo transfer episodes per network"
        ),
        wall_s=time.perf_counter() - start,
        rows=PART.rows(source),
        figures=figures,
        config={"scale": scale, "study": to_jsonable(config)},
        results=results,
        source=source,
    )


def resolved_config(scale: str) -> dict[str, Any]:
    """Every knob the part runs with at ``scale``: the study config and, per arm, the
    resolved ``ArmConfig`` and ``DQNConfig`` (so a changed default reruns the part)."""
    config = config_for(scale)
    return to_jsonable(
        {
            "study": config,
            "arms": {
                str(n): {"arm": config.arm_config(n), "dqn": config.dqn_config()}
                for n in config.joints
            },
        }
    )


PART = StudyPart(
    name="reach",
    title=TITLE,
    seed=SEED_FILE,
    claims=CLAIMS,
    captions=CAPTIONS,
    estimates_s=ESTIMATES_S,
    needs=NEEDS,
    runner=run_part,
    configure=resolved_config,
    extra_rows=reach_rows,
)
