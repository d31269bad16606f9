"""Training phase: staircases at 20 C from the controller's physical prior."""

from __future__ import annotations

from typing import Any

from neuromanip.control.pwm.config import NetworkKind
from neuromanip.control.pwm.networks import parameter_count
from neuromanip.studies.sma.bench import Bench, summary


def train(bench: Bench, network: NetworkKind, name: str) -> dict[str, Any]:
    """Train a PWM controller with a ``network`` of timing (``train_trials`` staircases
    at 20 C on ``train_hands`` hands) and save it as checkpoint ``name``."""
    cfg = bench.config
    controller = bench.new_pwm(cfg.train_hands, network=network)
    hand = bench.new_hand(cfg.train_hands, 20.0)
    trials, _, _ = bench.staircases(controller, hand, cfg.train_trials, 20.0)
    bench.save_controller(name, controller)
    curve = [summary(t, cfg.band_deg)["max_abs_error_deg"] for t in trials]
    return {
        "max_abs_error_deg_per_trial": curve,
        "final": summary(trials[-1], cfg.band_deg) if trials else {},
        "timing_parameters": parameter_count(controller.timing_network),
        "edge_parameters": parameter_count(controller.edge_network),
    }
