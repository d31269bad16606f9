"""Refit of a reduced network's weights on the sample episodes (beyond seed 001 §5).

Eq. 4 builds the reduced network from the weights alone; it is exact only where the
neurons of a cluster are exactly proportional. ``refit_member`` keeps the reduced
network's shape and its first layer (Eq. 4 is exact there: a reduced neuron's
pre-activation is the sum of its cluster's) and re-solves every later layer, in order,
by least squares on the same sample episodes the clustering used: the weights into
reduced layer l + 1 (or the outputs) are those that map the *reduced* network's layer-l
activations closest to the original network's cluster sums of layer-l + 1
pre-activations, Σ_{n∈C} a_n (for the outputs: the original Q-values), a ridge of
``ridge`` times the mean squared activation keeping the solve well posed. Each layer
sees the reduced network's own earlier layers, so errors do not compound unchecked.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from neuromanip.analysis.merge import _build, _check_member, active_clusters
from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble


def _layers(net: MLPEnsemble, m: int) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Member m's (in, out) weights and (out,) biases per layer, float64."""
    return [
        (
            net.weight(k)[m].detach().double().numpy(),
            net.bias(k)[m].detach().double().numpy().reshape(-1),
        )
        for k in range(net.n_layers)
    ]


def _cluster_sum_matrices(
    segmentation: Sequence[Sequence[ArrayLike]], maxima: Sequence[ArrayLike], widths: Sequence[int]
) -> list[NDArray[np.float64]]:
    """Per hidden layer, U (n_l × k_l): 1 where neuron n is an active member of cluster k."""
    out = []
    for clusters, z_raw, width in zip(segmentation, maxima, widths, strict=True):
        z = np.asarray(z_raw, dtype=np.float64)
        groups = [np.asarray(c, dtype=np.int64).reshape(-1) for c in clusters]
        active = active_clusters(groups, z)
        u = np.zeros((width, max(1, len(active))))
        for c, g in enumerate(active):
            u[g, c] = 1.0
        out.append(u)
    return out


def refit_member(
    original: MLPEnsemble,
    m: int,
    reduced: MLPEnsemble,
    segmentation: Sequence[Sequence[ArrayLike]],
    maxima: Sequence[ArrayLike],
    observations: ArrayLike,
    *,
    ridge: float = 1e-6,
) -> MLPEnsemble:
    """``reduced`` (Eq. 4 of member m of ``original``) with its layers after the first
    refit by least squares on ``observations`` (samples × obs_dim, or any shape ending in
    obs_dim): module docstring. Returns a new ensemble of one of the same widths."""
    _check_member(original, m)
    if reduced.members != 1 or reduced.n_layers != original.n_layers:
        raise UserError("refit_member: reduced must be one member with the original's depth")
    x = np.asarray(observations, dtype=np.float64).reshape(-1, original.in_dim)
    sums = _cluster_sum_matrices(segmentation, maxima, original.widths)
    if [u.shape[1] for u in sums] != list(reduced.widths):
        raise UserError("refit_member: the segmentation does not give the reduced widths")
    orig = _layers(original, m)
    new = _layers(reduced, 0)
    # Original pre-activations a_l of every layer on the samples.
    pre: list[NDArray[np.float64]] = []
    h = x
    for k, (w, b) in enumerate(orig):
        a = h @ w + b
        pre.append(a)
        h = np.maximum(a, 0.0) if k < len(orig) - 1 else a
    weights, biases = [new[0][0]], [new[0][1]]
    zeta = np.maximum(x @ new[0][0] + new[0][1], 0.0)  # reduced layer-0 activations
    for k in range(1, len(orig)):
        target = pre[k] @ sums[k] if k < len(orig) - 1 else pre[k]
        design = np.hstack([zeta, np.ones((zeta.shape[0], 1))])
        gram = design.T @ design
        gram += ridge * max(float(np.mean(design**2)), 1e-12) * len(design) * np.eye(len(gram))
        theta = np.linalg.solve(gram, design.T @ target)
        w, b = theta[:-1], theta[-1]
        weights.append(w)
        biases.append(b)
        zeta = np.maximum(zeta @ w + b, 0.0)
    return _build(reduced, weights, [b.reshape(1, -1) for b in biases])


def output_error(original: MLPEnsemble, reduced: MLPEnsemble, observations: ArrayLike) -> float:
    """Mean squared difference of member 0's outputs (Q-values) of two networks on
    ``observations`` (any shape ending in obs_dim)."""
    x = torch.as_tensor(np.asarray(observations, dtype=np.float32).reshape(1, -1, original.in_dim))
    with torch.no_grad():
        a = original(x.expand(original.members, -1, -1))[0].double()
        b = reduced(x)[0].double()
    return float(((a - b) ** 2).mean())
