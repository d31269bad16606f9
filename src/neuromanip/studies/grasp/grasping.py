"""Stage 4 of the grasp study: the grasping action network (section 2.3).

The classified RPN follows steps 1–8 of the seed (``nets/rpn.py``): RC = M + β r
unclipped, ``epochs_per_iteration`` back-propagation epochs on it per grasp, one grasp
per iteration. Its stochastic action selector is proportional (P = M / Σ M) unless
``RPNConfig`` says otherwise. This stage runs its (η, β) sweep, evaluates the best cell
on fresh runs beside a Boltzmann selector (Lin), Thompson sampling and a softmax policy
gradient (and, beyond the paper, their ``grip_cost`` variants), its sensitivity to the
epochs per iteration, and Figure 7's weights of class 3.

The reward r = −2 S(x) + 1 does not see grip force or crushing, so it cannot rank two
actions that both hold; worse, a light grasp that holds often leaves a finger reading 0
at two levels, which the slip network has seen with slip, so its mean r is below a
firmer grasp's (``mean_reward_per_class_action``,
``classes_where_reward_ranks_optimal_first``). What r can identify is the set of
non-slipping actions: ``no_slip_grasp_rate_after_15``; ``success_grasp_rate_after_15``
(no slip and no crush) and the strict ``optimal_grasp_rate_after_15`` are reported
beside it.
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
    SoftmaxPolicyGradient,
    ThompsonSampling,
)
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.new_class import new_class_comparison
from neuromanip.studies.grasp.replay import Curves, Replay, classified_maker, iterations_to

FIG7_CLASS = 2
"""Figure 7 shows H(x) = 3, the third class (index 2) in our soft-to-hard order."""
FIG7_SETTINGS: tuple[tuple[float, float], ...] = ((0.1, 5.0), (5.0, 0.1), (5.0, 5.0))
"""(β, η) of Figure 7's panels: left β = 0.1, η = 5; middle β = 5, η = 0.1; right both 5
(the seed's caption is cut off after "right:"; "both β and η too large" is what its text
describes for the third case)."""
REWARD_IDENTIFIES = (
    "r = -2 S(x) + 1 sees only slip: it can single out the set of non-slipping actions "
    "(no_slip_grasp_rate_after_15), not the least-force one nor crushing "
    "(success_grasp_rate_after_15 = holding and not crushing); where several actions hold "
    "it cannot rank them, and S(x) is higher on light holding grasps, so r favours firmer ones"
)
WHAT = ("optimal", "success", "no_slip")

Metric = Callable[[dict[str, Any]], None]


@dataclasses.dataclass
class GraspingStage:
    """The stage's results, the learners' curves and Figure 7's weight histories."""

    results: dict[str, Any]
    chosen: RPNConfig
    curves: dict[str, Curves]
    fig7: dict[tuple[float, float], np.ndarray]


def rpn_sweep(
    replay: Replay, config: GraspStudyConfig, rpn: RPNConfig, metric: Metric
) -> tuple[dict[str, Any], RPNConfig]:
    """The (η, β) sweep on tuning runs (stream 1), scored by what the paper's reward can
    see (choosing a non-slipping action); returns the cells and the best cell's RPN."""
    sweep = {}
    best: tuple[float, float, float] | None = None
    for eta in config.rpn_sweep_eta:
        for beta in config.rpn_sweep_beta:
            rpn_cfg = dataclasses.replace(rpn, learning_rate=eta, damping=beta)
            res = replay.run_learner(
                classified_maker(replay.n_classes, rpn_cfg),
                iterations=config.rpn_iterations,
                runs=config.rpn_runs,
                stream=1,
            )
            cell = {name: float(res[name][..., -1].mean()) for name in WHAT}
            sweep[f"eta{eta:g}_beta{beta:g}"] = cell
            metric({"stage": "rpn_sweep", "eta": eta, "beta": beta, **cell})
            if best is None or cell["no_slip"] > best[0]:
                best = (cell["no_slip"], eta, beta)
    assert best is not None
    _, eta, beta = best
    return sweep, dataclasses.replace(rpn, learning_rate=eta, damping=beta)


def learners(
    n_classes: int, chosen: RPNConfig, grip_cost: float
) -> dict[str, tuple[Callable[[int], GraspLearner], float]]:
    """The compared learners by name: (factory per run, grip cost of their reward)."""
    boltzmann = dataclasses.replace(chosen, selector="boltzmann")
    out: dict[str, tuple[Callable[[int], GraspLearner], float]] = {
        "rpn": (lambda _r: ClassifiedRPN(n_classes, chosen), 0.0),
        "rpn_boltzmann": (lambda _r: ClassifiedRPN(n_classes, boltzmann), 0.0),
        "thompson": (lambda r: ThompsonSampling(n_classes), 0.0),
        "softmax_pg": (lambda _r: SoftmaxPolicyGradient(n_classes, step=0.5), 0.0),
    }
    if grip_cost > 0:
        out["rpn_grip_cost"] = (lambda _r: ClassifiedRPN(n_classes, chosen), grip_cost)
        out["thompson_grip_cost"] = (lambda r: ThompsonSampling(n_classes), grip_cost)
    return out


def compare_learners(
    replay: Replay, config: GraspStudyConfig, chosen: RPNConfig, metric: Metric
) -> tuple[dict[str, Any], dict[str, Curves]]:
    """Each learner on fresh runs (streams 2, 3, ...): its rates after 15 iterations and
    the iterations it takes to reach 97.5 %."""
    k = config.rpn_iterations
    out: dict[str, Any] = {}
    curves: dict[str, Curves] = {}
    made = learners(replay.n_classes, chosen, config.grip_cost)
    for stream, (name, (make, cost)) in enumerate(made.items()):
        res = replay.run_learner(
            make,
            iterations=config.learner_iterations,
            runs=config.rpn_runs,
            stream=2 + stream,
            grip_cost=cost,
        )
        curves[name] = res
        for what in WHAT:
            med, frac = iterations_to(res[what])
            out[f"{name}_{what}_rate_after_15"] = float(res[what][..., k].mean())
            out[f"{name}_iterations_to_975_{what}"] = med
            out[f"{name}_reached_975_{what}_fraction"] = frac
        metric(
            {"stage": "learner", "learner": name, "optimal": out[f"{name}_optimal_rate_after_15"]}
        )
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


def _summary(
    config: GraspStudyConfig, chosen: RPNConfig, out: dict[str, Any], main: Curves
) -> dict[str, Any]:
    """The headline entries: the chosen RPN and its rates after 15 iterations."""
    k = config.rpn_iterations
    classes = list(main["classes"])
    return {
        "rpn_learning_rate": chosen.learning_rate,
        "rpn_damping": chosen.damping,
        "rpn_epochs_per_iteration": chosen.epochs_per_iteration,
        "rpn_selector": chosen.selector,
        "rpn_runs": config.rpn_runs,
        "optimal_grasp_rate_after_15": out["rpn_optimal_rate_after_15"],
        "success_grasp_rate_after_15": out["rpn_success_rate_after_15"],
        "no_slip_grasp_rate_after_15": out["rpn_no_slip_rate_after_15"],
        "optimal_grasp_rate_after_15_per_class": main["optimal"][..., k]
        .mean(axis=0)
        .round(4)
        .tolist(),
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
) -> GraspingStage:
    """The integrated loop: the classified RPN's sweep, the learners, the epochs sweep,
    Figure 7's weights, and the classified against the multiple-hidden-layer RPN on a
    class met late (``prototypes``: the hardness neurons' weights)."""
    out: dict[str, Any] = {"paper_reward_identifies": REWARD_IDENTIFIES}
    out.update(replay.reward_table())
    sweep, chosen = rpn_sweep(replay, config, rpn, metric)
    rates, curves = compare_learners(replay, config, chosen, metric)
    out.update(rates)
    out["rpn_epochs_sweep"] = epochs_sweep(replay, config, chosen)
    out["rpn_sweep"] = sweep
    out.update(_summary(config, chosen, out, curves["rpn"]))
    fig7 = fig7_weights(replay, rpn, config.rpn_iterations)
    out.update(new_class_comparison(replay, config, chosen, prototypes))
    return GraspingStage(out, chosen, curves, fig7)
