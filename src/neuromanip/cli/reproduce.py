"""``neuromanip reproduce``: every study, one report, resumable."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from neuromanip.cli.common import SCALE_HELP, ScaleChoice, command_app, user_errors

app = command_app()


def _command_line(scale: str, only: str | None, executor: str, workers: int | None) -> str:
    """The command that reproduces a run (its folder and publishing aside)."""
    words = ["neuromanip", "reproduce", "--scale", scale]
    if only:
        words += ["--only", only]
    if executor != "local":
        words += ["--executor", executor]
    if workers is not None:
        words += ["--workers", str(workers)]
    return " ".join(words)


@app.command()
def reproduce_cmd(
    out: Annotated[Path, typer.Option(help="folder for report.html, results.json and parts")],
    scale: Annotated[ScaleChoice, typer.Option(help=SCALE_HELP)] = ScaleChoice.quick,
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
    publish: Annotated[
        Path | None,
        typer.Option(
            help="also keep every part's results and figures for the docs in this folder "
            "(docs/results), with the command and configuration hash that made them"
        ),
    ] = None,
) -> None:
    """Run every study, write DIR/report.html and DIR/results.json (resumable)."""
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from neuromanip.executors import make_executor
    from neuromanip.reproduce import reproduce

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
                    scale=scale.value,
                    only=only,
                    executor=pool,
                    log=console.log,
                    progress=progress,
                    command=_command_line(scale.value, only, executor, workers),
                )
        finally:
            pool.close()
        if publish is not None:
            from neuromanip.publish import publish as publish_run

            parts = publish_run(out, publish)
            typer.echo(f"published {', '.join(parts)} to {publish}")
    table = Table(title="ours vs paper")
    for column in ("part", "quantity", "paper", "ours", "mark"):
        table.add_column(column)
    for report in done["reports"]:
        for row in report.rows:
            table.add_row(report.name, row.quantity, row.paper, row.ours, row.verdict)
    console.print(table)
    typer.echo(f"report: {out / 'report.html'}; results: {out / 'results.json'}")
