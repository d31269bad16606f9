"""Reaching study III: one mapping's exact cases, layer transplants, statistics, the whole
study on a seconds-long configuration (with resume), and bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy import stats
from typer.testing import CliRunner

from neuromanip.analysis.projection import transform_observations
from neuromanip.analysis.recording import record_activations
from neuromanip.cli import app
from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.sim.planar_arm import ArmConfig, observation, sample_goals
from neuromanip.studies.project.config import ProjectConfig, config_for_scale
from neuromanip.studies.project.mapping import TargetInputs, flat_activations, map_pair
from neuromanip.studies.project.reuse import reuse_progress
from neuromanip.studies.project.reuse_stats import logrank_p, t_interval, welch
from neuromanip.studies.project.study import run_study
from neuromanip.studies.project.transplant import choose_layers, transplant


def _obs(n_joints: int, episodes: int, steps: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    arm = ArmConfig(n_joints=n_joints)
    angles = rng.uniform(-1.5, 1.5, size=(episodes * steps, n_joints))
    obs = observation(angles, sample_goals(arm, rng, episodes * steps))
    return obs.reshape(episodes, steps, -1).astype(np.float32)


def _inputs(net: MLPEnsemble, n_joints: int) -> TargetInputs:
    fit, val = _obs(n_joints, 20, 10, 0), _obs(n_joints, 20, 10, 1)
    rows = np.arange(fit.shape[0] * fit.shape[1])
    return TargetInputs(fit, val, rows, flat_activations(net, fit), flat_activations(net, val))


def test_reflexive_greedy_mapping_is_exact_and_cka_of_a_network_with_itself_is_one() -> None:
    net = MLPEnsemble(8, [12, 10], 9, seeds=[3])
    inputs = _inputs(net, 3)
    assert np.all(inputs.A_fit.max(axis=0) > 0)  # no silent neuron: C = 1 is exact
    # 200 inputs: λ = 0.5 shrinks as λ = 50 does on the study's 18,000 (the loss is a sum).
    record = map_pair(ProjectConfig(networks=1, reuse=False, lam=0.5), net, net, 3, 3, inputs)
    greedy = record["greedy"]
    assert greedy["normalized_error"] == 0.0 and greedy["saturation"] == 0.0
    assert math.isclose(greedy["coverage"], 1.0, rel_tol=1e-14)
    assert 0.0 < record["linear"]["normalized_error"] < 0.2  # λ > 0 shrinks a little
    np.testing.assert_allclose(np.diag(record["layer_cka"]), 1.0, rtol=1e-10)
    P = np.array(record["layer_projection"])
    assert P.shape == (2, 2) and np.all(np.diag(P) > 0.9)
    assert np.all(np.array(record["layer_error"])[[0, 1], [0, 1]] < 0.2)


def test_cross_arm_mapping_has_both_transforms_and_no_greedy() -> None:
    source = MLPEnsemble(10, [12, 10], 12, seeds=[4])
    target = MLPEnsemble(8, [12, 10], 9, seeds=[5])
    record = map_pair(
        ProjectConfig(networks=1, reuse=False, lam=0.5), source, target, 4, 3, _inputs(target, 3)
    )
    assert set(record) >= {"linear", "linear_naive", "layer_projection", "layer_cka"}
    assert "greedy" not in record
    assert record["linear"] != record["linear_naive"]


@pytest.mark.parametrize(("n_s", "n_t"), [(4, 3), (4, 2), (2, 3), (3, 3)])
def test_transplanted_first_layer_equals_the_naive_input_transform(n_s: int, n_t: int) -> None:
    donor = MLPEnsemble(2 * n_s + 2, [7, 5], 3 * n_s, seeds=[1])
    with torch.no_grad():
        donor.bias(0).normal_()
    base = MLPEnsemble(2 * n_t + 2, [7, 5], 3 * n_t, seeds=[2])
    state = transplant(donor, base.state_dict(), [0], n_s, n_t)
    target = MLPEnsemble.from_state(state, in_dim=2 * n_t + 2, out_dim=3 * n_t)
    obs = _obs(n_t, 3, 4, 7)
    mine = record_activations(target, obs)[0]
    src_obs = transform_observations(obs, source_joints=n_s, method="naive").astype(np.float32)
    theirs = record_activations(donor, src_obs)[0]
    np.testing.assert_allclose(mine, theirs, rtol=1e-5, atol=1e-5)
    # Layers not transplanted keep the base initialisation; the output layer too.
    for key in ("weight1", "bias1", "weight2"):
        torch.testing.assert_close(state[key], base.state_dict()[key])


def test_transplant_copies_a_hidden_layer_exactly() -> None:
    donor = MLPEnsemble(10, [6, 5, 4], 12, seeds=[1])
    base = MLPEnsemble(8, [6, 5, 4], 9, seeds=[2])
    state = transplant(donor, base.state_dict(), [2], 4, 3)
    torch.testing.assert_close(state["weight2"], donor.state_dict()["weight2"])
    torch.testing.assert_close(state["weight0"], base.state_dict()["weight0"])
    with pytest.raises(ValueError, match="does not fit"):
        transplant(MLPEnsemble(10, [6, 3, 4], 12, seeds=[1]), base.state_dict(), [1], 4, 3)


def test_choose_layers_reads_the_diagonal() -> None:
    P = [[0.5, 0.1, 0.0], [0.2, 0.1, 0.3], [0.3, 0.8, 0.7]]
    assert choose_layers(P) == (2, 1)


def test_intervals_match_hand_computation() -> None:
    lo, hi = t_interval(np.array([1.0, 2.0, 3.0]))
    half = 4.30265273 / math.sqrt(3.0)  # t(0.975, 2) = 4.30265273 (tables) · sd 1 / √3
    assert lo is not None and hi is not None
    assert math.isclose(lo, 2.0 - half, rel_tol=1e-8) and math.isclose(hi, 2.0 + half, rel_tol=1e-8)
    x, y = np.array([10.0, 12.0, 14.0, 11.0]), np.array([20.0, 25.0, 22.0])
    w_lo, w_hi, p = welch(x, y)
    ref = stats.ttest_ind(x, y, equal_var=False)
    assert p is not None and math.isclose(p, float(ref.pvalue), rel_tol=1e-10)
    assert w_lo is not None and w_hi is not None and w_lo < x.mean() - y.mean() < w_hi


def _smoke(**overrides: object) -> ProjectConfig:
    base: dict[str, object] = {
        "joints": (2, 3),
        "networks": 1,
        "width": 16,
        "max_steps": 20,
        "budget_episodes": 16,
        "prune_steps": 1,
        "retrain_budget_episodes": 8,
        "prune_sample_episodes": 5,
        "prune_analysis_episodes": 3,
        "fit_episodes": 6,
        "validation_episodes": 6,
        "include_unvalidated": True,
        "dqn_overrides": (("envs_per_network", 4), ("batch_size", 16)),
        "reuse_target_joints": 2,
        "reuse_source_joints": 3,
        "reuse_seeds": 2,
        "reuse_budget_episodes": 8,
    }
    base.update(overrides)
    return ProjectConfig(**base)  # type: ignore[arg-type]


def test_logrank_matches_hand_computation_with_censored_runs() -> None:
    # x passes at 10 and 20, one run censored at the budget 30; no run of y passes.
    # t = 10: 6 at risk, 3 of x, 1 pass: E_x = 1/2, V = 1/2 * 1/2 * 5/5 = 1/4.
    # t = 20: 5 at risk, 2 of x, 1 pass: E_x = 2/5, V = 2/5 * 3/5 * 4/4 = 6/25.
    # Z = (2 - 0.9) / sqrt(0.49) = 11/7, two-sided p = 2 (1 - Phi(11/7)).
    p = logrank_p([10, 20, None], [None, None, None], 30)
    assert p == pytest.approx(2.0 * stats.norm.sf(11.0 / 7.0), rel=1e-12)
    assert logrank_p([10, 20, None], [10, 20, None], 30) == pytest.approx(1.0)
    assert logrank_p([None, None], [None], 30) is None


def test_study_writes_results_and_figures_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "study"
    config = _smoke()
    results = run_study(out, config)
    saved = json.loads((out / "results.json").read_text())
    assert saved["findings"].keys() == results["findings"].keys()
    for key in ("linear_2_3_normalized_error_mean", "linear_3_2_coverage_mean"):
        assert isinstance(saved[key], float)
    assert saved["cells"]["3-2"]["mappings"] == 1 and "2-2" not in saved["cells"]  # M = 1
    assert saved["reflexive"]["greedy_normalized_error"]["mean"] == 0.0
    assert len(saved["cells"]["3-2"]["layer_projection"]) == 6
    assert saved["reuse"]["scratch_episodes_mean"] > 0
    # CKA agreement of the reuse cell, also as a flat number of the study
    assert saved["3_2_cka_vs_projection_all_pairs_rho"] == pytest.approx(
        saved["reuse"]["cka_vs_projection_all_pairs"]["rho"]
    )
    progress = reuse_progress(out, config)
    assert progress["validations"] >= 1 and len(progress["best_episodes_to_validate"]) == 2
    figures = {p.name for p in (out / "figures").iterdir()}
    assert {"fig6b_mappings.png", "fig7_layer_projections.svg", "reuse_cka.png"} <= figures
    assert "reuse_curves.png" in figures
    assert len(progress["curve_episodes"]) == len(progress["all_validated_curve"])
    fraction = saved["reuse"]["best_validated_fraction"]
    assert fraction == 1.0 - saved["reuse"]["best_censored"] / 2
    stamps = {p: p.stat().st_mtime_ns for p in (out / "mappings").iterdir()}
    again = run_study(out, config, figures=False)
    assert {p: p.stat().st_mtime_ns for p in (out / "mappings").iterdir()} == stamps
    assert again["cells"] == results["cells"]
    with pytest.raises(UserError, match=r"differs in project\.lam \(50\.0 there, 5\.0 now\)"):
        run_study(out, _smoke(lam=5.0))
    # The reuse settings may change on resume; the projections are reused.
    resized = run_study(out, _smoke(reuse=False), figures=False)
    assert resized["cells"] == results["cells"] and "reuse" not in resized
    # Only networks that passed again after the last step: none of the smoke networks do.
    passed = run_study(out, _smoke(reuse=False, only_revalidated=True), figures=False)
    assert passed["cells"] == {} and passed["n3_networks_used"] == 0


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"joints": (1, 3)}, "joints=1 is outside"),
        ({"joints": (3, 3)}, "--joints"),
        ({"transform": "clever"}, "transform"),
        ({"lam": -1.0}, "lam=-1.0 is outside"),
        ({"lam": math.inf}, "lam=inf is outside"),
        ({"joints": (2, 3), "reuse_source_joints": 4}, "reuse_"),
        ({"networks": 0}, "networks"),
    ],
)
def test_bad_config_raises_a_clear_user_error(overrides: dict[str, object], message: str) -> None:
    with pytest.raises(UserError, match=message):
        ProjectConfig(**overrides)  # type: ignore[arg-type]


def test_cli_reports_bad_input_in_one_line(tmp_path: Path) -> None:
    runner = CliRunner()
    for args, message in (
        (["--joints", "2,x"], "--joints"),
        (["--scale", "huge"], "--scale"),
        (["--set", "lam=-2"], "lam=-2.0 is outside"),
    ):
        result = runner.invoke(app, ["reach", "project", "--out", str(tmp_path / "o"), *args])
        assert result.exit_code == 2, result.output
        assert message in result.output and "Traceback" not in result.output


def test_scales_are_what_reproduce_ran() -> None:
    """smoke/quick/paper equal reproduce's old configurations; full is reachable."""
    quick = {
        "networks": 1,
        "prune_steps": 1,
        "retrain_budget_episodes": 1000,
        "prune_sample_episodes": 100,
        "prune_analysis_episodes": 20,
        "fit_episodes": 100,
        "validation_episodes": 100,
        "benchmark_lambdas": (),
        "reuse": False,
    }
    smoke = {
        "joints": (2, 3),
        "width": 16,
        "max_steps": 20,
        "budget_episodes": 16,
        "dqn_overrides": (("envs_per_network", 4), ("batch_size", 16)),
        "include_unvalidated": True,
        "prune_sample_episodes": 4,
        "prune_analysis_episodes": 4,
        "retrain_budget_episodes": 8,
        "fit_episodes": 4,
        "validation_episodes": 4,
    }
    assert ProjectConfig.quick() == ProjectConfig(**quick)  # type: ignore[arg-type]
    assert ProjectConfig.smoke() == ProjectConfig(**{**quick, **smoke})  # type: ignore[arg-type]
    assert ProjectConfig.paper() == ProjectConfig(
        networks=5, budget_episodes=70_000, retrain_budget_episodes=70_000
    )
    assert config_for_scale("quick").networks == 1
    assert config_for_scale("full", networks=2).networks == 2
    assert config_for_scale("full").arm_networks == ((2, 1),)
