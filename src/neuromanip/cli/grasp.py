"""The ``neuromanip grasp`` command (Matsuoka 1995 grasp study).

``neuromanip.cli`` loads this module's ``app`` when the command runs; the study (torch,
MuJoCo, matplotlib) is imported inside the command only. A bad option prints one line
and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from neuromanip.cli.common import SCALE_HELP, ScaleChoice, command_app


def _fmt(value: Any, spec: str) -> str:
    """A result formatted with ``spec``, or "n/a" where it was not measured."""
    return "n/a" if value is None else format(value, spec)


def grasp(
    out: Annotated[
        Path, typer.Option(help="run folder to write (config, metrics, results, figures)")
    ],
    scale: Annotated[ScaleChoice, typer.Option(help=SCALE_HELP)] = ScaleChoice.quick,
    seed: Annotated[int, typer.Option(help="master seed of the study")] = 0,
    mjcf: Annotated[
        Path | None,
        typer.Option(
            help="MJCF file replacing the generated hand (keep the names of assets/grasp_hand.xml)"
        ),
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="reuse the finished stages of the run in --out")
    ] = False,
    force: Annotated[bool, typer.Option(help="overwrite a finished run in --out")] = False,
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
    from neuromanip.config import at_scale
    from neuromanip.nets.competitive import CompetitiveConfig
    from neuromanip.nets.rpn import RPNConfig
    from neuromanip.nets.slip_mlp import SlipNetConfig
    from neuromanip.sim.grasp.hand import GraspHandConfig
    from neuromanip.sim.grasp.tactile import TactileConfig
    from neuromanip.studies.grasp.claims import PAPER
    from neuromanip.studies.grasp.config import GraspStudyConfig
    from neuromanip.studies.grasp.study import run

    with user_errors():
        configs = parse_sets(
            set_ or [],
            at_scale(GraspStudyConfig, scale.value, seed=seed),
            GraspHandConfig(),
            TactileConfig(),
            RPNConfig(),
            SlipNetConfig(),
            CompetitiveConfig(),
        )
        study, hand, tactile, rpn, slip, hardness = configs
        progress = None if quiet else (lambda message: typer.echo(f"grasp: {message}", err=True))
        results = run(
            study,
            out,
            resume=resume,
            force=force,
            progress=progress,
            hand=hand,
            tactile=tactile,
            rpn=rpn,
            slip=slip,
            hardness=hardness,
            mjcf_path=mjcf,
        )
    typer.echo(
        f"the grasp r ranks best, chosen after {study.rpn_iterations}: "
        f"{_fmt(results['paper_optimum_rate_after_15'], '.3f')} "
        f"(paper {PAPER['optimal_grasp_rate_after_15']}); least-force holding grasp "
        f"{_fmt(results['strict_optimum_rate_after_15'], '.3f')}; slip outputs "
        f"{_fmt(results['slip_mean_output_with_slip'], '.4f')} / "
        f"{_fmt(results['slip_mean_output_without_slip'], '.4f')} (paper "
        f"{PAPER['slip_mean_output_with_slip']} / {PAPER['slip_mean_output_without_slip']}); "
        f"{results['wall_s']:.0f} s; results: {out / 'results.json'}"
    )


app = command_app()
app.command("grasp")(grasp)
