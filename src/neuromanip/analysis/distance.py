"""Neuron-activation distance of Feldotto et al. (2022), Eq. 2, computed as Gram matrices.

Eq. 2 (seed ``001``, section 4)::

    d(n_i, n_j) = 1/|E| · Σ_{E∈E} ‖ z_i^(E) / Z_i − z_j^(E) / Z_j ‖₂

with ``z_i^(E)`` the activation series (one value per step) of neuron i in episode E and
``Z_i`` its maximum activation over all episodes. Activations are post-ReLU, so they are
non-negative, and ``d`` is dimensionless (the series are normalised to [0, 1]).

Speed and memory. Per episode the squared distances of all pairs are one Gram matrix:
with ``x_i = z_i / Z_i`` (a column of the steps × neurons matrix X),
``‖x_i − x_j‖² = ‖x_i‖² + ‖x_j‖² − 2 x_i·x_j``. The whole right-hand side is *one* GEMM
of the augmented matrices ``[−2X; s; 1]ᵀ · [X; 1; s]`` (s the row of squared norms), so
no extra passes are spent on the rank-one terms. Only the upper triangle is computed, in
row panels of about :data:`_PANEL_ELEMENTS` entries (one GEMM call each): each panel is
clamped at 0, square-rooted and added into one float64 neurons × neurons accumulator, so
memory is ``8·N²`` bytes plus one panel (never neurons² × episodes). The episode mean is
taken at the end and the matrix mirrored.

Silent neurons (``Z_i = 0``: never active in any episode) have no defined normalisation;
their normalised series is taken to be all zeros. So two silent neurons are at distance
0, and a silent neuron's distance to an active neuron j is the mean over episodes of
``‖z_j^(E) / Z_j‖₂``, the active neuron's normalised norm. No NaN is produced.

Rounding. The Gram identity cancels: for two identical columns it leaves rounding noise
of order ``u·‖x‖²`` (u = 2⁻⁵³) whose square root (~1e-8) would look like a real distance.
Squared distances are therefore reduced by the identity's rounding-error bound
``c·(‖x_i‖² + ‖x_j‖²)`` with ``c = 4·(T + 2)·u`` (T steps in the episode) before the
clamp at 0. So exact duplicates and positive multiples of a neuron (also float32 ones)
get distance exactly 0, which the τ = 0 clustering relies on; per episode, distances
below ``√(c·(‖x_i‖² + ‖x_j‖²))`` (≤ 2e-6 for T = 60) read as 0, and a distance d moves by
at most ``c·(‖x_i‖² + ‖x_j‖²) / (2d)`` ≤ ``4·(T + 2)·T·u / d`` (2e-9 for T = 60,
d ≥ 1e-3).

Devices. ``device="cpu"`` (the default) runs the numpy panels above. Any other torch
device (cuda, cuda:N) runs the same Gram identity in torch float64 there: per block one
batched GEMM over chunks of equal-length episodes (``xᵀx``, then ``‖x_i‖² + ‖x_j‖² − 2
x_i·x_j`` with the same shrunk norms and clamp), the full block at once, summed over
episodes on the device; the result comes back to the CPU as numpy. The two differ only
by rounding (within 1e-12 on the CPU, ``tests/test_device.py``).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError

if TYPE_CHECKING:
    import torch

#: Target size of one upper-triangle panel (float64 elements, 2²¹ = 16 MiB). Panels are
#: the unit of one GEMM call: smaller panels stay in cache (best with one BLAS thread),
#: larger ones amortise the BLAS threads' start-up (best with several threads, which
#: suffer badly from many small calls on a busy machine); 2²¹ is the measured compromise
#: (640 rows for 3072 neurons, one call per 512-neuron layer).
_PANEL_ELEMENTS = 2**21

#: Rows per step when mirroring the finished upper triangle.
_MIRROR_ROWS = 256

#: Unit roundoff of float64.
_U64 = 2.0**-53

#: Elements of one device chunk's Gram batch (float64, 2²⁴ = 128 MiB): episodes per
#: batched GEMM on a torch device.
_DEVICE_ELEMENTS = 2**24


@overload
def activation_distance(
    acts: Sequence[ArrayLike] | NDArray[Any],
    *,
    layerwise: Literal[False] = False,
    layer_sizes: Sequence[int] | None = None,
    device: str | torch.device = "cpu",
) -> NDArray[np.float64]: ...


@overload
def activation_distance(
    acts: Sequence[ArrayLike] | NDArray[Any],
    *,
    layerwise: Literal[True],
    layer_sizes: Sequence[int],
    device: str | torch.device = "cpu",
) -> list[NDArray[np.float64]]: ...


def activation_distance(
    acts: Sequence[ArrayLike] | NDArray[Any],
    *,
    layerwise: bool = False,
    layer_sizes: Sequence[int] | None = None,
    device: str | torch.device = "cpu",
) -> NDArray[np.float64] | list[NDArray[np.float64]]:
    """Eq. 2 distances between neurons from their activation series.

    Args:
        acts: one array per episode, each ``steps × neurons`` (steps may differ between
            episodes, the neuron count may not), or one ``episodes × steps × neurons``
            array; non-negative, finite activations in the network's activation unit
            (the distance is dimensionless).
        layerwise: False: the all-to-all ``neurons × neurons`` matrix. True: the seed's
            layer-wise variant, only distances between neurons of the same layer, returned
            as a list with one ``n_l × n_l`` matrix per layer (the diagonal blocks of the
            all-to-all matrix; cheaper, since the other blocks are never computed).
        layer_sizes: neurons per layer, in the column order of ``acts``; required for
            ``layerwise=True``, and checked to add up to the neuron count when given.
        device: where the Gram matrices are computed: cpu (numpy panels) or a torch
            device (cuda, cuda:N; module docstring). The result is numpy on the CPU.

    Returns:
        Symmetric float64 matrix (or list of them) with zero diagonal: entry (i, j) is
        ``d(n_i, n_j)`` of Eq. 2. Silent neurons: see the module docstring.

    Raises:
        UserError: an empty episode list, an episode that is not 2-D or has no steps,
            mismatched neuron counts, NaN/inf or negative activations, layer sizes
            that do not fit, or a device that is malformed or not available here.
    """
    on_device = None if isinstance(device, str) and device == "cpu" else _torch_device(device)
    episodes = _check_episodes(acts)
    n = episodes[0].shape[1]
    blocks = _segments(n, layerwise=layerwise, layer_sizes=layer_sizes)

    # Eq. 2: Z_i, the maximum of neuron i over all episodes; silent neurons get scale 0
    # so their normalised series is all zeros (module docstring).
    z_max = np.max([ep.max(axis=0) for ep in episodes], axis=0).astype(np.float64)
    inv_z = np.zeros(n)
    np.divide(1.0, z_max, out=inv_z, where=z_max > 0)
    if on_device is not None and on_device.type != "cpu":
        accs = _device_distances(episodes, inv_z, blocks, on_device)
        return accs if layerwise else accs[0]

    # One float64 accumulator per block (the whole matrix, or one per layer).
    accs = [np.zeros((b - a, b - a)) for a, b in blocks]
    rows = [_panel_rows(b - a) for a, b in blocks]
    panel = np.empty(max(r * (b - a) for r, (a, b) in zip(rows, blocks, strict=True)))
    for ep in episodes:
        steps = ep.shape[0]
        # x_i = z_i / Z_i, one column per neuron (Eq. 2's normalised series).
        x = ep * inv_z  # float64 (inv_z is float64), steps × neurons
        sq = np.einsum("tn,tn->n", x, x)
        # Rounding-error bound of the Gram identity (module docstring).
        shrink = 1.0 - 4.0 * (steps + 2) * _U64
        # Augmented factors: lhs_t[i] · rhs[:, j] = ‖x_i‖² + ‖x_j‖² − 2 x_i·x_j (shrunk).
        lhs_t = np.empty((n, steps + 2))
        np.multiply(x.T, -2.0, out=lhs_t[:, :steps])
        lhs_t[:, steps] = shrink * sq
        lhs_t[:, steps + 1] = 1.0
        rhs = np.empty((steps + 2, n))
        rhs[:steps] = x
        rhs[steps] = 1.0
        rhs[steps + 1] = shrink * sq
        for (start, stop), acc, step in zip(blocks, accs, rows, strict=True):
            for r0 in range(start, stop, step):
                r1 = min(r0 + step, stop)
                # Upper-triangle panel: rows r0:r1, columns r0:stop of this block.
                out = panel[: (r1 - r0) * (stop - r0)].reshape(r1 - r0, stop - r0)
                np.matmul(lhs_t[r0:r1], rhs[:, r0:stop], out=out)
                # ‖x_i − x_j‖₂ = sqrt(max(·, 0)): clamp the rounding noise, then the norm.
                np.maximum(out, 0.0, out=out)
                np.sqrt(out, out=out)
                target = acc[r0 - start : r1 - start, r0 - start :]
                np.add(target, out, out=target)

    # Eq. 2: mean over episodes; mirror the upper triangle, exact zero diagonal.
    for acc in accs:
        acc /= len(episodes)
        _mirror_upper(acc)
    return accs if layerwise else accs[0]


def _torch_device(device: str | torch.device) -> torch.device:
    """The checked torch device (imports torch only when a device other than "cpu" is
    named)."""
    from neuromanip.nets.mlp import resolve_device

    return resolve_device(device, option="device")


def _device_distances(
    episodes: Sequence[NDArray[np.floating]],
    inv_z: NDArray[np.float64],
    blocks: Sequence[tuple[int, int]],
    device: torch.device,
) -> list[NDArray[np.float64]]:
    """Eq. 2 per block on a torch ``device`` (module docstring), as numpy on the CPU:
    the episode mean of ``sqrt(max(s_i + s_j − 2 x_i·x_j, 0))``, mirrored, zero diagonal."""
    import torch

    f64 = torch.float64
    scale = torch.as_tensor(inv_z, dtype=f64, device=device)
    accs = [torch.zeros((b - a, b - a), dtype=f64, device=device) for a, b in blocks]
    widest = max(b - a for a, b in blocks)
    per_chunk = max(1, _DEVICE_ELEMENTS // (widest * widest))
    start = 0
    while start < len(episodes):
        # A chunk: consecutive episodes of one length, at most ``per_chunk`` of them.
        steps = episodes[start].shape[0]
        stop = start + 1
        while (
            stop < len(episodes) and stop - start < per_chunk and episodes[stop].shape[0] == steps
        ):
            stop += 1
        # x_i = z_i / Z_i per episode: chunk × steps × neurons, float64 on the device.
        x = torch.as_tensor(np.stack(episodes[start:stop]), dtype=f64, device=device) * scale
        # Squared norms, shrunk by the Gram identity's rounding bound (module docstring).
        sq = (x * x).sum(dim=1) * (1.0 - 4.0 * (steps + 2) * _U64)
        for (a, b), acc in zip(blocks, accs, strict=True):
            xb, sb = x[:, :, a:b], sq[:, a:b]
            # ‖x_i − x_j‖² = s_i + s_j − 2 x_i·x_j, one batched GEMM for the chunk.
            d2 = torch.baddbmm(sb[:, :, None] + sb[:, None, :], xb.transpose(1, 2), xb, alpha=-2)
            acc += d2.clamp_(min=0.0).sqrt_().sum(dim=0)
        start = stop
    out = []
    for acc in accs:
        # Eq. 2: mean over episodes; the upper triangle mirrored, exact zero diagonal.
        upper = torch.triu(acc / len(episodes), diagonal=1)
        out.append((upper + upper.T).cpu().numpy())
    return out


def pairwise_values(distance: ArrayLike) -> NDArray[np.float64]:
    """The strict upper triangle of a distance matrix as a flat array (pairs i < j).

    This is the sample whose density the seed plots (Figure 2); the zero diagonal is left
    out because a neuron's distance to itself carries no information.
    """
    d = np.asarray(distance, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise UserError(f"distance matrix must be square, got shape {d.shape}")
    rows, cols = np.triu_indices(d.shape[0], k=1)
    return d[rows, cols]


def _panel_rows(width: int) -> int:
    """Rows per panel for a block ``width`` neurons wide (a multiple of 64, ≤ width)."""
    return min(width, max(64, (_PANEL_ELEMENTS // width) // 64 * 64))


def _mirror_upper(acc: NDArray[np.float64]) -> None:
    """Copy the strict upper triangle onto the lower one in place; zero the diagonal."""
    n = acc.shape[0]
    for r0 in range(0, n, _MIRROR_ROWS):
        r1 = min(r0 + _MIRROR_ROWS, n)
        acc[r0:r1, :r0] = acc[:r0, r0:r1].T
        diag = np.triu(acc[r0:r1, r0:r1], 1)
        acc[r0:r1, r0:r1] = diag + diag.T


def _check_episodes(acts: Sequence[ArrayLike] | NDArray[Any]) -> list[NDArray[np.floating]]:
    """Validate the episode list; returns the episodes as real arrays (not copied)."""
    if isinstance(acts, np.ndarray) and acts.ndim == 3:
        acts = list(acts)
    if len(acts) == 0:
        raise UserError("activation_distance: the episode list is empty (need ≥ 1 episode)")
    episodes = []
    n_neurons: int | None = None
    for k, raw in enumerate(acts):
        ep = np.asarray(raw)
        if ep.dtype.kind not in "fiub":
            raise UserError(f"episode {k}: activations must be real numbers, got {ep.dtype}")
        if ep.dtype.kind != "f":
            ep = ep.astype(np.float64)
        if ep.ndim != 2:
            raise UserError(f"episode {k}: expected a steps × neurons array, got shape {ep.shape}")
        if ep.shape[0] == 0:
            raise UserError(f"episode {k} has no steps")
        if n_neurons is None:
            n_neurons = ep.shape[1]
            if n_neurons == 0:
                raise UserError("episode 0 has no neurons")
        elif ep.shape[1] != n_neurons:
            raise UserError(
                f"episode {k} has {ep.shape[1]} neurons, episode 0 has {n_neurons}: "
                "every episode must record the same neurons"
            )
        if not np.isfinite(ep).all():
            raise UserError(f"episode {k} contains NaN or infinite activations")
        if (ep < 0).any():
            raise UserError(
                f"episode {k} contains negative activations (min {ep.min():g}); Eq. 2 is "
                "defined for post-ReLU activations ≥ 0"
            )
        episodes.append(ep)
    return episodes


def _segments(
    n: int, *, layerwise: bool, layer_sizes: Sequence[int] | None
) -> list[tuple[int, int]]:
    """Column ranges whose within-range distances are computed."""
    if layer_sizes is None:
        if layerwise:
            raise UserError("activation_distance: layerwise=True needs layer_sizes")
        return [(0, n)]
    sizes = [int(s) for s in layer_sizes]
    if any(s < 1 for s in sizes) or sum(sizes) != n:
        raise UserError(
            f"layer_sizes {sizes} must be positive and add up to the {n} recorded neurons"
        )
    if not layerwise:
        return [(0, n)]
    bounds = np.cumsum([0, *sizes])
    return [(int(a), int(b)) for a, b in itertools.pairwise(bounds)]
