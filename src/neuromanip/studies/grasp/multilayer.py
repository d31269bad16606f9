"""The multiple-hidden-layer RPN (section 2.3, Figure 6) in the grasp study: tuned on its
own runs, measured beside the classified RPN, and met with a new hardness class.

``multilayer_study`` is the one call the study makes (``grasping.grasping``):

1. tuning (replay stream ``TUNING_STREAM``, never measured): each design of
   ``nets.ml_rpn`` (``DESIGNS``: Figure 6's action-vector input, and a per-action output
   head) over the (η, β) grid ``SWEEP_ETA`` × ``SWEEP_BETA``, the other knobs at
   ``MLRPNConfig``'s defaults, ``rpn_iterations`` grasps per class, ``rpn_runs // 4``
   runs; scored like the classified RPN's sweep by the paper's goal, P(an action tied
   for the highest expected r) after 15 (ties: P(no slip)). The best cell overall is the
   study's ML-RPN (``multilayer_design``).
2. measuring (stream ``MEASURE_STREAM``, ``rpn_runs`` runs, the loop of the classified
   RPN: ``Replay.run_learner``): both designs with their own (η, β); the rate by the
   paper's definition after 15 iterations (``multilayer_paper_optimum_rate_after_15``),
   compared with the classified RPN's (``classified_paper_optimum_rate_after_15``, the
   study's ``paper_optimum_rate_after_15``); the goal is a difference of at most 0.05
   below it. The seed-literal network (``rpn.MultiLayerRPN``, the classified RPN's
   constants) is measured on the same stream (``rpn_runs // 8`` runs: torch, slower).
3. a control (``classified_control``): the classified RPN with the ML-RPN's RC rule,
   RC clipped to [0, 1] (beyond the seed, which leaves RC unclipped for it), its (η, β)
   tuned the same way: it tells how much of the ML-RPN's lead is its update rule and how
   much the weights it shares between classes.
4. the new hardness class (``new_class.py``): the chosen ML-RPN (weights kept; the
   other design too, ``multilayer_<design>_new_class_*``) against the classified RPN's
   restart (a fresh set, with the study's constants and with the
   control's), iterations to the 97.5 % criterion; also with the new class's actions
   mirrored, so that what the other classes taught points the wrong way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from neuromanip.nets.ml_rpn import MLRPN, Design, MLRPNConfig
from neuromanip.nets.rpn import GraspLearner, MultiLayerRPN, RPNConfig
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.new_class import (
    classified_new_class,
    multilayer_new_class,
    new_class_comparison,
)
from neuromanip.studies.grasp.replay import Replay, classified_maker, iterations_to

DESIGNS: tuple[Design, ...] = ("action_input", "action_head")
SWEEP_ETA: tuple[float, ...] = (0.1, 0.3, 1.0)
SWEEP_BETA: tuple[float, ...] = (0.5, 1.0)
CONTROL_ETA: tuple[float, ...] = (1.0, 5.0, 25.0)
"""η of the clipped classified control (one synapse per action: no hidden layers share
its step, so it needs a larger η than the ML-RPN for the same pull)."""
TUNING_STREAM = 21
MEASURE_STREAM = 22
WEIGHT_STREAM = 70
"""The replay stream seeding each run's initial weights (sub-streams: loop stream, run)."""
GOAL_GAP = 0.05
"""The issue's goal: the ML-RPN's paper-optimum rate at most this far below the classified's."""


def ml_maker(
    replay: Replay, prototypes: np.ndarray, ml: MLRPNConfig, stream: int
) -> Callable[[int], GraspLearner]:
    """Fresh ML-RPNs over every class's prototype, one per run, weights seeded by the
    loop's stream and the run."""

    def make(run: int) -> GraspLearner:
        seed = int(replay.rng(WEIGHT_STREAM, stream, run).integers(2**63))
        return MLRPN(prototypes, ml, seed=seed)

    return make


def seed_literal_maker(
    prototypes: np.ndarray, rpn: RPNConfig, stream: int
) -> Callable[[int], GraspLearner]:
    """The seed-literal ``rpn.MultiLayerRPN`` (sigmoid layers, ½ (RC − M)², RC unclipped)."""

    def make(run: int) -> GraspLearner:
        gen = torch.Generator().manual_seed(9000 + 1000 * stream + run)
        return MultiLayerRPN(prototypes, rpn, generator=gen)

    return make


def _rates(res: dict[str, np.ndarray], k: int) -> dict[str, float]:
    return {g: float(res[g][..., k].mean()) for g in ("paper", "no_slip", "optimal")}


def tune(
    replay: Replay, config: GraspStudyConfig, prototypes: np.ndarray, base: MLRPNConfig
) -> tuple[dict[str, MLRPNConfig], dict[str, float], dict[str, dict[str, float]]]:
    """Each design's best (η, β) on the tuning stream: the configs, their scores and the
    sweep's cells (P(paper optimum), P(no slip) after ``rpn_iterations``)."""
    k = config.rpn_iterations
    runs = max(1, config.rpn_runs // 4)
    best: dict[str, MLRPNConfig] = {}
    scores: dict[str, float] = {}
    sweep: dict[str, dict[str, float]] = {}
    for design in DESIGNS:
        top: tuple[float, float] | None = None
        for eta in SWEEP_ETA:
            for beta in SWEEP_BETA:
                ml = dataclasses.replace(base, design=design, learning_rate=eta, damping=beta)
                res = replay.run_learner(
                    ml_maker(replay, prototypes, ml, TUNING_STREAM),
                    iterations=k,
                    runs=runs,
                    stream=TUNING_STREAM,
                )
                cell = _rates(res, k)
                sweep[f"{design}_eta{eta:g}_beta{beta:g}"] = {
                    "paper": cell["paper"],
                    "no_slip": cell["no_slip"],
                }
                score = (cell["paper"], cell["no_slip"])
                if top is None or score > top:
                    top, best[design] = score, ml
        assert top is not None
        scores[design] = top[0]
    return best, scores, sweep


def classified_control(
    replay: Replay, config: GraspStudyConfig, classified: RPNConfig
) -> tuple[RPNConfig, dict[str, Any]]:
    """The control: the classified RPN with the ML-RPN's RC rule (RC clipped to [0, 1]),
    its (η, β) from ``CONTROL_ETA`` × ``SWEEP_BETA`` on the tuning stream, measured on the
    measuring stream; its config and ``classified_clipped_*`` keys."""
    k = config.rpn_iterations
    top: tuple[float, float] | None = None
    best = classified
    for eta in CONTROL_ETA:
        for beta in SWEEP_BETA:
            cfg = dataclasses.replace(classified, learning_rate=eta, damping=beta, clip_target=True)
            res = replay.run_learner(
                classified_maker(replay.n_classes, cfg),
                iterations=k,
                runs=max(1, config.rpn_runs // 4),
                stream=TUNING_STREAM,
            )
            cell = _rates(res, k)
            if top is None or (cell["paper"], cell["no_slip"]) > top:
                top, best = (cell["paper"], cell["no_slip"]), cfg
    res = replay.run_learner(
        classified_maker(replay.n_classes, best),
        iterations=k,
        runs=config.rpn_runs,
        stream=MEASURE_STREAM,
    )
    rates = _rates(res, k)
    return best, {
        "classified_clipped_tuned": {"learning_rate": best.learning_rate, "damping": best.damping},
        "classified_clipped_paper_optimum_rate_after_15": rates["paper"],
        "classified_clipped_non_slipping_rate_after_15": rates["no_slip"],
    }


def multilayer_study(
    replay: Replay,
    config: GraspStudyConfig,
    classified: RPNConfig,
    prototypes: np.ndarray,
    classified_rate: float,
    base: MLRPNConfig | None = None,
) -> dict[str, Any]:
    """Tune, measure and meet a new class (module docstring); flat results keys.
    ``classified``: the study's classified RPN, ``classified_rate`` its
    ``paper_optimum_rate_after_15``."""
    k = config.rpn_iterations
    best, scores, sweep = tune(replay, config, prototypes, base or MLRPNConfig())
    design = max(DESIGNS, key=lambda d: scores[d])  # a tie: Figure 6's action input
    out: dict[str, Any] = {
        "multilayer_design": design,
        "multilayer_tuning_score": scores,
        "multilayer_sweep": sweep,
        "multilayer_tuned": {
            d: {"learning_rate": c.learning_rate, "damping": c.damping} for d, c in best.items()
        },
        "multilayer_config": dataclasses.asdict(best[design]),
    }
    for d in DESIGNS:
        chosen = d == design
        # Every class rpn_iterations grasps, in turn: later classes start from the
        # weights the earlier ones left (the ML-RPN's transfer), as in the paper's loop.
        res = replay.run_learner(
            ml_maker(replay, prototypes, best[d], MEASURE_STREAM),
            iterations=k,
            runs=config.rpn_runs,
            stream=MEASURE_STREAM,
        )
        rates = _rates(res, k)
        names = [f"multilayer_{d}", "multilayer"] if chosen else [f"multilayer_{d}"]
        for name in names:
            out[f"{name}_paper_optimum_rate_after_15"] = rates["paper"]
            out[f"{name}_non_slipping_rate_after_15"] = rates["no_slip"]
            out[f"{name}_strict_optimum_rate_after_15"] = rates["optimal"]
        if chosen:
            median, frac = iterations_to(res["paper"])
            out["multilayer_iterations_to_975_paper_within_15"] = median
            out["multilayer_reached_975_paper_within_15_fraction"] = frac
            out["multilayer_paper_optimum_rate_after_15_per_class"] = [
                round(float(v), 4) for v in res["paper"][..., k].mean(axis=0)
            ]
    literal = replay.run_learner(
        seed_literal_maker(prototypes, classified, MEASURE_STREAM),
        iterations=k,
        runs=max(1, config.rpn_runs // 8),
        stream=MEASURE_STREAM,
    )
    lit = _rates(literal, k)
    out["multilayer_seed_literal_paper_optimum_rate_after_15"] = lit["paper"]
    out["multilayer_seed_literal_non_slipping_rate_after_15"] = lit["no_slip"]
    out["classified_paper_optimum_rate_after_15"] = classified_rate
    gap = out["multilayer_paper_optimum_rate_after_15"] - classified_rate
    out["multilayer_minus_classified_paper_optimum_rate"] = gap
    out["multilayer_within_goal_of_classified"] = bool(gap >= -GOAL_GAP)
    clipped, clipped_out = classified_control(replay, config, classified)
    out.update(clipped_out)
    makers = {
        "classified": classified_new_class(classified),
        "classified_clipped": classified_new_class(clipped),
        "multilayer": multilayer_new_class(replay, prototypes, best[design]),
    }
    for other in DESIGNS:
        if other != design:
            makers[f"multilayer_{other}"] = multilayer_new_class(replay, prototypes, best[other])
    out.update(new_class_comparison(replay, config, makers))
    return out
