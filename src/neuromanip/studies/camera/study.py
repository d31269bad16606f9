"""Camera feedback study (seed 002, section 7, Figures 11 and 13-18): how well the red
markers give the joint angles, under which conditions they fail, how fast the pipeline
runs, and the SMA controller's Figure 11 through the camera.

Phases (each cached in ``phases/<name>.json``, so ``resume`` continues a run)
    condition_<name>  one condition's poses through the seed's camera and the added
                      views, fused (``accuracy``; the conditions are listed in
                      ``conditions``)
    speed             the pipeline's frames per second in the green box (``speed``)
    closed_loop       Fig. 11 of the PWM controller with the simulator's, noisy and the
                      camera's angles (``loop``), unless ``closed_loop`` is off
    sequence          the Figure 13-18 pictures at one pose (``pictures``)

Run folder (``RunFolder``: a finished run is never overwritten without ``force``)::

    config.json   results.json   phases/*.json
    figures/fig13_normal.png  fig14_green_box.png  fig16_brightness_16.png
            fig17_saturation_255.png  fig18_recognised.png  copper_hand.png
            sequence.{png,svg}  errors.{png,svg}  fig11_closed_loop.{png,svg}
            views.{png,svg} (every view of one all-fingers-alike pose, detected markers)

Headline keys (issue 17 part 3), the fused views' beside the seed's view alone
(``*_single_view``): ``missing_fraction_all_fingers`` (closed loop, all fingers flexed
alike: the moving joints' readings missing), ``closed_loop_worst_error_deg``,
``wrong_reading_fraction`` (measured angles off by more than 3 deg, pooled over the green
box conditions box, alike and one_finger), ``missing_fraction_alike_poses`` (the alike
condition's moving joints).
"""

from __future__ import annotations

import functools
import time
from pathlib import Path
from typing import Any

from neuromanip.run_folder import Progress, RunFolder
from neuromanip.sim.sma.mjcf import SceneConfig
from neuromanip.studies.camera.accuracy import errors_of, measure_condition
from neuromanip.studies.camera.claims import PAPER, PAPER_FIG11, TARGETS
from neuromanip.studies.camera.conditions import alike_poses, demo_pose, random_poses, study_poses
from neuromanip.studies.camera.config import CONDITIONS, CameraStudyConfig
from neuromanip.studies.camera.figures import closed_loop_figure, error_figure
from neuromanip.studies.camera.loop import flat_results, run_closed_loop
from neuromanip.studies.camera.pictures import picture_sequence, views_picture
from neuromanip.studies.camera.speed import box_speed

__all__ = ["CONDITIONS", "CameraStudyConfig", "demo_pose", "random_poses", "run"]


def _silent(message: str) -> None:
    """The default progress sink: nothing."""


def run(
    config: CameraStudyConfig,
    out: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Run every condition, time the pipeline, run the closed loop, write the figures and
    ``results.json`` into ``out``; returns the results as written (NaN as None).

    ``resume`` continues the run in ``out`` (same configuration only; a finished run is
    returned as it is), ``force`` overwrites a run there; ``progress`` gets one line per
    phase."""
    say = progress or _silent
    folder = RunFolder(
        out, {"camera_study": config}, resume=resume, force=force, what="camera study"
    )
    if folder.finished:
        say("camera: the run is finished; its results are reused")
        return folder.results()
    start = time.perf_counter()
    poses, single = study_poses(config)
    conditions: dict[str, Any] = {}
    single_views: dict[str, Any] = {}
    errors: dict[str, Any] = {}
    alike = alike_poses(config)
    for name in config.conditions:
        shown = {"one_finger": single, "alike": alike}.get(name, poses)
        say(f"camera: condition {name} ({len(shown)} poses)")
        measure = functools.partial(measure_condition, name, config, shown)
        done = folder.phase(f"condition_{name}", measure)
        conditions[name] = done["summary"]
        single_views[name] = {**done["single_view"], "touching": done["touching"]}
        errors[name] = errors_of(done)
    say(f"camera: speed ({config.speed_frames} frames per stage)")
    speed = folder.phase("speed", lambda: box_speed(config, poses))
    box = conditions["box"]
    lone = single_views["box"]
    results: dict[str, Any] = {
        "median_error_deg": box["median_error_deg"],
        "max_error_deg": box["max_error_deg"],
        "missing_rate": box["missing_rate"],
        "wrong_rate": box["wrong_rate"],
        "median_error_deg_single_view": lone["median_error_deg"],
        "max_error_deg_single_view": lone["max_error_deg"],
        "missing_rate_single_view": lone["missing_rate"],
        "wrong_rate_single_view": lone["wrong_rate"],
        **_wrong_and_alike(conditions, single_views),
        "views": ["hand_cam", *config.views],
        "fusion": config.fusion,
        "conditions": conditions,
        "conditions_single_view": single_views,
        **speed,
        "targets": TARGETS,
        "poses": config.poses,
        "image_size": [SceneConfig().width_px, SceneConfig().height_px],
    }
    if config.closed_loop:
        loop_config = config.loop_config()
        say(f"camera: closed loop ({loop_config.hands} hand(s) per protocol and source)")
        loop = folder.phase("closed_loop", lambda: run_closed_loop(loop_config))
        closed_loop_figure(loop, PAPER_FIG11, folder.figures / "fig11_closed_loop")
        results.update(flat_results(loop, loop_config.noise_deg))
        results.update(PAPER)
    say("camera: every view of one pose")
    results["views_picture"] = folder.phase(
        "views_picture", lambda: views_picture(folder.figures, config)
    )
    say("camera: Figures 13-18")
    results["sequence"] = folder.phase(
        "sequence", lambda: picture_sequence(folder.figures, demo_pose())
    )
    error_figure(errors, folder.figures / "errors")
    results["wall_s"] = time.perf_counter() - start
    return folder.write_results(results)


#: The green-box conditions pooled for ``wrong_reading_fraction``.
WRONG_POOL: tuple[str, ...] = ("box", "alike", "one_finger")


def _wrong_and_alike(fused: dict[str, Any], single: dict[str, Any]) -> dict[str, Any]:
    """``wrong_reading_fraction`` (pooled over ``WRONG_POOL``) and
    ``missing_fraction_alike_poses``, fused and ``_single_view``."""
    out: dict[str, Any] = {}
    for suffix, summaries in (("", fused), ("_single_view", single)):
        pool = [summaries[c] for c in WRONG_POOL if c in summaries]
        measured = sum(s["measured"] for s in pool)
        out[f"wrong_reading_fraction{suffix}"] = (
            sum(s["wrong"] for s in pool) / measured if measured else 0.0
        )
        out[f"wrong_readings{suffix}"] = sum(s["wrong"] for s in pool)
        if "alike" in summaries:
            out[f"missing_fraction_alike_poses{suffix}"] = summaries["alike"]["missing_rate_moving"]
    return out
