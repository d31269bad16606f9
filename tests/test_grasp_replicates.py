"""Seed replicates of the grasp study: the interval and the aggregation on known values."""

import math

import pytest

from neuromanip.studies.grasp.replicates import aggregate, mean_ci95


def test_mean_ci95_is_the_student_t_interval() -> None:
    # 1..5: mean 3, sample sd sqrt(2.5), t(0.975, 4) = 2.7764451051977987.
    mean, low, high = mean_ci95([1.0, 2.0, 3.0, 4.0, 5.0])
    half = 2.7764451051977987 * math.sqrt(2.5) / math.sqrt(5)
    assert mean == 3.0
    assert low == pytest.approx(3.0 - half, abs=1e-12)
    assert high == pytest.approx(3.0 + half, abs=1e-12)
    assert mean_ci95([0.7]) == (0.7, 0.7, 0.7)
    with pytest.raises(ValueError):
        mean_ci95([])


def test_aggregate_skips_unmeasured_runs_and_keys() -> None:
    runs = [{"a": 1.0, "b": None}, {"a": 3.0, "b": 2.0}, {"a": math.nan}]
    out = aggregate(runs, ["a", "b", "absent"])
    assert out["a_mean"] == 2.0 and out["a_seeds"] == 2
    assert out["b_mean"] == out["b_ci95_low"] == out["b_ci95_high"] == 2.0
    assert out["b_seeds"] == 1
    assert not any(key.startswith("absent") for key in out)


def test_replicate_config_keeps_the_method_and_fixes_the_design_sweeps() -> None:
    from neuromanip.studies.grasp.config import GraspStudyConfig
    from neuromanip.studies.grasp.replicates import replicate_config

    config = GraspStudyConfig.paper(seed=7)
    main = {
        "rpn_tuned": {
            "boltzmann": {"learning_rate": 1.0, "damping": 0.1},
            "proportional": {"learning_rate": 5.0, "damping": 1.0},
        }
    }
    second = replicate_config(config, 2, main)
    assert (second.seed, second.seeds) == (9, 1)
    assert (second.slip_hidden_sweep, second.slip_seeds) == ((6,), 1)
    assert (second.rpn_sweep_eta, second.rpn_sweep_beta) == ((1.0, 5.0), (0.1, 1.0))
    assert second.rpn_runs == config.rpn_runs and second.grasp_repeats == config.grasp_repeats


def test_a_smoke_run_over_two_seeds_reports_the_mean_of_both(tmp_path) -> None:
    import json

    from neuromanip.studies.grasp.claims import CLAIMS, ours_vs_paper_markdown
    from neuromanip.studies.grasp.config import GraspStudyConfig
    from neuromanip.studies.grasp.study import run

    results = run(GraspStudyConfig.smoke(seeds=2), tmp_path / "run")
    replicate = tmp_path / "run" / "replicates" / "seed1"
    saved = json.loads((replicate / "config.json").read_text())["study"]
    assert (saved["seed"], saved["seeds"], saved["slip_hidden_sweep"]) == (1, 1, [6])
    second = json.loads((replicate / "results.json").read_text())
    key = "paper_optimum_rate_after_15"
    assert results[f"{key}_mean"] == pytest.approx((results[key] + second[key]) / 2, abs=1e-15)
    assert results[f"{key}_seeds"] == 2 and results["seeds"] == 2
    assert any(claim.key == key for claim in CLAIMS)
    assert "(2 seeds)" in ours_vs_paper_markdown(results)
    again = run(GraspStudyConfig.smoke(seeds=2), tmp_path / "run", resume=True)
    assert again == results  # finished: reused, replicates included
