"""Reduced networks: merging clustered neurons (seed 001, Eq. 4) and folding linear layers.

Merging (seed §5). A hidden layer's segmentation C⁽ˡ⁾ replaces every cluster C by one
neuron whose activation ζ_C stands for the whole cluster. The scaling factors of Eq. 4
are taken from the Eq. 2 maxima Z:

    γ_n = Z_n / Σ_{k∈C} Z_k        (n ∈ C, so Σ_{n∈C} γ_n = 1)

and if the neurons of C are positive multiples of each other, z_n = γ_n·ζ_C with
ζ_C = Σ_{n∈C} z_n. Eq. 4 writes ζ_C through any one n ∈ C with the weights
(1/γ_n)·Σ_{m∈D} w_nm·γ_m; the seed lets *all* neurons of the cluster contribute. Here that
is the γ-weighted mean over n ∈ C of Eq. 4's per-neuron weights, in which γ_n cancels:

    ω_CD = Σ_{n∈C} γ_n · (1/γ_n) Σ_{m∈D} w_nm γ_m = Σ_{n∈C} Σ_{m∈D} w_nm γ_m     (Eq. 4)
    β_C  = Σ_{n∈C} b_n                                                         (its bias)
    ζ_C  = ReLU(Σ_D ζ_D ω_CD + β_C)

(w_nm the weight from neuron m to n; stored as ``weight{l}[m, n]``). Inputs are not
clustered (each input is its own D with γ = 1) and the linear output layer keeps its
neurons (ω_kD = Σ_{m∈D} w_km γ_m). Then ζ_C equals Σ_{n∈C} z_n *exactly* whenever the
neurons of each cluster are active together (all pre-activations of a cluster share
their sign) and each cluster's neurons are proportional, z_m = γ_m ζ_D — in particular for
exact positive multiples, on any input.

Silent neurons (Z_n = 0, never active on the recorded data) are removed: they get no
neuron of their own, a cluster made only of silent neurons disappears, and a silent
member of a mixed cluster contributes nothing (γ = 0 and no part in ω_CD, β_C). If every
neuron of a layer is silent, one neuron with zero weights and bias is kept
(``MLPEnsemble`` needs widths ≥ 1); the network's output is then constant.

Folding (beyond the paper: the seed's future work, removing whole layers). If a hidden
layer's ReLU never clips on the recorded data — each neuron is either always ≥ 0
(identity) or always ≤ 0 (zero) — the layer is the linear map h ↦ (h W_l + b_l)·G
(G the 0/1 gate per neuron) and folds into the next layer exactly:
W' = W_l G W_{l+1}, b' = (b_l G) W_{l+1} + b_{l+1}. When it does clip, each neuron's gate
is the better of the two (identity if most of its squared pre-activation mass is
positive), and the fold is an approximation whose output error is reported.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from neuromanip.analysis.clustering import (
    Criterion,
    Reading,
    cluster_tree,
    max_cluster_distances,
    segment_tree,
)
from neuromanip.analysis.distance import activation_distance
from neuromanip.analysis.recording import (
    episode_activations,
    layer_maxima,
    record_activations,
)
from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble


def member_network(net: MLPEnsemble, m: int) -> MLPEnsemble:
    """Member ``m`` of an ensemble as an ensemble of one (a copy)."""
    _check_member(net, m)
    return MLPEnsemble.from_state(net.member_state(m), in_dim=net.in_dim, out_dim=net.out_dim)


def active_clusters(
    groups: Sequence[NDArray[np.int64]], maxima: NDArray[np.float64]
) -> list[NDArray[np.int64]]:
    """The clusters of a layer as Eq. 4 keeps them: each without its silent neurons
    (Z = 0), and silent-only clusters gone; one reduced neuron each, in this order."""
    active = [g[maxima[g] > 0] for g in groups]
    return [g for g in active if g.size > 0]


def merge_member(
    net: MLPEnsemble,
    m: int,
    segmentation: Sequence[Sequence[ArrayLike]],
    maxima: Sequence[ArrayLike],
) -> MLPEnsemble:
    """Eq. 4: the reduced network of member ``m``, one neuron per (non-silent) cluster.

    Args:
        net: the ensemble.
        m: member id.
        segmentation: per hidden layer, the clusters as arrays of neuron indices; they
            must partition the layer's neurons.
        maxima: per hidden layer, Eq. 2's Z (each neuron's maximum recorded activation,
            ≥ 0; 0 marks a silent neuron), which sets the γ of Eq. 4.

    Returns:
        A new ``MLPEnsemble`` with one member, same input and output sizes, hidden width
        per layer = number of clusters with an active neuron (at least 1), in the
        clusters' order. Formula and silent-neuron rule: module docstring.
    """
    _check_member(net, m)
    hidden = net.n_layers - 1
    if len(segmentation) != hidden or len(maxima) != hidden:
        raise UserError(
            f"need one segmentation and one maxima array per hidden layer ({hidden}), got "
            f"{len(segmentation)} and {len(maxima)}"
        )
    # Per hidden layer: S (n_l × k_l) with γ_n in the cluster's column (outgoing side of
    # Eq. 4) and U (n_l × k_l) with 1 for every active member (incoming side).
    gammas: list[NDArray[np.float64]] = []
    ones: list[NDArray[np.float64]] = []
    for layer, (clusters, z_raw) in enumerate(zip(segmentation, maxima, strict=True)):
        width = net.widths[layer]
        z = _check_maxima(z_raw, width, layer)
        active = active_clusters(_check_partition(clusters, width, layer), z)
        k = max(1, len(active))  # an all-silent layer keeps one zero neuron
        s = np.zeros((width, k))
        u = np.zeros((width, k))
        for c, g in enumerate(active):
            s[g, c] = z[g] / z[g].sum()  # γ_n = Z_n / Σ_{k∈C} Z_k
            u[g, c] = 1.0
        gammas.append(s)
        ones.append(u)

    weights, biases = [], []
    for layer in range(net.n_layers):
        w = net.weight(layer)[m].detach().double().numpy()  # (in, out): w[m, n] = w_nm
        b = net.bias(layer)[m].detach().double().numpy()  # (1, out)
        if layer > 0:
            w = gammas[layer - 1].T @ w  # Σ_{m∈D} w_nm γ_m
        if layer < hidden:
            w = w @ ones[layer]  # Eq. 4: ω_CD = Σ_{n∈C} Σ_{m∈D} w_nm γ_m
            b = b @ ones[layer]  # β_C = Σ_{n∈C} b_n
        weights.append(w)
        biases.append(b)
    return _build(net, weights, biases)


@dataclass(frozen=True)
class PruneResult:
    """One reduction step of member m (seed §5): the reduced network and how it came about."""

    net: MLPEnsemble
    """The reduced network (an ensemble of one)."""
    widths_before: tuple[int, ...]
    """Hidden neurons per layer before the step."""
    widths_after: tuple[int, ...]
    """Hidden neurons per layer after the step."""
    segmentation: list[list[NDArray[np.int64]]]
    """Per hidden layer, the clusters (neuron indices) that became one neuron each."""
    distances: list[NDArray[np.float64]]
    """Per hidden layer, the layer-wise Eq. 2 matrix (dimensionless)."""
    trees: list[NDArray[np.float64]]
    """Per hidden layer, SciPy's average-linkage matrix (for dendrograms)."""
    maxima: list[NDArray[np.float64]]
    """Per hidden layer, Eq. 2's Z (maximum activation per neuron; 0 = silent)."""


def prune_member(
    net: MLPEnsemble,
    m: int,
    observations: ArrayLike,
    tau: float,
    *,
    lengths: ArrayLike | None = None,
    criterion: Criterion = "linkage",
    reading: Reading = "layer",
) -> PruneResult:
    """Record → layer-wise Eq. 2 → average-linkage tree → τ segmentation → Eq. 4 merge.

    Args:
        net: the ensemble.
        m: member id to reduce.
        observations: the sample episodes' inputs, ``episodes × steps × obs_dim`` or
            ``members × episodes × steps × obs_dim`` (member m's slice is used).
        tau: threshold fraction τ ∈ [0, 1] of each layer's maximum cluster distance.
        lengths: optional steps actually run per episode (later steps are padding).
        criterion: cluster distance for the threshold (see ``analysis.clustering``).
        reading: which "maximum cluster distance" sets d_τ (``clustering.READINGS``).
    """
    _check_member(net, m)
    obs = np.asarray(observations)
    if obs.ndim == 4:
        if obs.shape[0] != net.members:
            raise UserError(f"observations of shape {obs.shape}: first axis is not the members")
        obs = obs[m]
    recorded = record_activations(net, obs, members=[m])
    acts = episode_activations([r[0] for r in recorded], lengths=lengths)
    sizes = list(net.widths)
    maxima = layer_maxima(acts, sizes)
    distances = activation_distance(acts, layerwise=True, layer_sizes=sizes)
    trees = [cluster_tree(d) for d in distances]
    reference = max_cluster_distances(trees, distances, criterion=criterion, reading=reading)
    segmentation = [
        segment_tree(t, tau, criterion=criterion, max_distance=d)
        for t, d in zip(trees, reference, strict=True)
    ]
    reduced = merge_member(net, m, segmentation, maxima)
    return PruneResult(
        net=reduced,
        widths_before=net.widths,
        widths_after=reduced.widths,
        segmentation=segmentation,
        distances=distances,
        trees=trees,
        maxima=maxima,
    )


@dataclass(frozen=True)
class FoldResult:
    """A hidden layer folded into the next one, and the price on the recorded inputs."""

    net: MLPEnsemble
    """The network with one hidden layer fewer (an ensemble of one)."""
    layer: int
    """Index of the removed hidden layer in the input network."""
    clipped_fraction: float
    """Fraction of (input, neuron) pre-activations where ReLU and the linear stand-in
    differ; 0 means the fold is exact on the recorded inputs."""
    max_abs_error: float
    """max |y_folded − y| over the recorded inputs and outputs (output units)."""
    rel_error: float
    """‖y_folded − y‖_F / ‖y‖_F over the recorded inputs (dimensionless)."""


def fold_layer(net: MLPEnsemble, m: int, layer: int, observations: ArrayLike) -> FoldResult:
    """Fold hidden layer ``layer`` of member ``m`` into the next layer (module docstring).

    Args:
        net: the ensemble.
        m: member id.
        layer: hidden layer index, 0 … ``len(net.widths) − 1``.
        observations: inputs ``(..., obs_dim)`` on which the ReLU's linearity is judged
            and the output error measured.
    """
    _check_member(net, m)
    hidden = net.n_layers - 1
    if not 0 <= layer < hidden:
        raise UserError(f"layer must be a hidden layer 0 … {hidden - 1}, got {layer}")
    x = _inputs(net, observations)
    ws = [net.weight(k)[m].detach().double() for k in range(net.n_layers)]
    bs = [net.bias(k)[m].detach().double() for k in range(net.n_layers)]
    with torch.no_grad():
        h = x
        for k in range(layer):
            h = torch.relu(h @ ws[k] + bs[k])
        pre = h @ ws[layer] + bs[layer]  # (samples, width) pre-activations of the layer
    # Gate per neuron: identity where most of the squared pre-activation mass is ≥ 0.
    pos = (pre.clamp(min=0) ** 2).sum(dim=0)
    neg = (pre.clamp(max=0) ** 2).sum(dim=0)
    gate = (pos >= neg).double()
    clipped = ((pre < 0) & (gate > 0)) | ((pre > 0) & (gate == 0))
    # W' = W_l G W_{l+1}, b' = (b_l G) W_{l+1} + b_{l+1}.
    w_new = (ws[layer] * gate) @ ws[layer + 1]
    b_new = (bs[layer] * gate) @ ws[layer + 1] + bs[layer + 1]
    weights = [w.numpy() for w in ws[:layer]] + [w_new.numpy()]
    weights += [w.numpy() for w in ws[layer + 2 :]]
    biases = [b.numpy() for b in bs[:layer]] + [b_new.numpy()]
    biases += [b.numpy() for b in bs[layer + 2 :]]
    folded = _build(net, weights, biases)
    max_abs, rel = _output_error(_member_output(net, m, x), _member_output(folded, 0, x))
    return FoldResult(
        net=folded,
        layer=layer,
        clipped_fraction=float(clipped.double().mean()),
        max_abs_error=max_abs,
        rel_error=rel,
    )


def fold_layers(
    net: MLPEnsemble, m: int, observations: ArrayLike, *, max_rel_error: float
) -> list[FoldResult]:
    """Greedily fold hidden layers of member ``m`` while the output error stays small.

    Each round tries every remaining hidden layer and keeps the fold whose output is
    closest to the *original* member's on ``observations``; it stops when that relative
    error exceeds ``max_rel_error`` or no hidden layer is left. Returns the accepted folds
    in order, each with its errors against the original member (the last one's ``net``
    is the smallest network). Whether a network still passes validation, possibly after
    retraining, is for the caller to check.
    """
    _check_member(net, m)
    if not max_rel_error >= 0:
        raise UserError(f"max_rel_error must be ≥ 0, got {max_rel_error!r}")
    x = _inputs(net, observations)
    reference = _member_output(net, m, x)
    current = member_network(net, m)
    steps: list[FoldResult] = []
    while current.n_layers > 1:
        trials = []
        for layer in range(current.n_layers - 1):
            trial = fold_layer(current, 0, layer, x.numpy())
            max_abs, rel = _output_error(reference, _member_output(trial.net, 0, x))
            trials.append((rel, max_abs, trial))
        rel, max_abs, best = min(trials, key=lambda item: item[0])
        if rel > max_rel_error:
            break
        steps.append(
            FoldResult(
                net=best.net,
                layer=best.layer,
                clipped_fraction=best.clipped_fraction,
                max_abs_error=max_abs,
                rel_error=rel,
            )
        )
        current = best.net
    return steps


def _member_output(net: MLPEnsemble, m: int, x: torch.Tensor) -> torch.Tensor:
    """Member m's outputs on float64 inputs ``samples × obs_dim``, computed in float64."""
    ws = [net.weight(k)[m].detach().double() for k in range(net.n_layers)]
    bs = [net.bias(k)[m].detach().double() for k in range(net.n_layers)]
    with torch.no_grad():
        return _forward64(ws, bs, x)


def _output_error(reference: torch.Tensor, y: torch.Tensor) -> tuple[float, float]:
    """(max |y − reference|, ‖y − reference‖_F / ‖reference‖_F)."""
    diff = y - reference
    scale = float(torch.linalg.norm(reference))
    rel = float(torch.linalg.norm(diff)) / scale if scale > 0 else float("inf")
    return float(diff.abs().max()), rel


def _forward64(
    ws: Sequence[torch.Tensor], bs: Sequence[torch.Tensor], x: torch.Tensor
) -> torch.Tensor:
    """Float64 forward pass of one member from its weight list."""
    h = x
    for k in range(len(ws) - 1):
        h = torch.relu(h @ ws[k] + bs[k])
    return h @ ws[-1] + bs[-1]


def _inputs(net: MLPEnsemble, observations: ArrayLike) -> torch.Tensor:
    """Observations ``(..., obs_dim)`` as a float64 ``samples × obs_dim`` tensor."""
    obs = np.asarray(observations, dtype=np.float64)
    if obs.ndim < 1 or obs.shape[-1] != net.in_dim:
        raise UserError(f"observations must end in {net.in_dim} inputs, got shape {obs.shape}")
    flat = obs.reshape(-1, net.in_dim)
    if flat.shape[0] == 0:
        raise UserError("observations are empty")
    if not np.isfinite(flat).all():
        raise UserError("observations contain NaN or infinite values")
    return torch.from_numpy(np.ascontiguousarray(flat))


def _build(
    net: MLPEnsemble, weights: Sequence[NDArray[np.float64]], biases: Sequence[NDArray]
) -> MLPEnsemble:
    """An ensemble of one with the given (in, out) weights and (1, out) biases."""
    dtype = net.weight(0).dtype
    state = {}
    for k, (w, b) in enumerate(zip(weights, biases, strict=True)):
        state[f"weight{k}"] = torch.as_tensor(np.asarray(w), dtype=dtype)[None].contiguous()
        state[f"bias{k}"] = torch.as_tensor(np.asarray(b), dtype=dtype).reshape(1, 1, -1)
    return MLPEnsemble.from_state(state, in_dim=net.in_dim, out_dim=net.out_dim)


def _check_member(net: MLPEnsemble, m: int) -> None:
    if not 0 <= int(m) < net.members:
        raise UserError(f"member {m} out of range for an ensemble of {net.members}")


def _check_maxima(z_raw: ArrayLike, width: int, layer: int) -> NDArray[np.float64]:
    z = np.asarray(z_raw, dtype=np.float64)
    if z.shape != (width,):
        raise UserError(f"layer {layer}: maxima must have shape ({width},), got {z.shape}")
    if not np.isfinite(z).all() or (z < 0).any():
        raise UserError(f"layer {layer}: maxima must be finite and ≥ 0")
    return z


def _check_partition(
    clusters: Sequence[ArrayLike], width: int, layer: int
) -> list[NDArray[np.int64]]:
    groups = [np.asarray(c, dtype=np.int64).reshape(-1) for c in clusters]
    flat = np.concatenate(groups) if groups else np.zeros(0, dtype=np.int64)
    if flat.size != width or not np.array_equal(np.sort(flat), np.arange(width)):
        raise UserError(
            f"layer {layer}: the clusters must partition the {width} neurons 0 … {width - 1} "
            "(each exactly once)"
        )
    if any(g.size == 0 for g in groups):
        raise UserError(f"layer {layer}: a cluster is empty")
    return groups
