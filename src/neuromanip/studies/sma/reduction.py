"""SVD phase: the trained timing network reduced at each threshold (Eq. 11-13), frozen,
one staircase at 20 C each; its compute per control step."""

from __future__ import annotations

from typing import Any

import torch

from neuromanip.control.svd_reduction import network_complexity, reduce_network
from neuromanip.nets.generalised import GeneralisedNetwork
from neuromanip.studies.sma.bench import Bench, summary
from neuromanip.studies.sma.claims import DESIRED_DEG


def svd(bench: Bench) -> dict[str, Any]:
    """One level per threshold of ``svd_thresholds``: complexity before/after, the error
    bound and the measured output error on 20,000 random inputs, and the tracking."""
    cfg = bench.config
    trained = bench.load_controller("train", batch=cfg.train_hands)
    net = trained.timing_network
    assert isinstance(net, GeneralisedNetwork)
    lo = torch.tensor(trained.timing_low, dtype=torch.float64)
    hi = torch.tensor(trained.timing_high, dtype=torch.float64)
    gen = torch.Generator().manual_seed(cfg.seed)
    grid = lo + (hi - lo) * torch.rand(20_000, 3, generator=gen, dtype=torch.float64)
    with torch.no_grad():
        reference = net(grid)
    levels = []
    for eps in cfg.svd_thresholds:
        reduced, report = reduce_network(net, threshold=eps)
        with torch.no_grad():
            max_err = float((reduced(grid) - reference).abs().max())
        controller = bench.load_controller("train", batch=cfg.train_hands)
        controller.use_networks(timing=reduced, learning=False)
        hand = bench.new_hand(cfg.train_hands, 20.0)
        trials, _, _ = bench.staircases(controller, hand, 1, 20.0)
        ticks = len(DESIRED_DEG) * cfg.step_s / controller.config.control_period_s
        per_tick = controller.network_evaluations / (
            ticks * controller.batch * controller.n_actuators
        )
        layer = report.layers[0]
        levels.append(
            {
                "threshold": eps,
                "complexity_before": report.complexity_before,
                "complexity": report.complexity_after,
                "antecedents": list(layer.antecedents_after),
                "neurons": layer.neurons_after,
                "bound": report.bound,
                "max_output_error": max_err,
                "tracking": summary(trials[0], cfg.band_deg),
                "evaluations_per_joint_per_control_step": per_tick,
                "products_per_joint_per_control_step": per_tick * report.complexity_after,
            }
        )
    return {"svd_levels": levels, "complexity_full": network_complexity(net)}
