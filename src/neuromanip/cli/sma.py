"""The ``neuromanip sma`` command: the SMA hand study (seed 002).

Hook-up (in ``cli.py``)::

    from neuromanip.cli_sma import register as register_sma
    register_sma(app)

``neuromanip.cli`` is imported inside the command only, so ``cli.py`` may import this
module at its top without a cycle.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import typer

Scale = Literal["quick", "full"]


def sma(
    out: Annotated[
        Path, typer.Option(help="run folder to write (config, phases, results, figures)")
    ],
    scale: Annotated[
        str,
        typer.Option(
            help="'quick' (default, 3 ambients, minutes) or 'full' (5 ambients, longer runs)"
        ),
    ] = "quick",
    seed: Annotated[int, typer.Option(help="seed of the networks")] = 0,
    resume: Annotated[
        bool, typer.Option(help="continue the run in --out, reusing its finished phases")
    ] = False,
    baselines: Annotated[
        bool, typer.Option(help="also run the PID and plain-MLP baselines")
    ] = True,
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
    from neuromanip.cli.common import parse_sets, user_errors
    from neuromanip.config import check_choice, with_overrides
    from neuromanip.control.baselines import PIDConfig
    from neuromanip.control.pwm import PWMConfig
    from neuromanip.studies.sma.study import SMAStudyConfig, run_study

    with user_errors():
        check_choice("sma", "--scale", scale, ("quick", "full"))
        study = SMAStudyConfig.full() if scale == "full" else SMAStudyConfig()
        study = with_overrides(study, seed=seed, baselines=baselines)
        pwm, pid = PWMConfig(seed=seed), PIDConfig()
        study, pwm, pid = parse_sets(set_ or [], study, pwm, pid)
        log = None if quiet else (lambda msg: typer.echo(msg, err=True))
        results = run_study(study, out_dir=out, pwm=pwm, pid=pid, resume=resume, log=log)
    within = "yes" if results["within_1deg_every_trial"] else "no"
    typer.echo(
        f"Fig. 11 max |error| {results['max_abs_error_deg']:.2f} deg (paper "
        f"{results['paper_max_abs_error_deg']:.0f}); every trial within 1 deg: {within}; "
        f"results: {out / 'results.json'}"
    )


app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
app.command("sma")(sma)
