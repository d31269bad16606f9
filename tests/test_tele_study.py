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
