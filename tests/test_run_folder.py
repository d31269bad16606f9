"""The one run folder: claiming, refusing, resuming, phases, metrics, NaN as null."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from neuromanip.errors import UserError
from neuromanip.run_folder import RunFolder, differing_fields, finite


@dataclasses.dataclass(frozen=True)
class Inner:
    rate: float = 0.1


@dataclasses.dataclass(frozen=True)
class Cfg:
    steps: int = 3
    name: str = "a"
    inner: Inner = Inner()


def test_a_new_folder_gets_the_config(tmp_path: Path) -> None:
    run = RunFolder(tmp_path / "r", Cfg())
    assert not run.resumed
    saved = json.loads((tmp_path / "r" / "config.json").read_text())
    assert saved == {"steps": 3, "name": "a", "inner": {"rate": 0.1}}


def test_an_existing_run_needs_resume_and_is_untouched(tmp_path: Path) -> None:
    RunFolder(tmp_path, Cfg())
    before = (tmp_path / "config.json").read_bytes()
    with pytest.raises(UserError, match="unfinished run; pass --resume"):
        RunFolder(tmp_path, Cfg())
    assert RunFolder(tmp_path, Cfg(), resume=True).resumed
    assert (tmp_path / "config.json").read_bytes() == before


def test_a_different_config_is_refused_naming_the_fields(tmp_path: Path) -> None:
    RunFolder(tmp_path, Cfg())
    with pytest.raises(UserError) as err:
        RunFolder(tmp_path, Cfg(steps=4, inner=Inner(0.2)), resume=True)
    message = str(err.value)
    assert "inner.rate (0.1 there, 0.2 now)" in message
    assert "steps (3 there, 4 now)" in message
    assert "name" not in message.split("differs in", 1)[1]
    assert "\n" not in message


def test_a_finished_run_is_never_overwritten_without_force(tmp_path: Path) -> None:
    run = RunFolder(tmp_path, Cfg())
    run.write_results({"x": 1.0})
    run.save_phase("train", {"loss": 0.5})
    with pytest.raises(UserError, match="finished run; pass --force"):
        RunFolder(tmp_path, Cfg())
    assert RunFolder(tmp_path, Cfg(), resume=True).results() == {"x": 1.0}
    fresh = RunFolder(tmp_path, Cfg(steps=9), force=True)
    assert not fresh.resumed and not fresh.finished and not fresh.has_phase("train")
    assert json.loads((tmp_path / "config.json").read_text())["steps"] == 9


def test_phases_are_computed_once_and_resumed(tmp_path: Path) -> None:
    calls: list[int] = []

    def compute() -> dict[str, float]:
        calls.append(1)
        return {"value": 2.5, "missing": math.nan}

    run = RunFolder(tmp_path, Cfg())
    assert run.phase("p", compute) == {"value": 2.5, "missing": None}
    again = RunFolder(tmp_path, Cfg(), resume=True)
    assert again.phase("p", compute) == {"value": 2.5, "missing": None}
    assert calls == [1]


def test_results_and_metrics_write_nan_and_infinity_as_null(tmp_path: Path) -> None:
    run = RunFolder(tmp_path, Cfg())
    written = run.write_results({"a": math.nan, "b": [1.0, math.inf], "c": {"d": -math.inf}})
    assert written == {"a": None, "b": [1.0, None], "c": {"d": None}}
    assert json.loads((tmp_path / "results.json").read_text()) == written
    run.metric({"step": 1, "loss": math.nan})
    assert run.metrics() == [{"loss": None, "step": 1}]


def test_a_file_in_the_way_is_one_clear_error(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    with pytest.raises(UserError, match="exists and is not a folder"):
        RunFolder(tmp_path / "f", Cfg())


def test_finite_and_differing_fields() -> None:
    assert finite({"a": (1.0, math.nan)}) == {"a": [1.0, None]}
    assert differing_fields({"a": 1, "b": {"c": 2}}, {"a": 1, "b": {"c": 3}, "d": 0}) == [
        "b.c",
        "d",
    ]


@dataclasses.dataclass(frozen=True)
class _Inner:
    a: int = 1
    b: float = 2.0


@dataclasses.dataclass(frozen=True)
class _Outer:
    inner: _Inner = dataclasses.field(default_factory=_Inner)
    name: str = "x"


def test_a_knob_added_since_is_no_difference_while_it_keeps_its_default(tmp_path: Path) -> None:
    """A run folder written before ``inner.b`` existed resumes under a config that keeps
    ``b`` at its default, and is refused, naming the field, under one that changes it."""
    RunFolder(tmp_path / "run", _Outer())
    config_file = tmp_path / "run" / "config.json"
    saved = json.loads(config_file.read_text())
    del saved["inner"]["b"]
    config_file.write_text(json.dumps(saved))
    assert RunFolder(tmp_path / "run", _Outer(), resume=True).resumed
    with pytest.raises(UserError, match=r"differs in inner\.b \('absent' there, 3\.0 now\)"):
        RunFolder(tmp_path / "run", _Outer(inner=_Inner(b=3.0)), resume=True)
    with pytest.raises(UserError, match=r"differs in inner\.a \(1 there, 5 now\)"):
        RunFolder(tmp_path / "run", _Outer(inner=_Inner(a=5)), resume=True)
