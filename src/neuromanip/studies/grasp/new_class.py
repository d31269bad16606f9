"""Beyond the paper: the classified RPN against the multiple-hidden-layer RPN when a
hardness class appears late.

Each class c is held out in turn: both learners first learn the other classes
(``rpn_iterations`` grasps each), then meet c. The classified RPN starts c from a fresh
set of synapses; the ML-RPN keeps all its weights and only sees c's new prototype.
Reported: P(a non-slipping action) and P(optimal) on c before its first grasp and after
15.
"""

from __future__ import annotations

import numpy as np
import torch

from neuromanip.nets.rpn import ClassifiedRPN, GraspLearner, MultiLayerRPN, RPNConfig
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.replay import Replay

LEARNERS = ("classified", "multilayer")


def _learner(
    name: str, replay: Replay, rpn: RPNConfig, prototypes: np.ndarray, run: int, held_index: int
) -> GraspLearner:
    """A fresh learner of one run; the ML-RPN's weights from a generator seeded by the run
    and the held-out class's index."""
    if name == "classified":
        return ClassifiedRPN(replay.n_classes, rpn)
    gen = torch.Generator().manual_seed(7000 + 31 * run + held_index)
    return MultiLayerRPN(prototypes, rpn, generator=gen)


def _meet_late(
    learner: GraspLearner,
    replay: Replay,
    held: int,
    others: list[int],
    iterations: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """Learn ``others`` first, then class ``held``; (P(no slip), P(optimal)) on ``held``
    before each of its grasps and after the last, shape (iterations + 1, 2)."""
    pool = replay.pool
    for _ in range(iterations):
        for c in others:
            obj = int(pool[c][rng.integers(len(pool[c]))])
            a = learner.select(c, rng)
            learner.update(c, a, replay.grasp_once(obj, a, rng, 0.0))
    curve = np.zeros((iterations + 1, 2))
    for it in range(iterations + 1):
        p = learner.probabilities(held)
        curve[it] = (p[replay.truth.no_slip_ok[held]].sum(), p[replay.truth.optimal[held]])
        if it == iterations:
            break
        obj = int(pool[held][rng.integers(len(pool[held]))])
        a = learner.select(held, rng)
        learner.update(held, a, replay.grasp_once(obj, a, rng, 0.0))
    return curve


def new_class_comparison(
    replay: Replay, config: GraspStudyConfig, rpn: RPNConfig, prototypes: np.ndarray
) -> dict[str, float]:
    """Both learners on every held-out class, ``rpn_runs // 4`` runs (at least 1)."""
    classes = sorted(replay.pool)
    if len(classes) < 2:
        return {}
    runs = max(1, config.rpn_runs // 4)
    k = config.rpn_iterations
    res = {name: np.zeros((runs, len(classes), k + 1, 2)) for name in LEARNERS}
    for run in range(runs):
        for hi, held in enumerate(classes):
            others = [c for c in classes if c != held]
            for ni, name in enumerate(LEARNERS):
                rng = replay.rng(60, run, hi, ni)
                learner = _learner(name, replay, rpn, prototypes, run, hi)
                res[name][run, hi] = _meet_late(learner, replay, held, others, k, rng)
    out = {}
    for name, arr in res.items():
        out[f"new_class_{name}_no_slip_at_start"] = float(arr[:, :, 0, 0].mean())
        out[f"new_class_{name}_no_slip_after_15"] = float(arr[:, :, k, 0].mean())
        out[f"new_class_{name}_optimal_after_15"] = float(arr[:, :, k, 1].mean())
    return out
