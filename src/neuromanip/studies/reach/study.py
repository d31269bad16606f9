"""Reaching study I, the entry point: train every arm of a ``ReachStudyConfig`` until its
networks pass the validation test (``ReachTraining`` per arm), resumable.

Run folder ``DIR``::

    config.json                the ReachStudyConfig
    n{n}_w{width}_s{seed}/     one ReachTraining run folder per arm (see training.py)
    results.json               the flat numbers of every arm (``reach_n{n}_...``)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from neuromanip.run_folder import Progress, RunFolder
from neuromanip.studies.reach.config import ReachStudyConfig


def train_arm(
    config: ReachStudyConfig,
    n_joints: int,
    folder: str | Path,
    *,
    checkpoint_every_s: float = 30.0,
) -> dict[str, Any]:
    """Train (or resume, or reuse) one arm's networks in ``folder``; its results."""
    from neuromanip.studies.reach.training import ReachTraining

    training = ReachTraining(
        config.arm_config(n_joints),
        config.dqn_config(),
        folder,
        resume=True,
        checkpoint_every_s=checkpoint_every_s,
        transfer_episodes=config.transfer_episodes,
    )
    return training.run()


def arm_numbers(n_joints: int, r: dict[str, Any]) -> dict[str, Any]:
    """The flat headline numbers of one arm's results ``r`` (``reach_n{n}_...``)."""
    key = f"reach_n{n_joints}"
    return {
        f"{key}_validated_fraction": r["validated_fraction"],
        f"{key}_successes_min": min(r["successes"]),
        f"{key}_mean_episodes_to_validate": r["mean_episodes_to_validate"],
        f"{key}_confirmed_fraction": r["confirmed_fraction"],
        f"{key}_mean_episodes_to_confirm": r["mean_episodes_to_confirm"],
        f"{key}_confirmation_successes_min": min(
            (c for c in r["confirmation_successes"] if c is not None), default=None
        ),
        f"{key}_wall_s": r["wall_s"],
        f"{key}_mujoco_success_rate": r.get("mujoco_success_rate_mean"),
        f"{key}_fast_success_rate": r.get("fast_success_rate_mean"),
    }


def run(
    config: ReachStudyConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: Progress | None = None,
    checkpoint_every_s: float = 30.0,
) -> dict[str, Any]:
    """Train every arm of ``config`` to validation in ``out``; write and return the
    results (the flat numbers of every arm)."""
    say = progress or (lambda _line: None)
    folder = RunFolder(out, config, resume=resume, what="reaching study")
    results: dict[str, Any] = {
        "joints": list(config.joints),
        "width": config.width,
        "networks": config.networks,
    }
    for n in config.joints:
        arm_dir = folder.path / config.arm_folder(n)
        say(f"{n}-joint arm: training {config.networks} network(s) in {arm_dir}")
        r = train_arm(config, n, arm_dir, checkpoint_every_s=checkpoint_every_s)
        say(f"{n}-joint arm: validated {sum(r['validated'])}/{r['networks']}")
        results.update(arm_numbers(n, r))
    return folder.write_results(results)
