"""Online retuning of the PWM controller's networks from what each move achieved.

``train_timing``: after a move has settled, (start angle, achieved angle, u) → pulse ×
drive used is an exact example of the inverse model; Eq. 10 (generalised) or an SGD step
(MLP baseline) trains on it. ``train_edges``: the z at a move's onset, or at creep/droop
while holding, is an edge of the hysteresis window at that angle; the other three edges
follow by ``edge_common_mode`` of the same change (and, with ``edge_global_share``, the
wire's edges at every angle first, ``shift_edges``).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor, nn

from neuromanip.control.pwm.config import N_EDGES, FloatArray
from neuromanip.nets.generalised import GeneralisedNetwork, eq10_update
from neuromanip.nets.tanh_mlp import MLPNetwork

Rule = Literal["eq10", "sgd"]


def train_columns(
    net: nn.Module,
    x: Tensor,
    targets: Tensor,
    weights: Tensor,
    *,
    rule: Rule,
    learning_rate: float,
) -> None:
    """One training step towards ``targets`` (batch, out) weighted per entry by ``weights``.

    The error of entry (b, j) counts with weight w_bj (0: not trained); "eq10" is the seed's
    explicit rule on the weighted error, "sgd" the same loss descended by autograd.
    """
    if rule == "eq10":
        assert isinstance(net, GeneralisedNetwork)
        if net.n_layers == 1:
            # one layer: Eq. 10 with the memberships computed once (the same update as
            # eq10_update towards pred + w (targets - pred), one forward pass fewer)
            layer = net.layer(0)
            with torch.no_grad():
                a = layer.memberships(x)
                pred = torch.einsum("bit,ijt->bj", a, layer.consequents)
                h = weights * (targets - pred)  # Eq. 5: the (weighted) output error
                # Eq. 10: B <- B + 2 p h_j A_{i,t}(X_i), summed over the batch
                layer.consequents.add_(2.0 * learning_rate * torch.einsum("bj,bit->ijt", h, a))
            return
        with torch.no_grad():
            pred = net(x)
        eq10_update(net, x, pred + weights * (targets - pred), learning_rate)
        return
    net.zero_grad()
    loss = (weights * (net(x) - targets) ** 2).sum()
    loss.backward()
    with torch.no_grad():
        for p in net.parameters():
            if p.grad is not None:
                p.sub_(learning_rate * p.grad)


def train_timing(
    net: nn.Module,
    x: Tensor,
    col: NDArray[np.int64],
    pulse: FloatArray,
    n_out: int,
    *,
    rule: Rule,
    learning_rate: float,
) -> None:
    """Train output ``col[i]`` of the timing network towards ``pulse[i]`` at input row
    ``x[i]``; several samples for one output count as their average."""
    n = len(col)
    targets = torch.zeros(n, n_out, dtype=torch.float64)
    weights = torch.zeros(n, n_out, dtype=torch.float64)
    counts = np.bincount(col, minlength=n_out)
    rows = torch.arange(n)
    targets[rows, col] = torch.as_tensor(pulse)
    # several samples for one output (hands, or start and onset) count as their average
    weights[rows, col] = torch.as_tensor(1.0 / counts[col])
    train_columns(net, x, targets, weights, rule=rule, learning_rate=learning_rate)


def shift_edges(net: nn.Module, shift: FloatArray) -> None:
    """Add ``shift`` (duty units, one per edge-network output) at every angle: the
    consequents of the constant second input (generalised) or the output bias (MLP)."""
    with torch.no_grad():
        delta = torch.as_tensor(shift)
        if isinstance(net, GeneralisedNetwork):
            # every consequent of the constant second input: its memberships sum to 1
            # (Ruspini), so each output moves by exactly ``shift``
            net.layer(0).consequents[1].add_(delta[:, None])
        else:
            assert isinstance(net, MLPNetwork)
            net.out.bias.add_(delta)


def train_edges(
    net: nn.Module,
    a: NDArray[np.int64],
    angle: FloatArray,
    edge: NDArray[np.int64],
    value: FloatArray,
    n_actuators: int,
    *,
    common_mode: float,
    global_share: float,
    rule: Rule,
    learning_rate: float,
) -> None:
    """Train the edge network: ``value`` for edge ``edge`` of actuator ``a`` at ``angle``;
    the other three edges move by ``common_mode`` of the same change, and ``global_share``
    of the mean change shifts the actuator's edges at every angle first."""
    n_out = N_EDGES * n_actuators
    x = torch.as_tensor(np.stack([angle, np.zeros_like(angle)], axis=1))
    rows = torch.arange(len(a))
    col = torch.as_tensor(a * N_EDGES + edge)
    counts = np.bincount(a, minlength=n_actuators)
    with torch.no_grad():
        pred = net(x)
    if global_share > 0.0:
        # an ambient change moves every edge of a wire alike: that share of the mean
        # measured change shifts the actuator's edges at all angles first
        change = (torch.as_tensor(value) - pred[rows, col]).numpy()
        mean = np.bincount(a, weights=change, minlength=n_actuators)
        shift = np.repeat(global_share * mean / np.maximum(counts, 1), N_EDGES)
        shift_edges(net, shift)
        pred = pred + torch.as_tensor(shift)[None, :]  # every output moved by its shift
    change_t = torch.as_tensor(value) - pred[rows, col]
    targets = pred.clone()
    weights = torch.zeros(len(a), n_out, dtype=torch.float64)
    per = torch.as_tensor(1.0 / counts[a])
    for e in range(N_EDGES):
        cols = torch.as_tensor(a * N_EDGES + e)
        targets[rows, cols] = pred[rows, cols] + common_mode * change_t
        weights[rows, cols] = per
    targets[rows, col] = torch.as_tensor(value)
    train_columns(net, x, targets, weights, rule=rule, learning_rate=learning_rate)
