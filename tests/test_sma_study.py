"""SMA study (seed 002): a tiny run writes every results.json key the issue names, the
paper's numbers beside ours and the figures; it resumes; the CLI command works."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import neuromanip.cli
from neuromanip.config import SCALES
from neuromanip.errors import UserError
from neuromanip.studies.sma import PAPER_FIG11, SMAStudyConfig, run
from neuromanip.studies.sma.part import config_for

TINY = {
    "step_s": 0.5,
    "rest_s": 0.5,
    "train_trials": 1,
    "train_hands": 1,
    "fig11_hands": 2,
    "fig11_ambients_c": (20.0,),
    "retune_max_trials": 1,
    "drift_trials": 2,
    "step_max_trials": 1,
    "svd_thresholds": (0.0, 0.05),
    "prior_off_max_trials": 1,
    "ablations": False,  # tests/test_sma_ablations.py runs these phases
    "sensors": False,
}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("sma") / "run"
    results = run(SMAStudyConfig(**TINY, baselines=False), out)  # type: ignore[arg-type]
    return out, results


def test_results_hold_the_issue_keys_and_the_paper_numbers(tiny_run: tuple[Path, dict]) -> None:
    out, results = tiny_run
    saved = json.loads((out / "results.json").read_text())
    assert saved == results
    for key in ("fig11_table", "max_abs_error_deg", "retune_moves_after_step", "svd_levels"):
        assert key in saved
    # Fig. 11: 9 desired angles x 1 ambient, each with min, max and the ambient
    table = saved["fig11_table"]
    assert [r["desired_deg"] for r in table] == list(range(10, 100, 10))
    assert all(r["min_deg"] <= r["max_deg"] and r["ambient_c"] == 20.0 for r in table)
    assert saved["max_abs_error_deg"] == max(r["max_abs_error_deg"] for r in table)
    # the paper's table from the seed, and its worst error (desired 10 -> 5: 5 deg)
    assert [(r["desired_deg"], r["min_deg"], r["max_deg"]) for r in saved["paper_fig11_table"]] == [
        tuple(row) for row in PAPER_FIG11
    ]
    assert saved["paper_max_abs_error_deg"] == 5.0
    # the paper's band (-5, +3) beside our signed worst errors of every staircase, and the
    # first staircase after the 10 C step
    assert (saved["paper_min_error_deg"], saved["paper_max_error_deg"]) == (-5.0, 3.0)
    low, high = saved["min_error_deg_every_staircase"], saved["max_error_deg_every_staircase"]
    assert low <= min(r["min_deg"] - r["desired_deg"] for r in table)
    assert high >= max(r["max_deg"] - r["desired_deg"] for r in table)
    assert saved["within_paper_band_every_staircase"] == (low >= -5.0 and high <= 3.0)
    first = (saved["min_error_deg_after_ambient_step"], saved["max_error_deg_after_ambient_step"])
    assert saved["worst_error_deg_after_ambient_step"] == max(abs(e) for e in first)
    assert low <= first[0] and high >= first[1]
    assert saved["paper_fig11_trials"] == 10
    # SVD levels: complexity before/after, the bound and the measured error under it
    for level in saved["svd_levels"]:
        assert level["complexity"] <= level["complexity_before"]
        assert level["max_output_error"] <= level["bound"] + 1e-12
        assert level["bound"] <= level["threshold"] + 1e-12
        assert "max_abs_error_deg" in level["tracking"]
    for stem in ("fig8_9_step_responses", "fig11", "ambient_scenario", "reduction_curve"):
        for ext in ("png", "svg"):
            assert (out / "figures" / f"{stem}.{ext}").stat().st_size > 1000


def test_a_finished_run_is_reused_and_not_overwritten(tiny_run: tuple[Path, dict]) -> None:
    out, results = tiny_run
    cfg = SMAStudyConfig(**TINY, baselines=False)  # type: ignore[arg-type]
    with pytest.raises(UserError, match="already holds a finished run; pass --force"):
        run(cfg, out)
    again = run(cfg, out, resume=True)  # every phase is reused
    again.pop("wall_s_this_session")
    expected = dict(results)
    expected.pop("wall_s_this_session")
    assert again == expected
    with pytest.raises(UserError, match=r"differs in study\.train_trials \(1 there, 2 now\)"):
        run(SMAStudyConfig(**{**TINY, "train_trials": 2}, baselines=False), out, resume=True)  # type: ignore[arg-type]


def test_cli_command_runs_and_refuses_bad_input(
    tiny_run: tuple[Path, dict], tmp_path: Path
) -> None:
    app = neuromanip.cli.app
    runner = CliRunner()
    help_text = runner.invoke(app, ["sma", "--help"]).output
    assert "--out" in help_text and "--scale" in help_text
    assert all(scale in help_text for scale in SCALES)
    bad = runner.invoke(app, ["sma", "--out", str(tmp_path / "x"), "--scale", "huge"])
    assert bad.exit_code == 2 and "--scale" in bad.output
    bad = runner.invoke(app, ["sma", "--out", str(tmp_path / "y"), "--set", "move_duty=3"])
    assert bad.exit_code == 2 and "move_duty" in bad.output
    # the same options as the fixture's run, resumed: the command reuses every phase
    out, results = tiny_run
    args = ["sma", "--out", str(out), "--no-baselines", "--resume"]
    for key, value in TINY.items():
        text = json.dumps(list(value)) if isinstance(value, tuple) else json.dumps(value)
        args += ["--set", f"{key}={text}"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "reused" in result.output  # progress lines name the reused phases
    assert f"Fig. 11 max |error| {results['max_abs_error_deg']:.2f} deg" in result.output


def test_the_scales_are_the_ones_reproduce_runs() -> None:
    # one vocabulary: `neuromanip sma --scale S` and `reproduce --scale S` build the same
    for scale in SCALES:
        assert config_for(scale) == getattr(SMAStudyConfig, scale)()
    smoke, quick, paper = SMAStudyConfig.smoke(), SMAStudyConfig.quick(), SMAStudyConfig.paper()
    assert (smoke.train_trials, smoke.fig11_ambients_c, smoke.baselines) == (1, (25.0,), False)
    assert (quick.step_s, quick.fig11_ambients_c, quick.baselines) == (3.0, (20.0, 35.0), True)
    assert paper.fig11_ambients_c == (15.0, 20.0, 25.0, 30.0, 35.0) and paper.train_trials == 15


def test_knob_ranges_are_checked_on_the_field() -> None:
    with pytest.raises(UserError, match=r"fig11_ambients_c=70.0 is outside"):
        SMAStudyConfig(fig11_ambients_c=(20.0, 70.0))
    with pytest.raises(UserError, match="at least one temperature"):
        SMAStudyConfig(fig11_ambients_c=())
    with pytest.raises(UserError, match="must be a list of numbers"):
        SMAStudyConfig(svd_thresholds=0.1)  # type: ignore[arg-type]
    assert SMAStudyConfig(svd_thresholds=[0, 0.5]).svd_thresholds == (0.0, 0.5)  # type: ignore[arg-type]
