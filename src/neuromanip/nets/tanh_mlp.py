"""A plain one-hidden-layer tanh MLP on inputs scaled to [−1, 1]: the baseline network of
the PWM controller (``PWMConfig(network="mlp")``), in place of its generalised networks.

Weights and biases start uniform in ±0.5, drawn from a generator seeded with ``seed``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn


class MLPNetwork(nn.Module):
    """Plain one-hidden-layer tanh MLP on inputs scaled to [−1, 1] (the baseline)."""

    def __init__(
        self, low: Sequence[float], high: Sequence[float], hidden: int, out: int, seed: int
    ):
        super().__init__()
        gen = torch.Generator().manual_seed(seed)
        self.register_buffer("low", torch.tensor(low, dtype=torch.float64))
        self.register_buffer("high", torch.tensor(high, dtype=torch.float64))
        self.hidden = nn.Linear(len(low), hidden, dtype=torch.float64)
        self.out = nn.Linear(hidden, out, dtype=torch.float64)
        with torch.no_grad():
            for p in self.parameters():
                p.copy_((torch.rand(p.shape, generator=gen, dtype=torch.float64) * 2 - 1) * 0.5)

    low: Tensor
    high: Tensor

    def forward(self, x: Tensor) -> Tensor:
        """(batch, in) -> (batch, out)."""
        scaled = 2.0 * (x - self.low) / (self.high - self.low) - 1.0
        return self.out(torch.tanh(self.hidden(scaled.clamp(-1.0, 1.0))))
