"""Beyond the paper: a hardness class met late, the classified RPN against the
multiple-hidden-layer RPN (section 2.3: the classified RPN "has to relearn by adding
unattached neurons into the network and start from scratch"; the multiple-layer RPN
makes "only synaptic weight adjustment ... for the existing neurons").

Each class c is held out in turn. Both learners first learn the other classes
(``rpn_iterations`` grasps each, interleaved, the true class given), then meet c: the
classified RPN adds a fresh set of synapses for it (the restart), the ML-RPN
(``nets.ml_rpn.MLRPN``) adds only c's prototype and keeps every weight. Then c is
grasped up to ``learner_iterations`` times.

Criterion: P(choosing an action of c's paper optimum, ``expected_reward.py``) ≥ 97.5 %
(the seed's rate, ``claims.OPTIMAL_RATE``); its iterations are the grasps of c before
the learner first meets it (0: at once, before any grasp of c). Reported per learner:
the median over runs × held classes (None when fewer than half reach it within
``learner_iterations``), the fraction that reach it, and P(paper optimum), P(no slip),
P(strict optimum) before the first grasp of c and after 15.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from neuromanip.nets.ml_rpn import MLRPN, MLRPNConfig
from neuromanip.nets.rpn import N_GRASP_ACTIONS, ClassifiedRPN, GraspLearner, RPNConfig
from neuromanip.studies.grasp.claims import OPTIMAL_RATE
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.replay import Replay

GOALS = ("paper", "no_slip", "optimal")
"""The goals recorded on the held class, in curve order."""
NEW_CLASS_STREAM = 61
"""The replay stream of the experiment (the seed-literal one of before used 60)."""
NEW_CLASS_CRITERION = (
    "new hardness class learnt: P(an action of its paper optimum) >= 0.975; counted in "
    "grasps of the new class (0 = before its first), median over runs x held-out classes "
    "(None when fewer than half reach it within learner_iterations); the other classes "
    "learnt first, rpn_iterations grasps each; classified RPN: a fresh set for the class "
    "(restart), multiple-hidden-layer RPN: its weights kept, only the prototype is new"
)

Maker = Callable[[list[int], int, int], tuple[GraspLearner, Callable[[], int]]]
"""(the other classes, the held class, run) -> a learner of the other classes and how it
adds the held one (returning its index)."""


def classified_new_class(rpn: RPNConfig) -> Maker:
    """The classified RPN over the other classes; the held class gets a fresh set."""

    def make(others: list[int], held: int, run: int) -> tuple[GraspLearner, Callable[[], int]]:
        net = ClassifiedRPN(len(others), rpn)
        return net, net.add_class

    return make


def multilayer_new_class(replay: Replay, prototypes: np.ndarray, ml: MLRPNConfig) -> Maker:
    """The ML-RPN over the other classes' prototypes; the held class adds its prototype;
    the initial weights from the run's seeded stream."""

    def make(others: list[int], held: int, run: int) -> tuple[GraspLearner, Callable[[], int]]:
        seed = int(replay.rng(NEW_CLASS_STREAM, 1, run, held).integers(2**63))
        net = MLRPN(prototypes[others], ml, seed=seed)
        return net, lambda: net.add_class(prototypes[held])

    return make


def meet_late(
    learner: GraspLearner,
    add: Callable[[], int],
    replay: Replay,
    held: int,
    others: list[int],
    iterations: tuple[int, int],
    rng: np.random.Generator,
    *,
    mirror: bool = False,
) -> np.ndarray:
    """Learn ``others`` (learner index i is class ``others[i]``) for ``iterations[0]``
    grasps each, add ``held``, grasp it ``iterations[1]`` times; the ``GOALS`` rates on
    ``held`` before each of its grasps and after the last, shape (iterations[1] + 1, 3).
    ``mirror``: the held class's actions reversed (the learner's a is the hand's 7 − a),
    so its optimum differs from the other classes'."""
    pool = replay.pool
    for _ in range(iterations[0]):
        for i, c in enumerate(others):
            obj = int(pool[c][rng.integers(len(pool[c]))])
            a = learner.select(i, rng)
            learner.update(i, a, replay.grasp_once(obj, a, rng, 0.0))
    index = add()
    order = np.arange(N_GRASP_ACTIONS)[::-1] if mirror else np.arange(N_GRASP_ACTIONS)
    masks = [replay.goals[g][held][order] for g in GOALS]
    curve = np.zeros((iterations[1] + 1, len(GOALS)))
    for it in range(iterations[1] + 1):
        p = learner.probabilities(index)
        curve[it] = [p[m].sum() for m in masks]
        if it == iterations[1]:
            break
        obj = int(pool[held][rng.integers(len(pool[held]))])
        a = learner.select(index, rng)
        learner.update(index, a, replay.grasp_once(obj, int(order[a]), rng, 0.0))
    return curve


def first_reaching(curve: np.ndarray, level: float = OPTIMAL_RATE) -> tuple[float | None, float]:
    """Median first index with value ≥ ``level`` over the rows of ``curve`` (runs ×
    classes, iterations), None when fewer than half reach it; and the fraction that do."""
    flat = curve.reshape(-1, curve.shape[-1])
    reached = flat >= level
    hit = reached.any(axis=1)
    first = np.where(hit, reached.argmax(axis=1), np.inf)
    median = float(np.median(first))
    return (median if math.isfinite(median) else None), float(hit.mean())


def _summary(counted: str, rates: str, arr: np.ndarray, k: int) -> dict[str, object]:
    """One learner's keys from its curves (runs, classes, iterations + 1, ``GOALS``):
    ``{counted}_iterations`` (median to the criterion), ``_reached_fraction``,
    ``_iterations_per_class``; ``{rates}_<goal>_at_start`` and ``_after_15``."""
    paper = arr[..., 0]
    median, frac = first_reaching(paper)
    out: dict[str, object] = {
        f"{counted}_iterations": median,
        f"{counted}_reached_fraction": frac,
        f"{counted}_iterations_per_class": [
            first_reaching(paper[:, hi])[0] for hi in range(paper.shape[1])
        ],
        f"{rates}_paper_optimum_at_start": float(paper[:, :, 0].mean()),
        f"{rates}_paper_optimum_after_15": float(paper[:, :, k].mean()),
        f"{rates}_no_slip_at_start": float(arr[:, :, 0, 1].mean()),
        f"{rates}_no_slip_after_15": float(arr[:, :, k, 1].mean()),
        f"{rates}_optimal_after_15": float(arr[:, :, k, 2].mean()),
    }
    return out


def new_class_comparison(
    replay: Replay, config: GraspStudyConfig, makers: dict[str, Maker]
) -> dict[str, object]:
    """Every learner of ``makers`` (by name) on every held-out class, as met and mirrored,
    ``rpn_runs // 4`` runs (at least 1); flat keys ``{name}_new_class[_mirrored]_*`` and
    ``new_class[_mirrored]_{name}_*``."""
    classes = sorted(replay.pool)
    if len(classes) < 2:
        return {}
    runs = max(1, config.rpn_runs // 4)
    k, last = config.rpn_iterations, max(config.learner_iterations, config.rpn_iterations)
    out: dict[str, object] = {"new_class_criterion": NEW_CLASS_CRITERION}
    for tag, mirror in (("", False), ("_mirrored", True)):
        res = {name: np.zeros((runs, len(classes), last + 1, len(GOALS))) for name in makers}
        for run in range(runs):
            for hi, held in enumerate(classes):
                others = [c for c in classes if c != held]
                for ni, name in enumerate(makers):
                    rng = replay.rng(NEW_CLASS_STREAM, 0, run, hi, ni, int(mirror))
                    learner, add = makers[name](others, held, run)
                    res[name][run, hi] = meet_late(
                        learner, add, replay, held, others, (k, last), rng, mirror=mirror
                    )
        for name, arr in res.items():
            out.update(_summary(f"{name}_new_class{tag}", f"new_class{tag}_{name}", arr, k))
    out["new_class_runs"] = runs
    out["new_class_max_iterations"] = last
    return out
