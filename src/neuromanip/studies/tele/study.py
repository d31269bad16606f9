"""Telemanipulation study (seed 002, sections 1 and 8): scripted operator sessions.

``run(config, out)`` replays a glove recording (``TeleStudyConfig.scenario``, a CSV of
``tele.glove``, or the scripted demo session) headless through the whole chain of Fig. 2,
once per session of ``config.sessions`` (``<controller>_<feedback>``, one after another:
each runs in real time and needs the machine to itself). Each session is a phase: its
folder ``out/<session>/`` holds its own results (``session``), and an interrupted run
resumes at the first unfinished session.

``out/results.json`` holds ``scale`` (the named scale the configuration equals, else
``custom``), ``scenario_s`` (the replayed session's length) and, per session,
``<session>.<key>`` for ``SESSION_KEYS`` plus ``<session>.feedback`` (the feedback actually
used: a camera without GL falls back to the truth) and ``<session>.controller``; with both
PWM sessions, ``camera_tracking_rmse_deg`` (pwm_camera's: the seed's camera and the side
camera, fused) and ``camera_to_truth_rmse_ratio`` (over pwm_truth's; issue 17's goal
<= ``CAMERA_RATIO_GOAL``).

Run folder::

    config.json  results.json  phases/<session>.json
    scenario.csv (the demo session, when no scenario file is given)
    <session>/  config.json metrics.jsonl results.json figures/tracking.{png,svg}

``run_piece`` is the piece of ``neuromanip reproduce`` (``part.py``).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING, Any

from neuromanip.config import SCALES, at_scale
from neuromanip.errors import UserError
from neuromanip.run_folder import Progress, RunFolder
from neuromanip.studies.tele.config import TeleStudyConfig, scale_of, session_kinds

if TYPE_CHECKING:
    from neuromanip.tele.glove import GloveRecording

#: The numbers of each session copied into the study's results (``<session>.<key>``).
SESSION_KEYS: tuple[str, ...] = (
    "tracking_rmse_deg",
    "latency_ms_p50",
    "latency_ms_p99",
    "update_hz",
    "feedback_missing_fraction",
    "sim_to_wall_ratio",
)
DEMO_FILE = "scenario.csv"
#: Camera-fed tracking within this factor of true-angle feedback's (issue 17 part 3).
CAMERA_RATIO_GOAL = 1.5


def run(
    config: TeleStudyConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: Progress | None = None,
    force: bool = False,
) -> dict[str, Any]:
    """Replay the scenario once per session of ``config`` into the run folder ``out``;
    returns the results written (``resume``: continue, or reuse, a run of the same
    configuration; ``force``: overwrite a finished one)."""
    from neuromanip.tele.glove import demo_recording, read_glove_csv, write_glove_csv

    say = progress or (lambda message: None)
    # the scenario is read before the folder is claimed: a bad file leaves nothing behind
    given = read_glove_csv(config.scenario) if config.scenario is not None else None
    folder = RunFolder(out, config, resume=resume, force=force, what="tele run")
    if folder.finished:
        say(f"tele: reusing the finished run in {folder.path}")
        return folder.results()
    if given is None:
        scenario = folder.file(DEMO_FILE)
        write_glove_csv(scenario, demo_recording(config.demo_s, config.demo_rate_hz))
        recording, scenario_s = read_glove_csv(scenario), config.demo_s
    else:
        scenario, recording, scenario_s = Path(str(config.scenario)), given, given.duration_s
    merged: dict[str, Any] = {"scale": scale_of(config), "scenario_s": scenario_s}
    for name in config.sessions:
        if not folder.has_phase(name):
            controller, feedback = session_kinds(name)
            say(f"tele: session {name} ({controller}, feedback {feedback}), {scenario_s:g} s")
        session = functools.partial(_session, name, recording, scenario, folder, config)
        results = folder.phase(name, session)
        for key in SESSION_KEYS:
            merged[f"{name}.{key}"] = results.get(key)
        merged[f"{name}.feedback"] = results.get("feedback")
        merged[f"{name}.controller"] = results.get("controller")
    merged.update(camera_ratio(merged))
    return folder.write_results(merged)


def camera_ratio(merged: dict[str, Any]) -> dict[str, Any]:
    """``camera_tracking_rmse_deg`` and ``camera_to_truth_rmse_ratio`` from the merged
    session results, where both PWM sessions ran (and the camera one used the camera)."""
    camera = merged.get("pwm_camera.tracking_rmse_deg")
    truth = merged.get("pwm_truth.tracking_rmse_deg")
    if camera is None or truth is None or merged.get("pwm_camera.feedback") != "camera":
        return {}
    return {
        "camera_tracking_rmse_deg": camera,
        "camera_to_truth_rmse_ratio": camera / truth if truth > 0 else None,
        "camera_ratio_goal": CAMERA_RATIO_GOAL,
    }


def _session(
    name: str,
    recording: GloveRecording,
    scenario: Path,
    folder: RunFolder,
    config: TeleStudyConfig,
) -> dict[str, Any]:
    """Phase ``name``: the session, in its folder beside the study's results."""
    from neuromanip.studies.tele.session import run_session

    return run_session(name, recording, scenario, folder.path / name, config)


def run_piece(out_dir: str, scale: str = "quick") -> dict[str, Any]:
    """The tele study for ``neuromanip reproduce``: ``TeleStudyConfig.<scale>()`` (smoke: a
    1.5 s demo session with the PWM controller on true angles; quick: 6 s with the PWM
    controller on true and on camera angles and the PI baseline on true angles, ~25 s on
    2 cores; paper: the same, 30 s) into ``out_dir``, resumed or reused when it ran
    before."""
    if scale not in SCALES:
        raise UserError(f"scale {scale!r} is not allowed; choose one of {', '.join(SCALES)}")
    import torch

    torch.set_num_threads(1)  # the PWM networks are tiny (ARCHITECTURE.md, "One thread")
    return run(at_scale(TeleStudyConfig, scale), out_dir, resume=True)
