"""``neuromanip reach train|prune|project``: the reaching studies of seed 001.

Only typer, ``neuromanip.cli.common`` and the light configuration modules are imported
here; the studies (torch, SciPy, matplotlib) are imported when a command runs.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from neuromanip.cli.common import ScaleChoice, command_app
from neuromanip.cli.reach_project import register as register_project
from neuromanip.cli.reach_prune import register as register_prune
from neuromanip.config import at_scale, doc_of
from neuromanip.rl.config import DQNConfig
from neuromanip.rl.ppo_config import PPOConfig
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.reach.config import ReachStudyConfig

app = command_app(
    help="Reaching studies (Feldotto et al. 2022): train, prune, project.",
    no_args_is_help=True,
)

SCALE_HELP_TRAIN = (
    "start from the arm's settings in `reproduce --scale` (width, networks, transfer "
    "episodes, overrides; smoke|quick|paper); the options given override them "
    "(default: width 48, one network)"
)


def _help(cls: type, name: str, default: Any = None) -> str:
    text = doc_of(cls, name)
    return text if default is None else f"{text} (default: {default}, or the --scale's)"


def _progress_callback(console_progress: Any, task: Any) -> Callable[[Any], None]:
    def update(training: Any) -> None:
        done = sum(training.counts(r) for r in training.records)
        best = max(r.best_successes for r in training.records)
        console_progress.update(
            task,
            completed=training.episodes_per_network,
            description=f"passed {done}/{len(training.records)}, best {best}/300",
        )

    return update


class LearnerChoice(enum.StrEnum):
    """The learners of ``reach train``."""

    dqn = "dqn"
    ppo = "ppo"


LEARNER_HELP = (
    "dqn: the paper's DQN (DQNConfig); ppo: batched PPO over many arms per network, the "
    "paper's network as actor (PPOConfig, beyond the paper); --set reaches either's knobs"
)


def train_configs(
    scale: ScaleChoice | None,
    joints: int,
    given: dict[str, Any],
    learner: LearnerChoice = LearnerChoice.dqn,
) -> tuple[ArmConfig, DQNConfig | PPOConfig, int]:
    """The arm, learner configuration and transfer episodes of ``reach train``: the
    scale's (or the defaults) with the options ``given`` (None: not given). The scale's
    DQN overrides apply to the DQN only."""
    base = at_scale(ReachStudyConfig, scale.value) if scale is not None else ReachStudyConfig()
    given = dict(given)
    fields: dict[str, Any] = {"width": base.width, "networks": base.networks, "seed": base.seed}
    if learner is LearnerChoice.dqn:
        fields.update(dict(base.dqn_overrides))
    transfer = given.pop("transfer_episodes", None)
    fields.update({k: v for k, v in given.items() if v is not None})
    arm = ArmConfig(n_joints=joints, **dict(base.arm_overrides))
    config = PPOConfig(**fields) if learner is LearnerChoice.ppo else DQNConfig(**fields)
    return arm, config, base.transfer_episodes if transfer is None else transfer


@app.command("train", short_help="Train networks on the planar arm until they pass validation.")
def reach_train(
    out: Annotated[Path, typer.Option(help="run folder to write (config, metrics, results)")],
    joints: Annotated[int, typer.Option(help=doc_of(ArmConfig, "n_joints"))] = 3,
    learner: Annotated[LearnerChoice, typer.Option(help=LEARNER_HELP)] = LearnerChoice.dqn,
    scale: Annotated[ScaleChoice | None, typer.Option(help=SCALE_HELP_TRAIN)] = None,
    width: Annotated[int | None, typer.Option(help=_help(DQNConfig, "width", 48))] = None,
    networks: Annotated[int | None, typer.Option(help=_help(DQNConfig, "networks", 1))] = None,
    seed: Annotated[int | None, typer.Option(help=_help(DQNConfig, "seed", 0))] = None,
    budget_episodes: Annotated[
        int | None,
        typer.Option(help=_help(DQNConfig, "budget_episodes", DQNConfig.budget_episodes)),
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="continue the run in --out from its last checkpoint")
    ] = False,
    force: Annotated[bool, typer.Option(help="overwrite a run in --out")] = False,
    checkpoint_every_s: Annotated[
        float, typer.Option(help="wall seconds between checkpoints")
    ] = 30.0,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="override any ArmConfig or DQNConfig (PPOConfig with --learner ppo) field, "
            "KEY=VALUE (repeatable), e.g. --set gamma=0.9",
        ),
    ] = None,
    transfer_episodes: Annotated[
        int | None,
        typer.Option(
            help=_help(ReachStudyConfig, "transfer_episodes", ReachStudyConfig.transfer_episodes)
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option(help="no progress bar")] = False,
    device: Annotated[
        str | None, typer.Option(help=f"{doc_of(DQNConfig, 'device')} (default: cpu)")
    ] = None,
) -> None:
    """Train networks (the paper's DQN, or batched PPO) on the planar arm until they pass
    the validation test."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from neuromanip.cli.common import parse_sets, user_errors
    from neuromanip.studies.reach.training import ReachTraining

    with user_errors():
        given = {
            "width": width,
            "networks": networks,
            "seed": seed,
            "budget_episodes": budget_episodes,
            "transfer_episodes": transfer_episodes,
            "device": device,
        }
        arm, dqn, transfer = train_configs(scale, joints, given, learner)
        arm, dqn = parse_sets(set_ or [], arm, dqn)
        training = ReachTraining(
            arm,
            dqn,
            out,
            resume=resume,
            force=force,
            checkpoint_every_s=checkpoint_every_s,
            transfer_episodes=transfer,
        )
        if quiet:
            results = training.run()
        else:
            columns = (
                TextColumn("{task.description}"),
                BarColumn(),
                TextColumn("{task.completed}/{task.total} episodes"),
                TimeElapsedColumn(),
            )
            with Progress(*columns, transient=False) as bar:
                task = bar.add_task("training", total=dqn.budget_episodes)
                results = training.run(_progress_callback(bar, task))
    transfer_text = ""
    if "mujoco_success_rate_mean" in results:
        transfer_text = f"; MuJoCo transfer success {results['mujoco_success_rate_mean']:.2f}"
    rule = "confirmed" if results["confirm_pass"] else "validated (first pass)"
    typer.echo(
        f"{rule} {sum(results['passed'])}/{results['networks']} networks "
        f"(first pass {sum(results['validated'])}) in {results['wall_s']:.1f} s"
        f"{transfer_text}; results: {out / 'results.json'}"
    )


register_prune(app)
register_project(app)
