"""Slip Detection Network: a sigmoid feed-forward network trained by back-propagation
(Matsuoka 1995, section 2.2), and a modern detector on the raw readings.

Paper network (``SlipMLP`` with the defaults)
    Six inputs — the three fingers' readings at two time steps 0.28 s apart, reduced to
    two levels — two hidden layers of six sigmoid units and one sigmoid output ("a four
    layer with two hidden layer feedforward network", 6–6–6–1), trained on the
    sum-squared error until it is at most 0.006. The target is 1 for slip ("detected
    through visual feedback"), 0 for none.

Back-propagation (``backprop_step``), batch form on E = ½ Σ_p (t_p − y_p)²
    forward:   h1 = σ(x W1 + b1),  h2 = σ(h1 W2 + b2),  y = σ(h2 W3 + b3)
    output:    δ3 = (y − t) ⊙ y (1 − y)
    hidden 2:  δ2 = (δ3 W3ᵀ) ⊙ h2 (1 − h2)
    hidden 1:  δ1 = (δ2 W2ᵀ) ⊙ h1 (1 − h1)
    update:    W_l ← W_l − η h_{l−1}ᵀ δ_l,  b_l ← b_l − η Σ_p δ_l   (h0 = x)
    The gradient is summed over the patterns (not averaged), as in Rumelhart, Hinton and
    Williams (1986); η is the paper's learning rate (0.1, 1.01 or 3.0). The reported
    SSE is Σ_p (t_p − y_p)² (twice E), the quantity the paper drives to 0.006.

Initial weights are uniform in ±``init_range`` (0.5; the seed gives none), drawn from a
seeded generator, biases too.

Raw detector (``train_adam``): the same module with other sizes, trained on the binary
cross-entropy by Adam (Kingma and Ba 2015) — the modern baseline of the study.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import torch
from torch import nn

from neuromanip.nets.config import TARGET_SSE as TARGET_SSE
from neuromanip.nets.config import SlipNetConfig as SlipNetConfig

SLIP_INPUTS = 6
"""Three fingers × two time steps."""
PAPER_LEARNING_RATES: tuple[float, ...] = (0.1, 1.01, 3.0)
"""Figure 4's learning rates."""


class SlipMLP(nn.Module):
    """Sigmoid MLP ``n_inputs`` → ``hidden`` … → 1; weights ``w{l}`` (in, out), ``b{l}``."""

    def __init__(
        self,
        n_inputs: int = SLIP_INPUTS,
        hidden: Sequence[int] = (6, 6),
        *,
        generator: torch.Generator | None = None,
        init_range: float = 0.5,
    ) -> None:
        super().__init__()
        self.sizes = (int(n_inputs), *(int(h) for h in hidden), 1)
        gen = generator if generator is not None else torch.Generator().manual_seed(0)
        for layer in range(len(self.sizes) - 1):
            fan_in, fan_out = self.sizes[layer], self.sizes[layer + 1]
            w = (
                torch.rand(fan_in, fan_out, generator=gen, dtype=torch.float64) * 2 - 1
            ) * init_range
            b = (torch.rand(fan_out, generator=gen, dtype=torch.float64) * 2 - 1) * init_range
            self.register_parameter(f"w{layer}", nn.Parameter(w))
            self.register_parameter(f"b{layer}", nn.Parameter(b))

    @property
    def n_layers(self) -> int:
        """Weight layers (3 for the paper's 6–6–6–1)."""
        return len(self.sizes) - 1

    def w(self, layer: int) -> torch.Tensor:
        """Weight of ``layer``, shape (in, out)."""
        return getattr(self, f"w{layer}")

    def b(self, layer: int) -> torch.Tensor:
        """Bias of ``layer``, shape (out,)."""
        return getattr(self, f"b{layer}")

    def activations(self, x: torch.Tensor) -> list[torch.Tensor]:
        """[x, h1, …, y]: the input and every layer's sigmoid output."""
        out = [torch.as_tensor(x, dtype=torch.float64)]
        for layer in range(self.n_layers):
            out.append(torch.sigmoid(out[-1] @ self.w(layer) + self.b(layer)))
        return out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Slip probability S(x) of each input row, shape (B,)."""
        return self.activations(x)[-1][:, 0]

    @torch.no_grad()
    def backprop_step(self, x: torch.Tensor, target: torch.Tensor, learning_rate: float) -> float:
        """One batch back-propagation step on ½ Σ (t − y)²; returns the SSE before it."""
        acts = self.activations(x)
        y = acts[-1]
        t = torch.as_tensor(target, dtype=torch.float64).reshape(-1, 1)
        sse = float(((t - y) ** 2).sum())
        # Output layer: δ = (y − t) σ'(net) with σ' = y (1 − y).
        delta = (y - t) * y * (1 - y)
        for layer in reversed(range(self.n_layers)):
            below = acts[layer]
            grad_w = below.T @ delta
            grad_b = delta.sum(dim=0)
            if layer > 0:
                # Hidden layer: δ_below = (δ Wᵀ) σ'(net_below), with the weights before update.
                delta = (delta @ self.w(layer).T) * below * (1 - below)
            # Gradient descent, summed over the patterns.
            self.w(layer).sub_(learning_rate * grad_w)
            self.b(layer).sub_(learning_rate * grad_b)
        return sse

    def sse(self, x: torch.Tensor, target: torch.Tensor) -> float:
        """Sum-squared error Σ (t − y)² over the rows of ``x``."""
        with torch.no_grad():
            t = torch.as_tensor(target, dtype=torch.float64).reshape(-1)
            return float(((self(x) - t) ** 2).sum())


@dataclasses.dataclass
class TrainResult:
    """History of a back-propagation run."""

    sse: list[float]
    """SSE before each epoch's update (index = epoch)."""
    converged_epoch: int | None
    """First epoch whose SSE was at most the target, or None."""


def train_backprop(
    net: SlipMLP, x: torch.Tensor, target: torch.Tensor, config: SlipNetConfig
) -> TrainResult:
    """Batch back-propagation until SSE ≤ ``target_sse`` or ``max_epochs``."""
    history: list[float] = []
    for epoch in range(config.max_epochs):
        sse = net.backprop_step(x, target, config.learning_rate)
        history.append(sse)
        if sse <= config.target_sse:
            return TrainResult(history, epoch)
    final = net.sse(x, target)
    history.append(final)
    return TrainResult(history, config.max_epochs if final <= config.target_sse else None)


def train_adam(
    net: SlipMLP,
    x: torch.Tensor,
    target: torch.Tensor,
    *,
    epochs: int,
    learning_rate: float = 0.01,
    weight_decay: float = 1e-4,
) -> list[float]:
    """Full-batch Adam on the mean binary cross-entropy; returns the loss per epoch."""
    t = torch.as_tensor(target, dtype=torch.float64).reshape(-1)
    opt = torch.optim.Adam(net.parameters(), lr=learning_rate, weight_decay=weight_decay)
    losses = []
    for _ in range(epochs):
        opt.zero_grad()
        y = net(x).clamp(1e-9, 1 - 1e-9)
        loss = nn.functional.binary_cross_entropy(y, t)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return losses
