"""``neuromanip reach train|prune|project``: the reaching studies of seed 001."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from neuromanip.cli.common import parse_sets, user_errors
from neuromanip.cli.reach_project import register as register_project
from neuromanip.cli.reach_prune import register as register_prune
from neuromanip.config import doc_of
from neuromanip.rl.dqn import DQNConfig
from neuromanip.sim.planar_arm import ArmConfig

app = typer.Typer(
    help="Reaching studies (Feldotto et al. 2022): train, prune, project.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _help(cls: type, name: str) -> str:
    return doc_of(cls, name)


def _progress_callback(console_progress: Any, task: Any) -> Callable[[Any], None]:
    def update(training: Any) -> None:
        done = sum(r.validated for r in training.records)
        best = max(r.best_successes for r in training.records)
        console_progress.update(
            task,
            completed=training.episodes_per_network,
            description=f"validated {done}/{len(training.records)}, best {best}/300",
        )

    return update


@app.command("train")
def reach_train(
    out: Annotated[Path, typer.Option(help="run folder to write (config, metrics, results)")],
    joints: Annotated[int, typer.Option(help=_help(ArmConfig, "n_joints"))] = 3,
    width: Annotated[int, typer.Option(help=_help(DQNConfig, "width"))] = 48,
    networks: Annotated[int, typer.Option(help=_help(DQNConfig, "networks"))] = 1,
    seed: Annotated[int, typer.Option(help=_help(DQNConfig, "seed"))] = 0,
    budget_episodes: Annotated[
        int, typer.Option(help=_help(DQNConfig, "budget_episodes"))
    ] = DQNConfig.budget_episodes,
    resume: Annotated[
        bool, typer.Option(help="continue the run in --out from its last checkpoint")
    ] = False,
    checkpoint_every_s: Annotated[
        float, typer.Option(help="wall seconds between checkpoints")
    ] = 30.0,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="override any ArmConfig or DQNConfig field, KEY=VALUE (repeatable), "
            "e.g. --set gamma=0.9",
        ),
    ] = None,
    transfer_episodes: Annotated[
        int,
        typer.Option(
            help="episodes per network on the MuJoCo arm after training (0: skip the transfer test)"
        ),
    ] = 100,
    quiet: Annotated[bool, typer.Option(help="no progress bar")] = False,
) -> None:
    """Train DQN networks on the planar arm until they pass the validation test."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from neuromanip.studies.reach.training import ReachTraining

    with user_errors():
        arm = ArmConfig(n_joints=joints)
        dqn = DQNConfig(width=width, networks=networks, seed=seed, budget_episodes=budget_episodes)
        arm, dqn = parse_sets(set_ or [], arm, dqn)
        training = ReachTraining(
            arm,
            dqn,
            out,
            resume=resume,
            checkpoint_every_s=checkpoint_every_s,
            transfer_episodes=transfer_episodes,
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
    transfer = ""
    if "mujoco_success_rate_mean" in results:
        transfer = f"; MuJoCo transfer success {results['mujoco_success_rate_mean']:.2f}"
    typer.echo(
        f"validated {sum(results['validated'])}/{results['networks']} networks "
        f"in {results['wall_s']:.1f} s{transfer}; results: {out / 'results.json'}"
    )


register_prune(app)
register_project(app)
