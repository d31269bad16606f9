"""The tele study's piece for ``neuromanip reproduce``: one run folder per session, merged
flat results, reuse of finished sessions."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pytest

from neuromanip.errors import UserError
from neuromanip.studies.tele.study import SESSION_KEYS, run_piece


def test_smoke_piece_writes_merged_results_and_reuses_them(tmp_path: Path) -> None:
    out = tmp_path / "tele"
    results = run_piece(str(out), "smoke")
    assert results["scale"] == "smoke" and results["scenario_s"] == 1.5
    for key in SESSION_KEYS:
        value = results[f"pwm_truth.{key}"]
        assert isinstance(value, float) and math.isfinite(value), key
    assert results["pwm_truth.feedback"] == "truth"
    assert results["pwm_truth.controller"] == "sma-pwm (generalised, prior)"
    assert results["pwm_truth.feedback_missing_fraction"] == 0.0
    assert json.loads((out / "results.json").read_text()) == results
    assert (out / "pwm_truth" / "figures" / "tracking.png").is_file()
    start = time.perf_counter()
    assert run_piece(str(out), "smoke") == results  # the finished session is reused
    assert time.perf_counter() - start < 1.0
    with pytest.raises(UserError, match="scale 'huge' is not allowed"):
        run_piece(str(out), "huge")


def test_scales_are_the_old_reproduce_sessions() -> None:
    from neuromanip.studies.tele.config import TeleStudyConfig, scale_of

    all3 = ("pwm_truth", "pwm_camera", "pi_truth")
    expected = {"smoke": (("pwm_truth",), 1.5), "quick": (all3, 6.0), "paper": (all3, 30.0)}
    for scale, (sessions, demo_s) in expected.items():
        config = getattr(TeleStudyConfig, scale)()
        assert (config.sessions, config.demo_s, config.scenario) == (sessions, demo_s, None)
        assert scale_of(config) == scale
    assert scale_of(TeleStudyConfig(sessions=("pi_camera",))) == "custom"
    for bad, match in (
        ({"sessions": ()}, "at least one session"),
        ({"sessions": ("pwm_eyes",)}, "session 'pwm_eyes' is not allowed"),
        ({"sessions": ("pi_truth", "pi_truth")}, "must not repeat"),
        ({"controller_state": "x.safetensors"}, "only used with --controller pwm"),
        ({"publish_hz": 0.5}, r"publish_hz=0\.5 is outside the allowed range"),
    ):
        with pytest.raises(UserError, match=match):
            TeleStudyConfig(**bad)


def test_a_different_configuration_is_refused(tmp_path: Path) -> None:
    from neuromanip.run_folder import RunFolder
    from neuromanip.studies.tele.config import TeleStudyConfig
    from neuromanip.studies.tele.study import run

    RunFolder(tmp_path / "run", TeleStudyConfig.smoke())  # an unfinished smoke run
    with pytest.raises(UserError, match="differs in demo_s"):
        run(TeleStudyConfig.quick(), tmp_path / "run", resume=True)
    with pytest.raises(UserError, match="--resume to continue it"):
        run(TeleStudyConfig.smoke(), tmp_path / "run")
