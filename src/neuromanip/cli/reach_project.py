"""The ``neuromanip reach project`` command (reaching study III: projections, reuse).

``cli.py`` adds it to the ``reach`` sub-app with ``register(reach_app)``. Everything from
``neuromanip.cli`` is imported inside the command, so this module can be imported while
``cli.py`` itself is still being initialised.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from neuromanip.config import doc_of
from neuromanip.errors import UserError
from neuromanip.studies.project.study import SCALES, ProjectConfig


def register(reach_app: typer.Typer) -> None:
    """Add the ``project`` command to the ``reach`` sub-app."""
    reach_app.command("project")(reach_project)


def _joints(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise UserError(
            f"--joints: {text!r} is not allowed; give comma-separated joint counts, e.g. 2,3,4"
        ) from None


def reach_project(
    out: Annotated[Path, typer.Option(help="study folder (prune/, mappings/, reuse/, results)")],
    joints: Annotated[str, typer.Option(help="comma-separated joint counts of the arms")] = "2,3,4",
    networks: Annotated[
        int | None, typer.Option(help=doc_of(ProjectConfig, "networks") + " [default: scale's]")
    ] = None,
    scale: Annotated[
        str,
        typer.Option(
            help=f"preset of the other options: {', '.join(SCALES)} (paper: M = 5 on every "
            "arm; full: what the README reports; quick: for reproduce)"
        ),
    ] = "paper",
    seed: Annotated[int, typer.Option(help=doc_of(ProjectConfig, "seed"))] = 0,
    reuse: Annotated[
        bool | None, typer.Option(help=doc_of(ProjectConfig, "reuse") + " [default: scale's]")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="override any ProjectConfig field, KEY=VALUE (repeatable), "
            "e.g. --set fit_episodes=100",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option(help="no progress lines")] = False,
) -> None:
    """Map neuron activations between networks of 2-4 joint arms (Eq. 5-9); reuse layers."""
    from neuromanip.cli.common import parse_sets, user_errors
    from neuromanip.studies.project.study import config_for_scale, run_study

    with user_errors():
        overrides: dict[str, object] = {"joints": _joints(joints), "seed": seed}
        if networks is not None:
            overrides["networks"] = networks
        if reuse is not None:
            overrides["reuse"] = reuse
        config = config_for_scale(scale, **overrides)
        (config,) = parse_sets(set_ or [], config)
        results = run_study(out, config, log=None if quiet else typer.echo)
    f = results["findings"]
    typer.echo(
        "findings (1)-(5): "
        + ", ".join(f"{k.split('_')[0]}={v['holds']}" for k, v in f.items())
        + f"; results: {out / 'results.json'}"
    )
