"""The ``neuromanip camera`` command (seed 002, section 7: camera feedback).

``cli.py`` adds it with ``register(app)``::

    neuromanip camera --out DIR [--poses N] [--seed S] [--condition NAME ...]
                      [--no-closed-loop] [--loop-hands N] [--loop-train-trials N]

It writes ``DIR/results.json`` (``median_error_deg``, ``max_error_deg``, ``missing_rate``,
the per-condition breakdown ``conditions``, ``segment_fps``, ``render_fps``) and the
Figure 13–18 pictures under ``DIR/figures``, and the Figure 11 closed loop through the
camera (``closed_loop_max_error_deg_camera`` next to ``..._truth``). Rendering needs an
OpenGL context: on a machine without a display set ``MUJOCO_GL=egl``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from neuromanip.config import doc_of
from neuromanip.studies.camera.study import CONDITIONS, CameraStudyConfig


def camera(
    out: Annotated[Path, typer.Option(help="run folder to write (config, results, figures)")],
    poses: Annotated[
        int, typer.Option(help=doc_of(CameraStudyConfig, "poses"))
    ] = CameraStudyConfig.poses,
    seed: Annotated[int, typer.Option(help=doc_of(CameraStudyConfig, "seed"))] = 0,
    speed_frames: Annotated[
        int, typer.Option(help=doc_of(CameraStudyConfig, "speed_frames"))
    ] = CameraStudyConfig.speed_frames,
    closed_loop: Annotated[
        bool, typer.Option(help=doc_of(CameraStudyConfig, "closed_loop"))
    ] = CameraStudyConfig.closed_loop,
    loop_hands: Annotated[
        int, typer.Option(help=doc_of(CameraStudyConfig, "loop_hands"))
    ] = CameraStudyConfig.loop_hands,
    loop_train_trials: Annotated[
        int, typer.Option(help=doc_of(CameraStudyConfig, "loop_train_trials"))
    ] = CameraStudyConfig.loop_train_trials,
    condition: Annotated[
        list[str] | None,
        typer.Option(help=f"condition to run (repeatable; default all): {', '.join(CONDITIONS)}"),
    ] = None,
) -> None:
    """Camera feedback: render the SMA hand at 160 x 120, find the red joints, measure the
    joint angles against the simulator over random poses and conditions."""
    from neuromanip.cli.common import user_errors
    from neuromanip.studies.camera.study import run_camera_study

    with user_errors():
        config = CameraStudyConfig(
            poses=poses,
            seed=seed,
            speed_frames=speed_frames,
            conditions=tuple(condition) if condition else CONDITIONS,
            closed_loop=closed_loop,
            loop_hands=loop_hands,
            loop_train_trials=loop_train_trials,
        )
        results = run_camera_study(config, out)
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


app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
app.command("camera")(camera)
