"""The ``neuromanip reach project`` command (reaching study III: projections, reuse).

``cli/reach.py`` adds it to the ``reach`` sub-app with ``register(reach_app)``. Only light
configuration modules are imported here; the study when the command runs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from neuromanip.cli.common import SCALE_HELP, ScaleChoice
from neuromanip.config import doc_of
from neuromanip.errors import UserError
from neuromanip.studies.project.config import ProjectConfig

SCALE_HELP_PROJECT = (
    f"{SCALE_HELP}; paper: M = 5 on every arm with the reuse experiment. The README's "
    "M = 3 reuse run: --scale paper --set networks=3 --set 'arm_networks=[[2,1]]' "
    "--set 'arm_budget_episodes=[[2,200000]]'"
)


def register(reach_app: typer.Typer) -> None:
    """Add the ``project`` command to the ``reach`` sub-app."""
    reach_app.command(
        "project", short_help="Map activations between networks of 2-4 joint arms (Eq. 5-9)."
    )(reach_project)


def _joints(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise UserError(
            f"--joints: {text!r} is not allowed; give comma-separated joint counts, e.g. 2,3,4"
        ) from None


def reach_project(
    out: Annotated[Path, typer.Option(help="study folder (prune/, mappings/, reuse/, results)")],
    scale: Annotated[ScaleChoice, typer.Option(help=SCALE_HELP_PROJECT)] = ScaleChoice.paper,
    joints: Annotated[
        str | None,
        typer.Option(help="comma-separated joint counts of the arms (default: the scale's)"),
    ] = None,
    networks: Annotated[
        int | None, typer.Option(help=doc_of(ProjectConfig, "networks") + " (default: the scale's)")
    ] = None,
    seed: Annotated[
        int | None, typer.Option(help=doc_of(ProjectConfig, "seed") + " (default: the scale's, 0)")
    ] = None,
    reuse: Annotated[
        bool | None, typer.Option(help=doc_of(ProjectConfig, "reuse") + " (default: the scale's)")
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
    """Map neuron activations between networks of 2-4 joint arms (Eq. 5-9); reuse layers.

    A study in --out is continued: every finished part is reused."""
    from neuromanip.cli.common import parse_sets, progress_printer, user_errors
    from neuromanip.config import at_scale, with_overrides
    from neuromanip.studies.project.study import run

    with user_errors():
        given: dict[str, object] = {"networks": networks, "seed": seed, "reuse": reuse}
        if joints is not None:
            given["joints"] = _joints(joints)
        overrides = {k: v for k, v in given.items() if v is not None}
        config = with_overrides(at_scale(ProjectConfig, scale.value), **overrides)
        (config,) = parse_sets(set_ or [], config)
        results = run(config, out, resume=True, progress=progress_printer(quiet))
    f = results["findings"]
    typer.echo(
        "findings (1)-(5): "
        + ", ".join(f"{k.split('_')[0]}={v['holds']}" for k, v in f.items())
        + f"; results: {out / 'results.json'}"
    )
