"""The grasp study's learning loop on recorded trials (steps 1–8 of section 2).

The loops replay the recorded trials: each iteration presents an object of the class,
classifies one of its recorded curls (re-sensed with fresh noise) into H(x) (step 1),
lets the learner choose an action (step 2), and replays one recorded trial of that
object and action (steps 3–4). The reward is the paper's r = −2 S(x) + 1 (step 5) with
S(x) the trained slip network's output on the trial's first post-release window; the
learner adjusts itself (steps 6–7) and the loop goes on (step 8).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from neuromanip.nets.rpn import (
    N_GRASP_ACTIONS,
    ClassifiedRPN,
    GraspLearner,
    RPNConfig,
    reward_from_slip,
)
from neuromanip.nets.slip_mlp import SlipMLP
from neuromanip.sim.grasp.tactile import (
    COUNTS_MAX,
    SLIP_LAG_SAMPLES,
    TactileConfig,
    finger_readings,
    force_counts,
)
from neuromanip.studies.grasp.claims import OPTIMAL_RATE
from neuromanip.studies.grasp.data import (
    N_TRAIN,
    OBJECTS,
    GraspData,
    TraceBank,
    stream_rng,
    trial_inputs,
)
from neuromanip.studies.grasp.ground_truth import GroundTruth
from neuromanip.studies.grasp.hardness import HardnessNetwork

REPLAY_DRAWS = 16
"""Noise draws per recorded trial and curl replayed by the learning loops."""

Curves = dict[str, np.ndarray]


def classified_maker(n_classes: int, config: RPNConfig) -> Callable[[int], GraspLearner]:
    """A factory of fresh classified RPNs (one per learning run)."""

    def make(_run: int) -> GraspLearner:
        return ClassifiedRPN(n_classes, config)

    return make


def iterations_to(curve: np.ndarray, level: float = OPTIMAL_RATE) -> tuple[float | None, float]:
    """Median first iteration with P ≥ ``level`` over runs × classes (None when fewer
    than half reach it), and the fraction that reach it."""
    flat = curve.reshape(-1, curve.shape[-1])
    reached = flat >= level
    hit = reached.any(axis=1)
    first = np.where(hit, reached.argmax(axis=1), np.inf)
    median = float(np.median(first))
    return (median if math.isfinite(median) else None), float(hit.mean())


def sense_trials(
    bank: TraceBank, sdn: SlipMLP, tactile: TactileConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Steps 4–5's inputs of every trial of ``bank``, sensed ``REPLAY_DRAWS`` times: S(x)
    on the first post-release window and the mean finger reading at release / 127, each
    of shape (trials, REPLAY_DRAWS)."""
    rows = bank.touch_n[:, [bank.release, bank.release + SLIP_LAG_SAMPLES]]
    slip = np.zeros((len(bank), REPLAY_DRAWS))
    grip = np.zeros((len(bank), REPLAY_DRAWS))
    for d in range(REPLAY_DRAWS):
        counts = force_counts(rows, tactile, rng)
        with torch.no_grad():
            slip[:, d] = sdn(torch.as_tensor(trial_inputs(counts))).numpy()
        grip[:, d] = finger_readings(counts[:, 0]).mean(axis=1) / COUNTS_MAX
    return slip, grip


def truth_goals(truth: GroundTruth) -> dict[str, np.ndarray]:
    """The simulator's goals as (classes, 8) masks: the strict optimum ("optimal", none in
    a class without one), a successful action, a non-slipping action."""
    optimal = np.zeros(truth.success_ok.shape, dtype=bool)
    for c, a in enumerate(truth.optimal):
        if a >= 0:
            optimal[c, a] = True
    return {"optimal": optimal, "success": truth.success_ok, "no_slip": truth.no_slip_ok}


@dataclasses.dataclass
class Replay:
    """The recorded trials and curls as the learners meet them, sensed ``REPLAY_DRAWS``
    times each: S(x) and the mean grip reading per trial, H(x) per curl."""

    seed: int
    n_classes: int
    slip: np.ndarray
    grip: np.ndarray
    seen_class: np.ndarray
    trial_index: dict[tuple[int, int], np.ndarray]
    curl_index: dict[int, np.ndarray]
    truth: GroundTruth
    pool: dict[int, np.ndarray]
    """Training objects per class (classes without objects or optimum are absent)."""
    goals: dict[str, np.ndarray]
    """Per goal, a (classes, 8) mask of the actions that reach it: "optimal" (the strict
    optimum), "success", "no_slip", and the paper's optimum from ``expected_reward.py``:
    "paper" (tied for the highest expected r within noise) and "paper_top" (only the
    actions whose estimate equals the highest)."""

    @classmethod
    def record(
        cls,
        data: GraspData,
        hardness: HardnessNetwork,
        sdn: SlipMLP,
        truth: GroundTruth,
        tactile: TactileConfig,
        seed: int,
        paper_goals: dict[str, np.ndarray],
    ) -> Replay:
        """Sense every recorded trial and curl ``REPLAY_DRAWS`` times with fresh noise;
        ``paper_goals`` holds the "paper" and "paper_top" masks of ``goals``."""
        rng = stream_rng(seed, 45)
        bank = data.trials
        slip, grip = sense_trials(bank, sdn, tactile, rng)
        curls = data.curls
        seen = np.zeros((len(curls), REPLAY_DRAWS), dtype=np.int64)
        for i in range(len(curls)):
            for d in range(REPLAY_DRAWS):
                s = curls.sensed(i, tactile, rng)
                seen[i, d] = hardness.classify(s.counts, s.pots)
        pool: dict[int, np.ndarray] = {}
        for c in range(hardness.n_classes):
            objs = np.flatnonzero(hardness.object_class[:N_TRAIN] == c)
            if len(objs) and truth.optimal[c] >= 0:
                pool[c] = objs
        return cls(
            seed=seed,
            n_classes=hardness.n_classes,
            slip=slip,
            grip=grip,
            seen_class=seen,
            trial_index={
                (o, a): np.flatnonzero((bank.object_index == o) & (bank.action == a))
                for o in range(len(OBJECTS))
                for a in range(N_GRASP_ACTIONS)
            },
            curl_index={o: np.flatnonzero(curls.object_index == o) for o in range(len(OBJECTS))},
            truth=truth,
            pool=pool,
            goals={**truth_goals(truth), **paper_goals},
        )

    def rng(self, *stream: int) -> np.random.Generator:
        """The study's generator of one named stream."""
        return stream_rng(self.seed, *stream)

    def grasp_once(
        self,
        obj: int,
        action: int,
        rng: np.random.Generator,
        grip_cost: float,
        *,
        vision: bool = False,
    ) -> float:
        """Steps 3–5: replay a recorded trial of (object, action); r = −2 S(x) + 1.
        Beyond the paper: minus ``grip_cost`` × the mean finger reading / 127, and with
        ``vision`` the trial's slip label (the camera's "visual feedback") in place of the
        slip network's S(x)."""
        trials = self.trial_index[(obj, action)]
        i = int(trials[rng.integers(len(trials))])
        d = int(rng.integers(REPLAY_DRAWS))
        slip = float(self.truth.trial_slipped[i]) if vision else self.slip[i, d]
        return reward_from_slip(slip) - grip_cost * self.grip[i, d]

    def observe_class(self, obj: int, rng: np.random.Generator) -> int:
        """Step 1's H(x): a recorded curl of the object, sensed afresh, classified."""
        curls = self.curl_index[obj]
        i = int(curls[rng.integers(len(curls))])
        return int(self.seen_class[i, int(rng.integers(REPLAY_DRAWS))])

    def rates(self, learner: GraspLearner, c: int) -> np.ndarray:
        """P(the learner chooses an action reaching each goal) in class ``c``, in the
        order of ``goals``."""
        p = learner.probabilities(c)
        return np.array([p[mask[c]].sum() for mask in self.goals.values()])

    def run_learner(
        self,
        make: Callable[[int], GraspLearner],
        *,
        iterations: int,
        runs: int,
        stream: int,
        grip_cost: float = 0.0,
        vision: bool = False,
    ) -> Curves:
        """Present each class's objects ``iterations`` times per run (steps 1–8); returns
        the ``rates`` of every goal after every iteration, each of shape (runs, classes,
        iterations + 1), and "classes"."""
        classes = sorted(self.pool)
        curves = np.zeros((len(self.goals), runs, len(classes), iterations + 1))
        for run in range(runs):
            learner = make(run)
            rng = self.rng(40, stream, run)
            for ci, c in enumerate(classes):
                curves[:, run, ci, 0] = self.rates(learner, c)
                for it in range(iterations):
                    obj = int(self.pool[c][rng.integers(len(self.pool[c]))])
                    seen = self.observe_class(obj, rng)
                    action = learner.select(seen, rng)
                    r = self.grasp_once(obj, action, rng, grip_cost, vision=vision)
                    learner.update(seen, action, r)
                    curves[:, run, ci, it + 1] = self.rates(learner, c)
        out = {name: curves[i] for i, name in enumerate(self.goals)}
        return {**out, "classes": np.array(classes)}

    def reward_table(self) -> dict[str, Any]:
        """The paper's reward as the learners see it: the mean r = −2 S(x) + 1 of each class
        and action over the replayed training trials, beside the strict optimum's."""
        table = np.full((self.n_classes, N_GRASP_ACTIONS), np.nan)
        for c, objs in self.pool.items():
            for a in range(N_GRASP_ACTIONS):
                rows = np.concatenate([self.trial_index[(int(o), a)] for o in objs])
                table[c, a] = float(np.mean(1.0 - 2.0 * self.slip[rows]))
        classes = sorted(self.pool)
        strict = [float(table[c, self.truth.optimal[c]]) for c in classes]
        best = [float(np.nanmax(table[c])) for c in classes]
        return {
            "mean_reward_per_class_action": table.round(4).tolist(),
            "least_force_holding_mean_reward_per_class": [round(v, 4) for v in strict],
            "best_mean_reward_per_class": [round(v, 4) for v in best],
            "classes_where_reward_ranks_optimal_first": int(
                sum(v >= b - 1e-9 for v, b in zip(strict, best, strict=True))
            ),
        }
