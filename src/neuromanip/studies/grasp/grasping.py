"""Stage 4 of the grasp study: the grasping action network (section 2.3).

The classified RPN follows steps 1–8 of the seed (``nets/rpn.py``): RC = M + β r
unclipped, ``epochs_per_iteration`` back-propagation epochs on it per grasp, one grasp
per iteration. The seed names a stochastic action selector but not its rule; both
readings are run, proportional (P = M / Σ M) and Boltzmann (Lin), each with its own
(η, β) from the sweep over Figure 7's grid on tuning runs (stream 1, never measured),
and ``tune_selector`` takes the one with the higher tuning score as the study's RPN.
The score is the paper's own goal: P(the action r ranks best), ``expected_reward.py``.
On fresh runs (streams 2, 3, ...) the stage measures both selectors, Thompson sampling
and a softmax policy gradient, the epochs-per-iteration sensitivity, and Figure 7's
weights of class 3.

The goals counted (``Replay.goals``): "paper", the actions tied for the highest expected
r (the paper's optimum: ``paper_optimum_rate_after_15``) and "paper_top" (only those at
the highest estimate); "no_slip" (``non_slipping_rate_after_15``); "success" (no slip,
no crush); and "optimal", the strict least-force holding grasp of ``ground_truth.py``
(``strict_optimum_rate_after_15``), which r = −2 S(x) + 1 cannot single out: it does
not see grip force, and the slip network reads light holding grasps as slipping. Beyond
the paper, the study's RPN also learns from r − λ g (g the grip reading) and from the
camera's slip label − λ g, with the λ of ``expected_reward.grip_scan``. Last, the
multiple-hidden-layer RPN of Figure 6 (``multilayer.py``): its own tuning and measuring
streams, the rate by the paper's definition beside the classified RPN's, and a new
hardness class learnt by weight adjustment against the classified RPN's restart.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from neuromanip.nets.rpn import (
    ClassifiedRPN,
    GraspLearner,
    RPNConfig,
    Selector,
    SoftmaxPolicyGradient,
    ThompsonSampling,
)
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.multilayer import multilayer_study
from neuromanip.studies.grasp.replay import Curves, Replay, classified_maker, iterations_to

FIG7_CLASS = 2
"""Figure 7 shows H(x) = 3, the third class (index 2) in our soft-to-hard order."""
FIG7_SETTINGS: tuple[tuple[float, float], ...] = ((0.1, 5.0), (5.0, 0.1), (5.0, 5.0))
"""(β, η) of Figure 7's panels: left β = 0.1, η = 5; middle β = 5, η = 0.1; right both 5
(the seed's caption is cut off after "right:"; "both β and η too large" is what its text
describes for the third case)."""
REWARD_IDENTIFIES = (
    "r = -2 S(x) + 1 sees only slip: the action it ranks best is the paper's optimum "
    "(paper_optimum_rate_after_15, the actions tied for the highest expected r); it cannot "
    "single out the least-force one nor see crushing (strict_optimum_rate_after_15), and "
    "S(x) is higher on light holding grasps, so r favours firmer ones"
)
WHAT = ("optimal", "success", "no_slip", "paper", "paper_top")
SELECTORS: tuple[Selector, ...] = ("proportional", "boltzmann")
"""The two readings of the seed's stochastic action selector, both always measured."""
SELECTOR_LEARNER = {"proportional": "rpn", "boltzmann": "rpn_boltzmann"}
TUNING_GOAL = "paper"
"""What the tuning runs score: P(an action tied for the highest expected r)."""

Metric = Callable[[dict[str, Any]], None]
LearnerSpec = tuple[Callable[[int], GraspLearner], float, bool]
"""A learner's factory per run, the grip cost λ of its reward, and whether its slip term
is the camera's label."""


@dataclasses.dataclass
class GraspingStage:
    """The stage's results, the learners' curves and Figure 7's weight histories."""

    results: dict[str, Any]
    chosen: RPNConfig
    curves: dict[str, Curves]
    fig7: dict[tuple[float, float], np.ndarray]


@dataclasses.dataclass
class Tuning:
    """The sweep's outcome: each selector's best RPN and tuning score, the chosen one."""

    sweeps: dict[str, dict[str, Any]]
    tuned: dict[str, RPNConfig]
    scores: dict[str, float]
    selector: str

    @property
    def chosen(self) -> RPNConfig:
        """The study's RPN: the chosen selector with its own (η, β)."""
        return self.tuned[self.selector]


def rpn_sweep(replay: Replay, config: GraspStudyConfig, rpn: RPNConfig, metric: Metric) -> Tuning:
    """The (η, β) sweep of both selectors on tuning runs (stream 1), scored by the paper's
    goal (``TUNING_GOAL``, ties broken by P(no slip)); the selector is the better one
    when ``tune_selector``, else ``rpn.selector``."""
    sweeps: dict[str, dict[str, Any]] = {}
    tuned: dict[str, RPNConfig] = {}
    scores: dict[str, float] = {}
    for selector in SELECTORS:
        sweep = {}
        best: tuple[float, float, float, float] | None = None
        for eta in config.rpn_sweep_eta:
            for beta in config.rpn_sweep_beta:
                rpn_cfg = dataclasses.replace(
                    rpn, learning_rate=eta, damping=beta, selector=selector
                )
                res = replay.run_learner(
                    classified_maker(replay.n_classes, rpn_cfg),
                    iterations=config.rpn_iterations,
                    runs=config.rpn_runs,
                    stream=1,
                )
                cell = {name: float(res[name][..., -1].mean()) for name in WHAT}
                sweep[f"eta{eta:g}_beta{beta:g}"] = cell
                metric({"stage": "rpn_sweep", "selector": selector, "eta": eta, "beta": beta})
                score = (cell[TUNING_GOAL], cell["no_slip"])
                if best is None or score > best[:2]:
                    best = (*score, eta, beta)
        assert best is not None
        sweeps[selector] = sweep
        scores[selector] = best[0]
        tuned[selector] = dataclasses.replace(
            rpn, learning_rate=best[2], damping=best[3], selector=selector
        )
    if config.tune_selector:
        selector = max(SELECTORS, key=lambda name: scores[name])  # a tie: proportional
    else:
        selector = rpn.selector
    return Tuning(sweeps, tuned, scores, selector)


def learners(
    n_classes: int, tuning: Tuning, grip_cost: float, grip_costs: tuple[float, float]
) -> dict[str, LearnerSpec]:
    """The compared learners by name; ``grip_costs``: the λ of the study's RPN with the
    grip-seeing reward, from S(x) and from the camera's slip label."""
    proportional, boltzmann = tuning.tuned["proportional"], tuning.tuned["boltzmann"]
    chosen = tuning.chosen
    out: dict[str, LearnerSpec] = {
        "rpn": (lambda _r: ClassifiedRPN(n_classes, proportional), 0.0, False),
        "rpn_boltzmann": (lambda _r: ClassifiedRPN(n_classes, boltzmann), 0.0, False),
        "thompson": (lambda r: ThompsonSampling(n_classes), 0.0, False),
        "softmax_pg": (lambda _r: SoftmaxPolicyGradient(n_classes, step=0.5), 0.0, False),
    }
    if grip_cost > 0:
        out["rpn_grip_cost"] = (lambda _r: ClassifiedRPN(n_classes, proportional), grip_cost, False)
        out["thompson_grip_cost"] = (lambda r: ThompsonSampling(n_classes), grip_cost, False)
    out["rpn_grip_reward"] = (lambda _r: ClassifiedRPN(n_classes, chosen), grip_costs[0], False)
    out["rpn_vision_grip_reward"] = (
        lambda _r: ClassifiedRPN(n_classes, chosen),
        grip_costs[1],
        True,
    )
    return out


def compare_learners(
    replay: Replay,
    config: GraspStudyConfig,
    tuning: Tuning,
    grip_costs: tuple[float, float],
    metric: Metric,
) -> tuple[dict[str, Any], dict[str, Curves]]:
    """Each learner on fresh runs (streams 2, 3, ...): its rates after 15 iterations and
    the iterations it takes to reach 97.5 %."""
    k = config.rpn_iterations
    out: dict[str, Any] = {}
    curves: dict[str, Curves] = {}
    made = learners(replay.n_classes, tuning, config.grip_cost, grip_costs)
    for stream, (name, (make, cost, vision)) in enumerate(made.items()):
        res = replay.run_learner(
            make,
            iterations=config.learner_iterations,
            runs=config.rpn_runs,
            stream=2 + stream,
            grip_cost=cost,
            vision=vision,
        )
        curves[name] = res
        for what in WHAT:
            med, frac = iterations_to(res[what])
            out[f"{name}_{what}_rate_after_15"] = float(res[what][..., k].mean())
            out[f"{name}_iterations_to_975_{what}"] = med
            out[f"{name}_reached_975_{what}_fraction"] = frac
        metric({"stage": "learner", "learner": name, "paper": out[f"{name}_paper_rate_after_15"]})
    return out, curves


def epochs_sweep(replay: Replay, config: GraspStudyConfig, chosen: RPNConfig) -> dict[str, Any]:
    """Sensitivity to the open number of back-propagation epochs per iteration."""
    k = config.rpn_iterations
    out = {}
    for epochs in sorted({1, chosen.epochs_per_iteration}):
        res = replay.run_learner(
            classified_maker(
                replay.n_classes, dataclasses.replace(chosen, epochs_per_iteration=epochs)
            ),
            iterations=k,
            runs=config.rpn_runs,
            stream=2,
        )
        out[f"epochs{epochs}"] = {name: float(res[name][..., k].mean()) for name in WHAT}
    return out


def fig7_weights(
    replay: Replay, rpn: RPNConfig, iterations: int
) -> dict[tuple[float, float], np.ndarray]:
    """Figure 7: class 3's synaptic weights over ``2 × iterations`` grasps, for each of the
    paper's (β, η) settings (empty when class 3 has no training object)."""
    out: dict[tuple[float, float], np.ndarray] = {}
    pool = replay.pool
    if FIG7_CLASS not in pool:
        return out
    for b, e in FIG7_SETTINGS:
        net = ClassifiedRPN(replay.n_classes, dataclasses.replace(rpn, learning_rate=e, damping=b))
        rng = replay.rng(50, int(b * 10), int(e * 10))
        history = [net.weight[FIG7_CLASS].copy()]
        for _ in range(2 * iterations):
            obj = int(pool[FIG7_CLASS][rng.integers(len(pool[FIG7_CLASS]))])
            action = net.select(FIG7_CLASS, rng)
            net.update(FIG7_CLASS, action, replay.grasp_once(obj, action, rng, 0.0))
            history.append(net.weight[FIG7_CLASS].copy())
        out[(b, e)] = np.array(history)
    return out


def _per_class(curve: np.ndarray, k: int) -> list[float]:
    """A goal's rate after ``k`` iterations per class (mean over runs)."""
    return [round(float(v), 4) for v in curve[..., k].mean(axis=0)]


def _summary(
    config: GraspStudyConfig, tuning: Tuning, out: dict[str, Any], curves: dict[str, Curves]
) -> dict[str, Any]:
    """The headline entries: the study's RPN (the chosen selector) and its rates after 15
    iterations, both selectors' beside them, and the grip-seeing rewards' strict rates."""
    k = config.rpn_iterations
    chosen = tuning.chosen
    name = SELECTOR_LEARNER[tuning.selector]
    main = curves[name]
    classes = list(main["classes"])
    both = {
        f"{key}_{selector}": out[f"{learner}_{what}_rate_after_15"]
        for selector, learner in SELECTOR_LEARNER.items()
        for key, what in (
            ("paper_optimum_rate_after_15", "paper"),
            ("non_slipping_rate_after_15", "no_slip"),
        )
    }
    return {
        "rpn_learning_rate": chosen.learning_rate,
        "rpn_damping": chosen.damping,
        "rpn_epochs_per_iteration": chosen.epochs_per_iteration,
        "rpn_selector": tuning.selector,
        "rpn_selector_tuned": config.tune_selector,
        "rpn_selector_tuning_score": dict(tuning.scores),
        "rpn_tuned": {
            s: {"learning_rate": c.learning_rate, "damping": c.damping}
            for s, c in tuning.tuned.items()
        },
        "rpn_runs": config.rpn_runs,
        # The paper's goal (section 2.3.1), its neighbours, and our stricter one.
        "paper_optimum_rate_after_15": out[f"{name}_paper_rate_after_15"],
        "paper_optimum_top_rate_after_15": out[f"{name}_paper_top_rate_after_15"],
        "non_slipping_rate_after_15": out[f"{name}_no_slip_rate_after_15"],
        **both,
        "paper_optimum_rate_after_15_per_class": _per_class(main["paper"], k),
        "strict_optimum_rate_after_15": out[f"{name}_optimal_rate_after_15"],
        "strict_optimum_rate_after_15_grip_reward": out["rpn_grip_reward_optimal_rate_after_15"],
        "strict_optimum_rate_after_15_vision_grip_reward": out[
            "rpn_vision_grip_reward_optimal_rate_after_15"
        ],
        "optimal_grasp_rate_after_15": out[f"{name}_optimal_rate_after_15"],
        "success_grasp_rate_after_15": out[f"{name}_success_rate_after_15"],
        "no_slip_grasp_rate_after_15": out[f"{name}_no_slip_rate_after_15"],
        "optimal_grasp_rate_after_15_per_class": _per_class(main["optimal"], k),
        "optimal_grasp_rate_after_15_fig7_class": float(
            main["optimal"][:, classes.index(FIG7_CLASS), k].mean()
        )
        if FIG7_CLASS in classes
        else None,
    }


def grasping(
    replay: Replay,
    config: GraspStudyConfig,
    rpn: RPNConfig,
    prototypes: np.ndarray,
    metric: Metric,
    grip_costs: tuple[float, float],
) -> GraspingStage:
    """The integrated loop: both selectors' sweeps and the chosen RPN, the learners, the
    epochs sweep, Figure 7's weights, and the multiple-hidden-layer RPN (``multilayer.py``:
    tuned, measured, and against the classified RPN on a class met late; ``prototypes``:
    the hardness neurons' weights;
    ``grip_costs``: the λ of the grip-seeing rewards, from S(x) and from the camera)."""
    out: dict[str, Any] = {"paper_reward_identifies": REWARD_IDENTIFIES}
    out.update(replay.reward_table())
    tuning = rpn_sweep(replay, config, rpn, metric)
    rates, curves = compare_learners(replay, config, tuning, grip_costs, metric)
    out.update(rates)
    out["rpn_epochs_sweep"] = epochs_sweep(replay, config, tuning.chosen)
    out["rpn_sweep"] = tuning.sweeps["proportional"]
    out["rpn_sweep_boltzmann"] = tuning.sweeps["boltzmann"]
    out.update(_summary(config, tuning, out, curves))
    fig7 = fig7_weights(replay, rpn, config.rpn_iterations)
    out.update(
        multilayer_study(
            replay, config, tuning.chosen, prototypes, out["paper_optimum_rate_after_15"]
        )
    )
    return GraspingStage(out, tuning.chosen, curves, fig7)
