"""The ``neuromanip sma`` command: the SMA hand study (seed 002).

Only typer and the light ``neuromanip.cli.common`` are imported here; the study (torch,
matplotlib, the simulator) is imported when the command runs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from neuromanip.cli.common import SCALE_HELP, ScaleChoice, command_app


def sma(
    out: Annotated[
        Path, typer.Option(help="run folder to write (config, phases, results, figures)")
    ],
    scale: Annotated[ScaleChoice, typer.Option(help=SCALE_HELP)] = ScaleChoice.quick,
    seed: Annotated[
        int | None, typer.Option(help="seed of the networks (default: the scale's, 0)")
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="continue the run in --out, reusing its finished phases")
    ] = False,
    force: Annotated[bool, typer.Option(help="overwrite a finished run in --out")] = False,
    baselines: Annotated[
        bool | None,
        typer.Option(
            "--baselines/--no-baselines",
            help="also run the PID and plain-MLP baselines (default: the scale's)",
        ),
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="override any SMAStudyConfig, PWMConfig or PIDConfig field, KEY=VALUE "
            "(repeatable), e.g. --set move_duty=0.8 --set train_trials=12",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option(help="no progress lines")] = False,
) -> None:
    """SMA hand: two-duty PWM control with a generalised network, Fig. 11 at several
    ambients, the 15 -> 35 C drift, PID/MLP baselines and SVD reduction."""
    from neuromanip.cli.common import parse_sets, progress_printer, user_errors
    from neuromanip.config import at_scale, with_overrides
    from neuromanip.control.baselines import PIDConfig
    from neuromanip.control.pwm.config import PWMConfig
    from neuromanip.studies.sma.config import SMAStudyConfig
    from neuromanip.studies.sma.study import run

    with user_errors():
        study = at_scale(SMAStudyConfig, scale.value)
        if seed is not None:
            study = with_overrides(study, seed=seed)
        if baselines is not None:
            study = with_overrides(study, baselines=baselines)
        pwm, pid = PWMConfig(seed=study.seed), PIDConfig()
        study, pwm, pid = parse_sets(set_ or [], study, pwm, pid)
        results = run(
            study,
            out,
            resume=resume,
            progress=progress_printer(quiet),
            force=force,
            pwm=pwm,
            pid=pid,
        )
    within = "yes" if results["within_1deg_every_trial"] else "no"
    typer.echo(
        f"Fig. 11 max |error| {results['max_abs_error_deg']:.2f} deg (paper "
        f"{results['paper_max_abs_error_deg']:.0f}); every trial within 1 deg: {within}; "
        f"results: {out / 'results.json'}"
    )


app = command_app()
app.command("sma")(sma)
