"""Hardness Recognition Network: a winner-take-all competitive layer (Matsuoka 1995, 2.1).

"A 2 layer, 6 neuron competitive network is constructed with random initial synaptic
weights and trained": two inputs (the curling features Δt and the maximum force, scaled
to [0, 1]), six output neurons, each with a weight vector in input space. The neuron
whose weights lie nearest (Euclidean) to an input wins; only the winner learns
(standard competitive learning, Rumelhart and Zipser 1985):

    c = argmin_j |x − w_j|,      w_c ← w_c + α (x − w_c)

The class H(x) of an input is the index of its winner. Adding a neuron (for an object
of "dramatically different compliancy") appends one weight vector; retraining then
runs the same rule over old and new inputs.

Initial weights are drawn at random from the training inputs themselves (the usual way
of avoiding dead units that never win; the seed says only "random"). The seed gives no
learning rate; α = 0.05, constant, reaches a stable partition of the paper's "500
epochs" of retraining (each epoch presents every input once, in a seeded random order).
"""

from __future__ import annotations

import torch
from torch import nn

from neuromanip.errors import UserError
from neuromanip.nets.config import N_HARDNESS_NEURONS as N_HARDNESS_NEURONS
from neuromanip.nets.config import CompetitiveConfig as CompetitiveConfig


class CompetitiveLayer(nn.Module):
    """``n_neurons`` weight vectors in an ``n_inputs``-dimensional input space."""

    weight: torch.Tensor

    def __init__(self, n_inputs: int = 2, n_neurons: int = N_HARDNESS_NEURONS) -> None:
        super().__init__()
        if n_inputs < 1 or n_neurons < 1:
            raise ValueError(f"need n_inputs, n_neurons >= 1, got {n_inputs}, {n_neurons}")
        self.register_buffer("weight", torch.zeros(n_neurons, n_inputs, dtype=torch.float64))

    @property
    def n_neurons(self) -> int:
        """Number of neurons (classes)."""
        return int(self.weight.shape[0])

    def init_from_samples(self, x: torch.Tensor, generator: torch.Generator) -> None:
        """Random initial weights: ``n_neurons`` distinct inputs drawn from ``x`` (B, in)."""
        x = torch.as_tensor(x, dtype=torch.float64)
        if x.shape[0] < self.n_neurons:
            raise UserError(
                f"competitive layer: {x.shape[0]} inputs cannot initialise "
                f"{self.n_neurons} neurons; give at least as many inputs as neurons"
            )
        order = torch.randperm(x.shape[0], generator=generator)[: self.n_neurons]
        self.weight.copy_(x[order])

    def distances(self, x: torch.Tensor) -> torch.Tensor:
        """Euclidean distance of each input (B, in) to each neuron: (B, n_neurons)."""
        x = torch.as_tensor(x, dtype=torch.float64)
        return torch.cdist(x.reshape(-1, self.weight.shape[1]), self.weight)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Winning neuron (the class H(x)) of each input, shape (B,)."""
        return self.distances(x).argmin(dim=1)

    def update(self, x: torch.Tensor, learning_rate: float) -> int:
        """One competitive-learning step on a single input (in,); returns the winner."""
        x = torch.as_tensor(x, dtype=torch.float64).reshape(-1)
        # 1. The winner is the neuron nearest to the input.
        winner = int(torch.linalg.vector_norm(self.weight - x, dim=1).argmin())
        # 2. Only the winner moves, a fraction alpha of the way towards the input.
        self.weight[winner] += learning_rate * (x - self.weight[winner])
        return winner

    def fit(
        self,
        x: torch.Tensor,
        *,
        epochs: int,
        learning_rate: float,
        generator: torch.Generator,
    ) -> list[float]:
        """Train for ``epochs`` passes over ``x`` (B, in) in seeded random orders.

        Returns the mean distance of the inputs to their winners after each epoch (the
        quantisation error).
        """
        x = torch.as_tensor(x, dtype=torch.float64)
        errors = []
        for _ in range(epochs):
            for i in torch.randperm(x.shape[0], generator=generator).tolist():
                self.update(x[i], learning_rate)
            errors.append(float(self.distances(x).min(dim=1).values.mean()))
        return errors

    def add_neuron(self, weight: torch.Tensor) -> int:
        """Append one neuron with the given weights; returns its index (the new class)."""
        w = torch.as_tensor(weight, dtype=torch.float64).reshape(1, -1)
        if w.shape[1] != self.weight.shape[1]:
            raise ValueError(f"a neuron needs {self.weight.shape[1]} weights, got {w.shape[1]}")
        self.weight = torch.cat([self.weight, w], dim=0)
        return self.n_neurons - 1

    @classmethod
    def from_weight(cls, weight: torch.Tensor) -> CompetitiveLayer:
        """A layer with the given weights (n_neurons, n_inputs)."""
        w = torch.as_tensor(weight, dtype=torch.float64)
        layer = cls(n_inputs=int(w.shape[1]), n_neurons=int(w.shape[0]))
        layer.weight.copy_(w)
        return layer
