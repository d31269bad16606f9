"""The baselines through the same drift and step scenarios: the plain-MLP PWM controller
(trained like ours) and PID on duty."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from neuromanip.studies.sma.bench import Bench
from neuromanip.studies.sma.drift import drift, step
from neuromanip.studies.sma.training import train

PhaseRunner = Callable[[str, Callable[[], dict[str, Any]]], dict[str, Any]]
"""Runs (or reuses) one named phase of the run folder."""


def baselines(bench: Bench, phase: PhaseRunner) -> dict[str, Any]:
    """The ``mlp_pwm`` and ``pid`` blocks of the comparison, each phase through ``phase``
    (in the order mlp_train, mlp_drift, mlp_step, pid_drift, pid_step)."""
    batch = bench.config.train_hands

    def mlp() -> Any:
        return bench.load_controller("mlp_train", network="mlp", batch=batch)

    mlp_train = phase("mlp_train", lambda: train(bench, "mlp", "mlp_train"))
    mlp_pwm = {
        "train": mlp_train,
        "drift": phase("mlp_drift", lambda: drift(bench, mlp())),
        "step": phase("mlp_step", lambda: step(bench, mlp())),
    }
    pid = {
        "drift": phase("pid_drift", lambda: drift(bench, bench.new_pid(batch))),
        "step": phase("pid_step", lambda: step(bench, bench.new_pid(batch))),
    }
    return {"mlp_pwm": mlp_pwm, "pid": pid}
