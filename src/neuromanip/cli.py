"""The ``neuromanip`` command.

User mistakes (``UserError``) are printed as one line naming the option, the value and
what is allowed, with exit status 2 and no traceback.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from neuromanip.config import doc_of, with_overrides
from neuromanip.errors import UserError
from neuromanip.rl.dqn import DQNConfig
from neuromanip.sim.planar_arm import ArmConfig

app = typer.Typer(
    help="Neural-network learning and control of robot hands and arms.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
reach_app = typer.Typer(help="Reaching study (Feldotto et al. 2022).", no_args_is_help=True)
app.add_typer(reach_app, name="reach")


def _register_subcommands() -> None:
    """Studies that live in their own CLI modules add their commands here."""
    from neuromanip.cli_camera import register as register_camera
    from neuromanip.cli_grasp import register as register_grasp
    from neuromanip.cli_project import register as register_project
    from neuromanip.cli_prune import register as register_prune
    from neuromanip.cli_sma import register as register_sma
    from neuromanip.cli_tele import register as register_tele

    register_prune(reach_app)
    register_project(reach_app)
    register_camera(app)
    register_grasp(app)
    register_tele(app)
    register_sma(app)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn ``UserError`` into one line on stderr and exit status 2."""
    try:
        yield
    except UserError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def parse_sets(pairs: list[str], *configs: Any) -> list[Any]:
    """Apply ``KEY=VALUE`` overrides to whichever config has field KEY."""
    out = list(configs)
    valid = [f.name for c in configs for f in dataclasses.fields(c)]
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep:
            raise UserError(f"--set: {pair!r} is not KEY=VALUE")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        for i, config in enumerate(out):
            if key in {f.name for f in dataclasses.fields(config)}:
                out[i] = with_overrides(config, **{key: value})
                break
        else:
            raise UserError(f"--set: unknown key {key!r}; valid keys are {', '.join(valid)}")
    return out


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


@reach_app.command("train")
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

    from neuromanip.studies.reach import ReachTraining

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


@app.command("reproduce")
def reproduce_cmd(
    out: Annotated[Path, typer.Option(help="folder for report.html, results.json and parts")],
    scale: Annotated[
        str,
        typer.Option(
            help="quick (<= 10 min on 2 cores), paper (the papers' sizes) or smoke "
            "(seconds; exercises every path, not a result)"
        ),
    ] = "quick",
    only: Annotated[
        str | None, typer.Option(help="comma-separated parts to run (default: all)")
    ] = None,
    executor: Annotated[
        str, typer.Option(help="local (process pool) or ray (pip install 'neuromanip[ray]')")
    ] = "local",
    address: Annotated[
        str | None,
        typer.Option(help="Ray cluster to join, e.g. auto; without it Ray starts locally"),
    ] = None,
    workers: Annotated[
        int | None, typer.Option(help="parallel pieces (default: the CPU count)")
    ] = None,
) -> None:
    """Run every study, write DIR/report.html and DIR/results.json (resumable)."""
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from neuromanip.executors import make_executor
    from neuromanip.studies.reproduce import reproduce

    console = Console()
    bars = Progress(
        SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=console
    )
    tasks: dict[str, Any] = {}

    def progress(name: str, state: str) -> None:
        if name not in tasks:
            tasks[name] = bars.add_task(f"{name}: {state}", total=1, start=False)
            return
        bars.update(tasks[name], description=f"{name}: {state}")
        if state == "running":
            bars.start_task(tasks[name])
        elif state in ("done", "reused"):
            bars.start_task(tasks[name])
            bars.update(tasks[name], completed=1)
            bars.stop_task(tasks[name])

    with user_errors():
        pool = make_executor(executor, address=address, workers=workers)
        try:
            with bars:
                done = reproduce(
                    out,
                    scale=scale,
                    only=only,
                    executor=pool,
                    log=console.log,
                    progress=progress,
                )
        finally:
            pool.close()
    table = Table(title="ours vs paper")
    for column in ("part", "quantity", "paper", "ours", "mark"):
        table.add_column(column)
    for report in done["reports"]:
        for row in report.rows:
            table.add_row(report.name, row.quantity, row.paper, row.ours, row.verdict)
    console.print(table)
    typer.echo(f"report: {out / 'report.html'}; results: {out / 'results.json'}")


_register_subcommands()


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``neuromanip`` console script."""
    app(args=argv if argv is not None else sys.argv[1:], prog_name="neuromanip")


if __name__ == "__main__":
    main()
