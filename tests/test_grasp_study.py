"""The grasp study end to end through ``neuromanip grasp`` (a tiny scale, about 25 s, so
marked slow), its run folder, its ours-vs-paper keys, resume and bad input; and the
study's helpers with hand-computed answers (fast)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import neuromanip.cli
from neuromanip.config import at_scale
from neuromanip.errors import UserError
from neuromanip.runs import load_checkpoint, read_jsonl
from neuromanip.studies.grasp.claims import CLAIMS, PAPER
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.data import binary_windows, trial_inputs, window_starts
from neuromanip.studies.grasp.replay import iterations_to
from neuromanip.studies.grasp.slip import best_pattern_accuracy, majority_patterns

TINY = [
    "curl_repeats=1",
    "grasp_repeats=1",
    "new_object_experiments=3",
    "new_object_max_experiments=4",
    "expected_reward_trials=2",
    "slip_hidden_sweep=[6]",
    "slip_seeds=1",
    "slip_max_epochs=300",
    "raw_epochs=30",
    "rpn_runs=2",
    "rpn_sweep_eta=[5.0]",
    "rpn_sweep_beta=[1.0]",
    "learner_iterations=16",
    "epochs=60",
    "max_epochs=3000",
]
REQUIRED = (
    "slip_mean_output_with_slip",
    "slip_mean_output_without_slip",
    "slip_sse_training_trials",
    "slip_ambiguous_trial_fraction",
    "slip_ambiguous_trial_fraction_single_row",
    "slip_mean_output_with_slip_single_row",
    "slip_accuracy",
    "optimal_grasp_rate_after_15",
    "hardness_test_assignment_distance",
    "new_object_retrain_s",
    "new_object_experiments",
    "paper_optimum_rate_after_15",
    "non_slipping_rate_after_15",
    "strict_optimum_rate_after_15",
    "new_object_total_s",
)


def _invoke(*args: str) -> object:
    sets = [item for pair in TINY for item in ("--set", pair)]
    return CliRunner().invoke(neuromanip.cli.app, ["grasp", *args, *sets, "--quiet"])


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("grasp") / "run"
    result = _invoke("--out", str(out), "--seed", "3")
    assert result.exit_code == 0, result.output  # type: ignore[attr-defined]
    assert "paper 0.975" in result.output  # type: ignore[attr-defined]
    return out


@pytest.mark.slow
def test_run_folder_and_required_keys(run: Path) -> None:
    for name in ("config.json", "metrics.jsonl", "results.json", "ours_vs_paper.md"):
        assert (run / name).is_file(), name
    results = json.loads((run / "results.json").read_text())
    for key in REQUIRED:
        assert results.get(key) is not None, key
    for key in (
        "slip_mean_output_with_slip",
        "slip_mean_output_without_slip",
        "optimal_grasp_rate_after_15",
    ):
        assert f"paper_{key}" in results
    assert results["paper_optimal_grasp_rate_after_15"] == PAPER["optimal_grasp_rate_after_15"]
    for claim in CLAIMS:  # the paper's numbers are typed once, in claims.PAPER
        if claim.target is not None:
            assert claim.target in PAPER.values(), claim.key
    assert results["new_object_curls_recorded"] == 3 and results["hardness_neurons"] == 6
    assert 0.0 <= results["slip_accuracy"] <= 1.0
    assert 0.0 <= results["optimal_grasp_rate_after_15"] <= 1.0
    assert len(results["optimal_action_per_class"]) == 6
    for key in (
        "raw_slip_accuracy",
        "raw_slip_detection_delay_ms",
        "thompson_iterations_to_975_no_slip",
        "rpn_boltzmann_optimal_rate_after_15",
        "new_class_multilayer_no_slip_after_15",
        "grasp_optimum_definition",
        "paper_reward_identifies",
        "rpn_epochs_sweep",
        "mean_reward_per_class_action",
        "classes_where_reward_ranks_optimal_first",
        "slip_test_best_possible_accuracy",
        "slip_train_sse_on_trials",
        "paper_optimum_definition",
        "expected_reward_per_class_action",
        "paper_optimum_margin_per_class",
        "rpn_sweep_boltzmann",
        "grip_cost_scan",
        "vision_grip_cost_scan",
        "strict_optimum_rate_after_15_grip_reward",
        "strict_optimum_rate_after_15_vision_grip_reward",
        "new_object_neuron_moves",
    ):
        assert key in results, key
    assert results["expected_reward_trials_per_object_action"] == 2
    # The paper's network can do no better than the majority label of each input pattern.
    assert results["slip_train_accuracy"] <= results["slip_train_best_possible_accuracy"] + 1e-12
    # The strict optimum's mean reward is never above the best action's.
    assert all(
        a <= b + 1e-9
        for a, b in zip(
            results["least_force_holding_mean_reward_per_class"],
            results["best_mean_reward_per_class"],
            strict=True,
        )
    )
    assert set(results["rpn_epochs_sweep"]) == {"epochs1", "epochs10"}
    table = (run / "ours_vs_paper.md").read_text()
    assert "| slip network on the shear rows: mean output with slip (test objects) | 0.9863 |" in (
        table
    )
    assert "| slip network on the shear rows: SSE on its training trials | 0.006 |" in table
    # No detector of the rows' inputs beats their floor; each pattern's trials are counted.
    assert results["slip_sse_training_trials"] >= results["slip_sse_training_trials_floor"] - 1e-9
    patterns = results["slip_shear_patterns"]
    assert sum(map(sum, patterns.values())) == results["slip_shear_train_trials"]
    assert all(len(p) == 6 for p in patterns)
    assert "| the grasp r ranks best (the paper's optimum) chosen after 15" in table
    stages = [r.get("stage") for r in read_jsonl(run / "metrics.jsonl")]
    assert {"data", "hardness", "slip", "rpn_sweep", "learner"} <= set(stages)
    assert {"new_object", "expected_reward"} <= set(stages)
    phases = ("data", "hardness", "new_object", "slip", "ground_truth", "expected_reward")
    for phase in (*phases, "grasping"):
        assert (run / "phases" / f"{phase}.json").is_file(), phase


@pytest.mark.slow
def test_the_headline_is_the_paper_goal_of_the_chosen_selector(run: Path) -> None:
    r = json.loads((run / "results.json").read_text())
    scores = r["rpn_selector_tuning_score"]
    assert r["rpn_selector"] == max(scores, key=scores.get) and r["rpn_selector_tuned"]
    learner = {"proportional": "rpn", "boltzmann": "rpn_boltzmann"}[r["rpn_selector"]]
    assert r["paper_optimum_rate_after_15"] == r[f"{learner}_paper_rate_after_15"]
    assert r["non_slipping_rate_after_15"] == r[f"{learner}_no_slip_rate_after_15"]
    assert r["strict_optimum_rate_after_15"] == r[f"{learner}_optimal_rate_after_15"]
    assert r["strict_optimum_rate_after_15"] == r["optimal_grasp_rate_after_15"]
    assert r["paper_optimum_rate_after_15_proportional"] == r["rpn_paper_rate_after_15"]
    assert r["paper_optimum_rate_after_15_boltzmann"] == r["rpn_boltzmann_paper_rate_after_15"]
    # Ties within noise only add actions: the tied set holds the top set, so its rate is
    # at least the top set's; every class with data has a best action.
    assert r["paper_optimum_rate_after_15"] >= r["paper_optimum_top_rate_after_15"] - 1e-12
    for tied, top in zip(
        r["paper_optimum_actions_per_class"],
        r["paper_optimum_top_actions_per_class"],
        strict=True,
    ):
        assert (tied is None) == (top is None)
        assert tied is None or (top and set(top) <= set(tied))
    lam = r["grip_cost_for_strict_optimum"]
    assert r["grip_reward_classes_ranking_strict_first"] == r["grip_cost_scan"][f"{lam:g}"]["first"]


@pytest.mark.slow
def test_the_new_object_counts_curls_until_its_neuron_settles(run: Path) -> None:
    r = json.loads((run / "results.json").read_text())
    k, moves, tol = (
        r["new_object_experiments"],
        r["new_object_neuron_moves"],
        r["new_object_settle_tolerance"],
    )
    assert 1 <= k <= 4 and len(moves) == r["new_object_curls_to_confirm"] - 1
    if r["new_object_settled"]:  # the 2 moves after curl k are below the tolerance
        assert r["new_object_curls_to_confirm"] == k + 2
        assert all(m < tol for m in moves[k - 1 : k + 1])
    else:
        assert k == r["new_object_curls_to_confirm"] == 4
    assert r["new_object_total_s"] == pytest.approx(8.0 * k + r["new_object_settled_retrain_s"])


@pytest.mark.slow
def test_figures_3_4_7_are_written(run: Path) -> None:
    stems = ("fig3_hardness", "fig4_slip_training", "shear_rows", "fig7_rpn_weights", "curls")
    for stem in (*stems, "learners"):
        for ext in ("png", "svg"):
            assert (run / "figures" / f"{stem}.{ext}").stat().st_size > 1000, stem


@pytest.mark.slow
def test_checkpoints_are_safetensors_and_resume_reuses_the_data(run: Path) -> None:
    tensors, meta = load_checkpoint(run / "checkpoints" / "data.safetensors", kind="grasp-data")
    assert tensors["trials.touch_n"].shape[1:] == (32, 36)  # 31 samples + t = 0, 36 sensors
    assert meta["release_sample"] == 21
    load_checkpoint(run / "checkpoints" / "slip.safetensors", kind="grasp-slip")
    tensors, _ = load_checkpoint(
        run / "checkpoints" / "reward_trials.safetensors", kind="grasp-reward-trials"
    )
    assert tensors["reward.action"].shape == (8 * 8 * 2,)  # 8 objects x 8 actions x 2
    before = json.loads((run / "results.json").read_text())
    again = _invoke("--out", str(run), "--seed", "3")
    assert again.exit_code == 2 and "--force" in again.output  # type: ignore[attr-defined]
    resumed = _invoke("--out", str(run), "--seed", "3", "--resume")
    assert resumed.exit_code == 0, resumed.output  # type: ignore[attr-defined]
    after = json.loads((run / "results.json").read_text())
    assert after["data_wall_s"] == before["data_wall_s"]  # not simulated again
    for key in (
        "slip_accuracy",
        "optimal_grasp_rate_after_15",
        "hardness_test_assignment_distance",
        "paper_optimum_rate_after_15",
        "new_object_experiments",
    ):
        assert after[key] == before[key], key  # seeded: the same numbers
    changed = _invoke("--out", str(run), "--seed", "4", "--resume")
    assert changed.exit_code == 2 and "study.seed" in changed.output  # type: ignore[attr-defined]


def test_bad_input_is_one_line_and_status_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody>")
    result = _invoke("--out", str(tmp_path / "r1"), "--mjcf", str(bad))
    assert result.exit_code == 2 and "not valid MJCF" in result.output  # type: ignore[attr-defined]
    assert not (tmp_path / "r1").exists()  # the MJCF is checked before the folder is claimed
    app = neuromanip.cli.app
    result = CliRunner().invoke(
        app, ["grasp", "--out", str(tmp_path / "r2"), "--set", "rpn_runs=-1"]
    )
    assert result.exit_code == 2 and "rpn_runs" in result.output
    result = CliRunner().invoke(
        app,
        ["grasp", "--out", str(tmp_path / "r4"), "--set", "new_object_settle_patience=20"],
    )
    assert result.exit_code == 2, result.output
    assert "new_object_settle_patience=20 must be below new_object_max_experiments=20" in (
        result.output
    )
    assert not (tmp_path / "r4").exists()
    result = CliRunner().invoke(app, ["grasp", "--out", str(tmp_path / "r3"), "--scale", "huge"])
    assert result.exit_code == 2 and "'huge' is not one of" in result.output
    assert "smoke" in result.output and "paper" in result.output


# --- helpers (fast) ---------------------------------------------------------------------


def test_majority_patterns_label_each_distinct_input_by_its_windows() -> None:
    x = np.array([[1, 1], [1, 1], [1, 1], [0, 1], [0, 1], [0, 0]], dtype=float)
    y = np.array([0, 0, 1, 1, 0, 1], dtype=float)
    patterns, labels, counts = majority_patterns(x, y)
    assert patterns.tolist() == [[0, 0], [0, 1], [1, 1]]
    assert labels.tolist() == [1.0, 1.0, 0.0]  # the tie (0, 1) goes to slip
    assert counts.tolist() == [1, 2, 3]


def test_best_pattern_accuracy_is_the_majority_vote_bound() -> None:
    # (1, 1): 2 no-slip + 1 slip → 2 right; (0, 1): 1 + 1 → 1 right; (0, 0): 1 slip → 1.
    x = np.array([[1, 1], [1, 1], [1, 1], [0, 1], [0, 1], [0, 0]], dtype=float)
    y = np.array([0, 0, 1, 1, 0, 1], dtype=float)
    assert best_pattern_accuracy(x, y) == pytest.approx(4 / 6)
    assert best_pattern_accuracy(x[:3], np.zeros(3)) == 1.0


def test_slip_inputs_from_readings() -> None:
    counts = np.zeros((5, 36), dtype=np.int64)
    counts[0, [2, 10, 20]] = [90, 30, 1]  # fingers 1–3 touched at sample 0
    counts[2, 10] = 50  # only finger2 at sample 2
    counts[2, 24] = 99  # the thumb does not enter
    assert binary_windows(counts, np.array([0])).tolist() == [[1, 1, 1, 0, 1, 0]]
    assert trial_inputs(counts[[0, 2]]).tolist() == [1, 1, 1, 0, 1, 0]
    assert window_starts(31, 21).tolist() == list(range(20, 30))


def test_iterations_to_975() -> None:
    curve = np.array([[[0.1, 0.5, 0.98, 0.99]], [[0.1, 0.2, 0.3, 0.99]], [[0.1, 0.2, 0.3, 0.4]]])
    median, fraction = iterations_to(curve)
    assert median == 3.0 and fraction == pytest.approx(2 / 3)
    assert iterations_to(curve[2:]) == (None, 0.0)


def test_study_config_checks_and_scales() -> None:
    with pytest.raises(UserError, match="rpn_runs"):
        GraspStudyConfig(rpn_runs=0)
    with pytest.raises(UserError, match="slip_hidden_sweep"):
        GraspStudyConfig(slip_hidden_sweep=(0,))
    with pytest.raises(UserError, match="slip_hidden_sweep"):
        GraspStudyConfig(slip_hidden_sweep=())
    paper = GraspStudyConfig.paper(seed=2)
    assert paper.seed == 2 and paper.grasp_repeats > GraspStudyConfig().grasp_repeats
    assert GraspStudyConfig().rpn_iterations == 15
    # The scales reproduce runs and `neuromanip grasp --scale` runs are the same.
    assert GraspStudyConfig.quick() == GraspStudyConfig()
    assert at_scale(GraspStudyConfig, "smoke") == GraspStudyConfig.smoke()
    assert GraspStudyConfig.smoke().rpn_runs == 2 and GraspStudyConfig.smoke().slip_seeds == 1
    assert GraspStudyConfig.paper().rpn_runs == 200
