"""Configurations of the networks (light: no torch, so the CLI can show their knobs).

``GeneralisedNetConfig`` (``nets.generalised``, seed 002 Fig. 7), ``CompetitiveConfig``
(``nets.competitive``, the hardness network), ``SlipNetConfig`` (``nets.slip_mlp``, the slip
network) and ``RPNConfig`` (``nets.rpn``, the grasping action network); each network's
module re-exports its configuration.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError

N_HARDNESS_NEURONS = 6
"""Seed: "a 2 layer, 6 neuron competitive network"."""
TARGET_SSE = 0.006
"""Seed: "The desired sum-squared network error was set to 0.006"."""
Selector = Literal["proportional", "boltzmann"]


@dataclasses.dataclass(frozen=True)
class GeneralisedNetConfig(Knobs):
    """Shape and training rate of a generalised network (Fig. 7)."""

    hidden: tuple[int, ...] = knob((8,), "widths of the hidden generalised layers (Fig. 7: one)")
    knots: int = knob(7, "antecedent triangles per input of every layer (K >= 2)")
    hidden_low: float = knob(-1.0, "lower end of the hidden layers' antecedent range")
    hidden_high: float = knob(1.0, "upper end of the hidden layers' antecedent range")
    learning_rate: float = knob(
        0.01, "p of Eq. 10 (per sample, on the summed squared error)", range=(0.0, math.inf)
    )
    seed: int = knob(0, "seed of the initial consequents")

    def check(self) -> None:
        """Positive integer widths, K >= 2, and a hidden range that is not empty."""
        owner = "GeneralisedNetConfig"
        if not all(isinstance(w, int) and w >= 1 for w in self.hidden):
            raise UserError(f"{owner}: hidden={self.hidden!r} must be positive integers")
        if not (isinstance(self.knots, int) and self.knots >= 2):
            raise UserError(f"{owner}: knots={self.knots!r} must be an integer of at least 2")
        if not self.hidden_low < self.hidden_high:
            raise UserError(f"{owner}: hidden_low must be below hidden_high")


@dataclasses.dataclass(frozen=True)
class CompetitiveConfig(Knobs):
    """Training constants of the hardness network."""

    n_neurons: int = knob(N_HARDNESS_NEURONS, "competitive neurons (seed: 6)", range=(1, 1000))
    learning_rate: float = knob(0.05, "winner's step alpha towards each input", range=(1e-6, 1.0))
    epochs: int = knob(
        500, "passes over the inputs (seed: 500 epochs to retrain)", range=(0, 10**6)
    )


@dataclasses.dataclass(frozen=True)
class SlipNetConfig(Knobs):
    """Shape and back-propagation constants of the slip network."""

    hidden: tuple[int, ...] = knob((6, 6), "hidden layer widths (seed: two layers of 6)")
    learning_rate: float = knob(
        1.01, "back-propagation rate eta (seed: 1.01 is optimal)", range=(1e-6, 100.0)
    )
    target_sse: float = knob(
        TARGET_SSE, "stop when the sum-squared error is this low", range=(0.0, 1e6)
    )
    max_epochs: int = knob(20000, "give up after this many epochs", range=(1, 10**7))
    init_range: float = knob(0.5, "initial weights uniform in +-init_range", range=(0.0, 10.0))

    def check(self) -> None:
        """Positive hidden widths."""
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise ValueError(f"SlipNetConfig: hidden={self.hidden!r} needs positive widths")


@dataclasses.dataclass(frozen=True)
class RPNConfig(Knobs):
    """Learning constants of the grasping action network."""

    learning_rate: float = knob(5.0, "eta: back-propagation rate of the RPN", range=(0.0, 1000.0))
    damping: float = knob(
        5.0, "beta: the damping constant of RC = M(A) + beta r", range=(0.0, 1000.0)
    )
    epochs_per_iteration: int = knob(
        10,
        "back-propagation epochs on one iteration's RC (seed: 'can be quite small')",
        range=(1, 10**5),
    )
    clip_target: bool = knob(
        False, "beyond the seed: clip RC to the sigmoid's range [0, 1] (makes beta > 1 inert)"
    )
    selector: Selector = knob(  # noqa: RUF009 (a Literal alias, not a call)
        "proportional", "stochastic action selector: proportional (M / sum M) or boltzmann"
    )
    temperature: float = knob(
        0.05, "Boltzmann selector temperature T (merit units)", range=(1e-4, 100.0)
    )
    hidden: tuple[int, ...] = knob((8, 8), "hidden widths of the multiple-hidden-layer RPN")
    init_range: float = knob(
        2.0, "initial hidden weights of the multi-layer RPN, uniform +-: distinct action codes"
    )

    def check(self) -> None:
        """Positive hidden widths."""
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise ValueError(f"RPNConfig: hidden={self.hidden!r} needs positive widths")
