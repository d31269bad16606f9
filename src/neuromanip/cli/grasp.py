"""The ``neuromanip grasp`` command (Matsuoka 1995 grasp study).

Hook it into the main app with ``register(app)`` (``neuromanip.cli`` does so); the
command body runs inside ``neuromanip.cli.user_errors`` so a bad option prints one line
and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

SCALES = ("quick", "full")


def grasp(
    out: Annotated[
        Path, typer.Option(help="run folder to write (config, metrics, results, figures)")
    ],
    scale: Annotated[
        str, typer.Option(help="quick (default, a few minutes on one core) or full (10–20 min)")
    ] = "quick",
    seed: Annotated[int, typer.Option(help="master seed of the study")] = 0,
    mjcf: Annotated[
        Path | None,
        typer.Option(
            help="MJCF file replacing the generated hand (keep the names of assets/grasp_hand.xml)"
        ),
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="reuse the saved stages of the run in --out")
    ] = False,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="override any field of GraspStudyConfig, GraspHandConfig, TactileConfig, "
            "RPNConfig, SlipNetConfig or CompetitiveConfig, KEY=VALUE (repeatable), "
            "e.g. --set rpn_runs=100",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option(help="no progress lines")] = False,
) -> None:
    """Grasp learning (Matsuoka 1995): the hand, hardness and slip networks, and the RPN."""
    from neuromanip.cli.common import parse_sets, user_errors
    from neuromanip.config import check_choice
    from neuromanip.nets.competitive import CompetitiveConfig
    from neuromanip.nets.rpn import RPNConfig
    from neuromanip.nets.slip_mlp import SlipNetConfig
    from neuromanip.sim.grasp.hand import GraspHandConfig
    from neuromanip.sim.grasp.tactile import TactileConfig
    from neuromanip.studies.grasp.study import GraspStudy, GraspStudyConfig

    with user_errors():
        check_choice("--scale", "scale", scale, SCALES)
        study = (
            GraspStudyConfig(seed=seed) if scale == "quick" else GraspStudyConfig.full(seed=seed)
        )
        configs = parse_sets(
            set_ or [],
            study,
            GraspHandConfig(),
            TactileConfig(),
            RPNConfig(),
            SlipNetConfig(),
            CompetitiveConfig(),
        )
        study, hand, tactile, rpn, slip, hardness = configs
        progress = None if quiet else (lambda message: typer.echo(f"grasp: {message}", err=True))
        runner = GraspStudy(
            study,
            out,
            hand=hand,
            tactile=tactile,
            rpn=rpn,
            slip=slip,
            hardness=hardness,
            mjcf_path=mjcf,
            resume=resume,
            progress=progress,
        )
        results = runner.run()
    typer.echo(
        f"optimal grasp after {study.rpn_iterations}: {results['optimal_grasp_rate_after_15']:.3f} "
        f"(paper 0.975); slip outputs {results['slip_mean_output_with_slip']:.4f} / "
        f"{results['slip_mean_output_without_slip']:.4f} (paper 0.9863 / 0.0003); "
        f"{results['wall_s']:.0f} s; results: {out / 'results.json'}"
    )


app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
app.command("grasp")(grasp)
