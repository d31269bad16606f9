"""The grasp study's paper-definition pieces with hand-computed answers: the expected-r
estimate and its ties (the paper's optimum), the grip-cost scan, the selector tuning on
a toy world whose best action is known, the rewards a replayed grasp gives, and when the
new object's neuron counts as settled."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from neuromanip.nets.rpn import N_GRASP_ACTIONS, RPNConfig
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.data import N_TRAIN, TraceBank
from neuromanip.studies.grasp.expected_reward import (
    class_estimate,
    grip_scan,
    margins,
    paper_goals,
    tied_best,
)
from neuromanip.studies.grasp.grasping import SELECTOR_LEARNER, rpn_sweep
from neuromanip.studies.grasp.ground_truth import GroundTruth
from neuromanip.studies.grasp.new_object import CURL_S, settled_at
from neuromanip.studies.grasp.replay import REPLAY_DRAWS, Replay, truth_goals

A = N_GRASP_ACTIONS


def _objects(classes: dict[int, int]) -> np.ndarray:
    """Object classes of the training objects (-1: an object of no class here)."""
    out = np.full(N_TRAIN, -1)
    for o, c in classes.items():
        out[o] = c
    return out


def test_class_estimate_weights_objects_equally() -> None:
    # Class 0: object 0 (trials 1, 3 on every action), object 1 (0, 0, 0, 2); class 1: object 2.
    rows = {0: [1.0, 3.0], 1: [0.0, 0.0, 0.0, 2.0], 2: [5.0, 5.0]}
    obj, act, val = [], [], []
    for o, values in rows.items():
        for a in range(A):
            for v in values:
                obj.append(o)
                act.append(a)
                val.append(v + a)
    est = class_estimate(
        np.array(val), np.array(obj), np.array(act), _objects({0: 0, 1: 0, 2: 1}), 3
    )
    # Object means 2 and 0.5: the class mean is their mean, 1.25, not the trials' 1.0.
    assert est.mean[0, 0] == pytest.approx(1.25) and est.mean[0, 7] == pytest.approx(8.25)
    # SE = sqrt(s0² / 2 + s1² / 4) / 2 with s0² = 2, s1² = 1.
    assert est.se[0, 3] == pytest.approx(np.sqrt(2 / 2 + 1 / 4) / 2)
    assert est.mean[1, 2] == 7.0 and est.se[1, 2] == 0.0
    assert est.trials[0].tolist() == [6] * A and est.trials[1].tolist() == [2] * A
    assert np.isnan(est.mean[2]).all() and est.trials[2].sum() == 0


def test_ties_within_two_standard_errors_count_as_best() -> None:
    mean = np.array([[0.9, 0.9, 0.8, 0.5], [0.2, 0.7, 0.6, 0.1], [np.nan] * 4])
    se = np.array([[0.0, 0.0, 0.04, 0.1], [0.0, 0.02, 0.03, 0.0], [np.nan] * 4])
    best = tied_best(mean, se)
    # Row 0: 0.1 below with 2 √(0 + 0.04²) = 0.08 → not tied; 0.4 below vs 0.2 → not.
    assert best[0].tolist() == [True, True, False, False]
    # Row 1: 0.1 below with 2 √(0.02² + 0.03²) = 0.072 → not tied.
    assert best[1].tolist() == [False, True, False, False]
    assert not best[2].any()
    wider = se.copy()
    wider[0, 2] = 0.06  # 2 × 0.06 = 0.12 ≥ 0.1: now tied
    assert tied_best(mean, wider)[0].tolist() == [True, True, True, False]
    # z = 0: only the estimates equal to the highest.
    assert tied_best(mean, wider, z=0.0)[0].tolist() == [True, True, False, False]


def test_margins_of_the_best_over_the_rest() -> None:
    from neuromanip.studies.grasp.expected_reward import Estimate

    mean = np.array([[0.9, 0.9, 0.8, 0.5], [0.7, 0.7, 0.7, 0.7]])
    se = np.array([[0.0, 0.0, 0.03, 0.1], [0.0] * 4])
    est = Estimate(mean, se, np.ones(mean.shape, dtype=np.int64))
    out = margins(est, tied_best(mean, se))
    assert out["expected_reward_best_minus_second_per_class"] == [0.0, 0.0]
    assert out["paper_optimum_margin_per_class"] == [pytest.approx(0.1), None]
    assert out["paper_optimum_margin_se_per_class"] == [pytest.approx(0.03), None]


def test_paper_goals_from_the_results() -> None:
    goals = paper_goals(
        {
            "paper_optimum_actions_per_class": [[6, 7], None, [0]],
            "paper_optimum_top_actions_per_class": [[7], None, [0]],
        },
        3,
    )
    assert np.flatnonzero(goals["paper"][0]).tolist() == [6, 7]
    assert np.flatnonzero(goals["paper_top"][0]).tolist() == [7]
    assert not goals["paper"][1].any() and goals["paper"][2, 0]


def _bank(obj: list[int], act: list[int]) -> TraceBank:
    """A trial bank of which only the object and action indices are read."""
    n = len(obj)
    empty = np.zeros((n, 1))
    return TraceBank(
        object_index=np.array(obj),
        action=np.array(act),
        repeat=np.zeros(n, dtype=np.int64),
        touch_n=empty,
        travel=empty,
        object_m=empty,
        compression_m=empty,
        grip_n=empty,
        release_sample=0,
    )


def test_grip_scan_finds_the_cost_that_ranks_the_light_grasp_first() -> None:
    # One object, class 0; two trials per action. r: actions 0–3 slip (−1), 4 and 5 hold
    # but the slip network doubts 4 (r = 0.6), 6 and 7 hold firmly (r = 1); grip g = a / 10.
    obj = [0] * (2 * A)
    act = [a for a in range(A) for _ in range(2)]
    r = np.array([-1.0 if a < 4 else 0.6 if a == 4 else 1.0 for a in act])
    g = np.array([a / 10 for a in act])
    bank = _bank(obj, act)
    strict = np.array([5])  # the least-force holding grasp
    scan, lam = grip_scan(r, g, bank, _objects({0: 0}), strict, (0.0, 1.0, 2.0, 3.0, 100.0))
    # λ = 0: 5, 6, 7 tie at 1 (5 is not above the others: lead 0); λ = 1: 5's 1 − 0.5 = 0.5
    # leads 6's 0.4 by 0.1; λ = 2: 5's 0 leads 4's and 6's −0.2 by 0.2; λ = 3: 5's −0.5
    # leads 4's −0.6 by 0.1; λ = 100: the slipping a = 0 (−1 − 0) is best, 5 trails by 48.
    assert scan == {
        "0": {"first": 0, "in_best": 1, "lead": 0.0},
        "1": {"first": 1, "in_best": 1, "lead": 0.1},
        "2": {"first": 1, "in_best": 1, "lead": 0.2},
        "3": {"first": 1, "in_best": 1, "lead": 0.1},
        "100": {"first": 0, "in_best": 0, "lead": -48.0},
    }
    assert lam == 2.0  # first in the most classes, with the widest lead


def _toy_replay(best: int, doubt: int) -> Replay:
    """One class, one object, one recorded trial per action: only ``best`` holds; the slip
    network reads ``doubt`` (which slips) as S = 0.25; grip readings a / 10."""
    slip = np.ones((A, REPLAY_DRAWS))
    slip[best] = 0.0
    slip[doubt] = 0.25
    grip = np.tile((np.arange(A) / 10)[:, None], (1, REPLAY_DRAWS))
    ok = np.zeros((1, A), dtype=bool)
    ok[0, best] = True
    truth = GroundTruth(
        success_rate=ok.astype(float),
        hold_rate=ok.astype(float),
        grip_n=np.arange(A, dtype=float)[None],
        optimal=np.array([best]),
        success_ok=ok,
        no_slip_ok=ok,
        results={},
        trial_slipped=np.arange(A) != best,
    )
    return Replay(
        seed=5,
        n_classes=1,
        slip=slip,
        grip=grip,
        seen_class=np.zeros((1, REPLAY_DRAWS), dtype=np.int64),
        trial_index={(0, a): np.array([a]) for a in range(A)},
        curl_index={0: np.array([0])},
        truth=truth,
        pool={0: np.array([0])},
        goals={**truth_goals(truth), "paper": ok, "paper_top": ok},
    )


def test_a_replayed_grasp_gives_the_paper_reward_and_its_variants() -> None:
    replay = _toy_replay(best=3, doubt=5)
    rng = np.random.default_rng(0)
    assert replay.grasp_once(0, 3, rng, 0.0) == 1.0  # step 5: −2 · 0 + 1
    assert replay.grasp_once(0, 5, rng, 0.0) == 0.5  # −2 · 0.25 + 1
    assert replay.grasp_once(0, 5, rng, 0.0, vision=True) == -1.0  # the camera saw it slip
    assert replay.grasp_once(0, 3, rng, 2.0) == pytest.approx(1.0 - 2.0 * 0.3)
    goals = truth_goals(replay.truth)
    assert list(goals) == ["optimal", "success", "no_slip"]
    assert np.flatnonzero(goals["optimal"][0]).tolist() == [3]
    none = dataclasses.replace(replay.truth, optimal=np.array([-1]))
    assert not truth_goals(none)["optimal"].any()  # a class without an optimum has none


def test_the_selector_is_chosen_on_tuning_runs_by_the_paper_goal() -> None:
    replay = _toy_replay(best=3, doubt=5)
    config = GraspStudyConfig.smoke(rpn_runs=4, rpn_sweep_eta=(5.0,), rpn_sweep_beta=(1.0, 5.0))
    seen: list[dict[str, object]] = []
    tuning = rpn_sweep(replay, config, RPNConfig(), seen.append)
    assert set(tuning.scores) == set(SELECTOR_LEARNER) == set(tuning.sweeps)
    assert [r["selector"] for r in seen] == ["proportional"] * 2 + ["boltzmann"] * 2
    for selector, cfg in tuning.tuned.items():
        assert cfg.selector == selector
        cell = tuning.sweeps[selector][f"eta5_beta{cfg.damping:g}"]
        assert tuning.scores[selector] == cell["paper"]  # the best cell's tuning score
        assert all(c["paper"] <= cell["paper"] for c in tuning.sweeps[selector].values())
    # With one action rewarded +1 and the rest −1, Boltzmann (T = 0.05) concentrates on it
    # within 15 grasps; M / Σ M still gives the other seven their share.
    assert tuning.scores["boltzmann"] > tuning.scores["proportional"]
    assert tuning.selector == "boltzmann" and tuning.chosen.selector == "boltzmann"
    fixed = rpn_sweep(
        replay, GraspStudyConfig.smoke(rpn_runs=4, tune_selector=False), RPNConfig(), seen.append
    )
    assert fixed.selector == "proportional"  # RPNConfig's own selector when not tuned
    assert fixed.scores == pytest.approx(
        rpn_sweep(replay, GraspStudyConfig.smoke(rpn_runs=4), RPNConfig(), seen.append).scores
    )


def test_settling_needs_patience_curls_below_the_tolerance() -> None:
    moves = [0.5, 0.04, 0.01, 0.2, 0.01, 0.01]  # moves[j - 2] = |w_j − w_{j−1}|
    assert settled_at(moves, 0.05, 1) == 2  # curl 3 moves it 0.04 < 0.05
    assert settled_at(moves, 0.05, 2) == 2  # curls 3 and 4: 0.04, 0.01
    assert settled_at(moves, 0.05, 3) is None  # curl 5's 0.2 breaks every window
    assert settled_at(moves, 0.005, 1) is None
    assert settled_at([], 0.05, 1) is None
    assert abs(CURL_S - 8.0) < 1e-12  # 3 s curl + 2 s hold + 3 s straighten


def test_new_config_values_are_checked() -> None:
    from neuromanip.errors import UserError

    with pytest.raises(UserError, match="expected_reward_trials"):
        GraspStudyConfig(expected_reward_trials=1)
    with pytest.raises(UserError, match="new_object_settle_patience=5 must be below"):
        GraspStudyConfig(new_object_settle_patience=5, new_object_max_experiments=5)
    with pytest.raises(UserError, match="grip_cost_scan"):
        GraspStudyConfig(grip_cost_scan=())
    smoke, quick, paper = GraspStudyConfig.smoke(), GraspStudyConfig(), GraspStudyConfig.paper()
    assert (
        smoke.expected_reward_trials < quick.expected_reward_trials < paper.expected_reward_trials
    )
    assert quick.new_object_max_experiments > quick.new_object_experiments  # room past 10
