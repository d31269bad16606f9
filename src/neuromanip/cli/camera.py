"""The ``neuromanip camera`` command (seed 002, section 7: camera feedback)::

    neuromanip camera --out DIR [--scale smoke|quick|paper] [--poses N] [--seed S]
                      [--speed-frames N] [--condition NAME ...] [--no-closed-loop]
                      [--loop-hands N] [--loop-train-trials N] [--set KEY=VALUE ...]
                      [--resume | --force] [--quiet]

``--scale`` picks ``CameraStudyConfig.smoke/quick/paper()`` (the configuration
``neuromanip reproduce --scale`` runs); the other options override its fields. It writes
``DIR/results.json`` (``median_error_deg``, ``max_error_deg``, ``missing_rate``, the
per-condition breakdown ``conditions``, ``segment_fps``, ``render_fps``), the Figure 13-18
pictures under ``DIR/figures`` and the Figure 11 closed loop through the camera
(``closed_loop_max_error_deg_camera`` next to ``..._truth``). Rendering needs an OpenGL
context: on a machine without a display set ``MUJOCO_GL=egl``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from neuromanip.cli.common import SCALE_HELP, ScaleChoice, command_app
from neuromanip.config import doc_of
from neuromanip.studies.camera.config import CONDITIONS, CameraStudyConfig


def _doc(name: str) -> str:
    """The field's help, with its range."""
    return f"{doc_of(CameraStudyConfig, name)} (default: the scale's)"


def camera(
    out: Annotated[Path, typer.Option(help="run folder to write (config, results, figures)")],
    scale: Annotated[ScaleChoice, typer.Option(help=SCALE_HELP)] = ScaleChoice.quick,
    poses: Annotated[int | None, typer.Option(help=_doc("poses"))] = None,
    seed: Annotated[int | None, typer.Option(help=_doc("seed"))] = None,
    speed_frames: Annotated[int | None, typer.Option(help=_doc("speed_frames"))] = None,
    closed_loop: Annotated[bool | None, typer.Option(help=_doc("closed_loop"))] = None,
    loop_hands: Annotated[int | None, typer.Option(help=_doc("loop_hands"))] = None,
    loop_train_trials: Annotated[int | None, typer.Option(help=_doc("loop_train_trials"))] = None,
    condition: Annotated[
        list[str] | None,
        typer.Option(help=f"condition to run (repeatable; default all): {', '.join(CONDITIONS)}"),
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="override any CameraStudyConfig field, KEY=VALUE (repeatable), e.g. "
            "--set noise_std=8 --set loop_step_s=2",
        ),
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="continue the run in --out, reusing its finished phases")
    ] = False,
    force: Annotated[bool, typer.Option(help="overwrite a run already in --out")] = False,
    quiet: Annotated[bool, typer.Option(help="no progress lines")] = False,
) -> None:
    """Camera feedback: render the SMA hand at 160 x 120, find the red joints, measure the
    joint angles against the simulator over random poses and conditions, and run Fig. 11
    through the camera."""
    from neuromanip.cli.common import parse_sets, progress_printer, user_errors
    from neuromanip.config import at_scale, with_overrides
    from neuromanip.errors import UserError
    from neuromanip.studies.camera.study import run

    with user_errors():
        if resume and force:
            raise UserError("--resume and --force: choose one")
        given: dict[str, Any] = {
            "poses": poses,
            "seed": seed,
            "speed_frames": speed_frames,
            "closed_loop": closed_loop,
            "loop_hands": loop_hands,
            "loop_train_trials": loop_train_trials,
            "conditions": tuple(condition) if condition else None,
        }
        config = at_scale(CameraStudyConfig, scale.value)
        config = with_overrides(config, **{k: v for k, v in given.items() if v is not None})
        (config,) = parse_sets(set_ or [], config)
        results = run(config, out, resume=resume, force=force, progress=progress_printer(quiet))
    _summary(results, out)


def _summary(results: dict[str, Any], out: Path) -> None:
    """The headline numbers on stdout."""
    median = results["median_error_deg"]
    worst = results["max_error_deg"]
    typer.echo(
        f"green box: median error {median:.2f} deg, max {worst:.2f} deg, missing "
        f"{results['missing_rate']:.0%}; segmentation+angles {results['segment_fps']:.0f} "
        f"frames/s, rendering+segmentation {results['render_fps']:.0f} frames/s; results: "
        f"{out / 'results.json'}"
        if median is not None
        else f"green box: no angle measured; results: {out / 'results.json'}"
    )
    for tag, label in (("", "all fingers"), ("one_finger_", "one finger")):
        if f"closed_loop_{tag}max_error_deg_camera" not in results:
            continue
        truth = results[f"closed_loop_{tag}max_error_deg_truth"]
        seen = results[f"closed_loop_{tag}max_error_deg_camera"]
        held = results[f"closed_loop_{tag}held_tick_rate_moving"]
        typer.echo(
            f"closed loop (Fig. 11, {label}): max |error| {truth:.1f} deg with the "
            f"simulator's angles, {seen:.1f} deg with the camera's ({held:.0%} of the moving "
            "joints' control ticks on a held reading)"
        )


app = command_app()
app.command("camera")(camera)
