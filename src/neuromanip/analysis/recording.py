"""Recording hidden-neuron activations of an :class:`MLPEnsemble` over sample episodes.

The seed (001, §4) records every hidden neuron's activation at every step of m sample
episodes. Here the episodes are given as their observations, ``episodes × steps ×
obs_dim``, and the network is run on all of them in batches without gradients. Rolling
the network's own greedy episodes out first, and the issue's combined form
``record_activations(policy_or_checkpoint, env_id, episodes, seed)``, are in
``analysis.sampling``, which calls this module (never the other way round).

The forward passes run on the torch ``device`` asked for (default the CPU, whatever
device the network is on); the activations come back as numpy arrays on the CPU.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble, resolve_device

#: Observations per forward batch (bounds torch's temporary memory).
_BATCH_ROWS = 16384


def record_activations(
    net: MLPEnsemble | str | Path,
    observations: ArrayLike,
    *,
    members: Sequence[int] | None = None,
    device: str | torch.device = "cpu",
) -> list[NDArray[np.float32]]:
    """Post-ReLU activations of every hidden layer for given episodes.

    (To roll the network's own greedy episodes out first, see
    :func:`neuromanip.analysis.sampling.record_policy_activations`.)

    Args:
        net: the ensemble, or a policy file / run folder written by ``neuromanip reach
            train`` (loaded with its arm); member m's layer l is
            ``relu(h · weight{l}[m] + bias{l}[m])``, the same computation as
            :meth:`MLPEnsemble.forward_hidden`.
        observations: network inputs, either ``episodes × steps × obs_dim`` (the same
            episodes for every recorded member) or ``M × episodes × steps × obs_dim`` with
            one set of episodes per ensemble member (M = ``net.members``, indexed by
            member id), finite values in the network's input units.
        members: member ids to record (default: all, in order).
        device: torch device the forward passes run on (cpu, cuda, cuda:N); the
            network's weights are copied there, the result comes back to the CPU.

    Returns:
        One float32 array per hidden layer, shape ``len(members) × episodes × steps ×
        width_l``: entry ``[k, e, t, n]`` is neuron n's activation in episode e, step t,
        of member ``members[k]`` (the network's activation unit, ≥ 0).

    Raises:
        UserError: observations of the wrong shape or width, NaN/inf, a member id out
            of range, or a device that is malformed or not available here.
    """
    target = resolve_device(device, option="device")
    if not isinstance(net, MLPEnsemble):
        from neuromanip.rl.policy import load_network

        net, _ = load_network(net)
    ids = _member_ids(net, members)
    obs = np.asarray(observations, dtype=np.float64)
    if obs.ndim == 3:
        per_member = False
    elif obs.ndim == 4:
        if obs.shape[0] != net.members:
            raise UserError(
                f"observations of shape {obs.shape}: the first axis must be the "
                f"{net.members} ensemble members"
            )
        per_member = True
    else:
        raise UserError(
            "observations must be episodes × steps × obs_dim (or members × episodes × "
            f"steps × obs_dim), got shape {obs.shape}"
        )
    if obs.shape[-1] != net.in_dim:
        raise UserError(f"observations have {obs.shape[-1]} inputs, the network {net.in_dim}")
    if obs.shape[-3] == 0 or obs.shape[-2] == 0:
        raise UserError(f"observations of shape {obs.shape} hold no steps")
    if not np.isfinite(obs).all():
        raise UserError("observations contain NaN or infinite values")

    episodes, steps = obs.shape[-3], obs.shape[-2]
    rows = episodes * steps
    dtype = net.weight(0).dtype
    flat = obs.reshape(*obs.shape[:-3], rows, net.in_dim)
    out = [np.empty((len(ids), rows, w), dtype=np.float32) for w in net.widths]
    index = torch.tensor(ids, device=net.device)
    with torch.no_grad():
        weights = [net.weight(layer)[index].to(target) for layer in range(net.n_layers - 1)]
        biases = [net.bias(layer)[index].to(target) for layer in range(net.n_layers - 1)]
        for r0 in range(0, rows, _BATCH_ROWS):
            r1 = min(r0 + _BATCH_ROWS, rows)
            if per_member:
                x = torch.as_tensor(flat[ids, r0:r1], dtype=dtype).to(target)
            else:
                x = torch.as_tensor(flat[r0:r1], dtype=dtype).to(target)
                x = x.expand(len(ids), -1, -1)
            h = x
            for layer, (w, b) in enumerate(zip(weights, biases, strict=True)):
                h = torch.relu(torch.baddbmm(b, h, w))
                out[layer][:, r0:r1] = h.cpu().numpy()
    return [a.reshape(len(ids), episodes, steps, a.shape[-1]) for a in out]


def _member_ids(net: MLPEnsemble, members: Sequence[int] | None) -> list[int]:
    """Checked member ids (default: all, in order)."""
    ids = list(range(net.members)) if members is None else [int(k) for k in members]
    if not ids:
        raise UserError("record_activations: members is empty")
    bad = [k for k in ids if not 0 <= k < net.members]
    if bad:
        raise UserError(f"member ids {bad} out of range for an ensemble of {net.members}")
    return ids


def episode_activations(
    layers: Sequence[ArrayLike], *, lengths: ArrayLike | None = None
) -> list[NDArray[np.float32]]:
    """One member's recorded layers as the per-episode list that Eq. 2 takes.

    Args:
        layers: per hidden layer an ``episodes × steps × width_l`` array (one member's
            slice of :func:`record_activations`).
        lengths: optional steps actually run per episode (1 … steps); later steps are
            padding and left out. Default: every step counts.

    Returns:
        One ``steps_e × Σ width_l`` array per episode, layers side by side in order (so
        ``layer_sizes`` for :func:`activation_distance` are the widths).
    """
    arrays = [np.asarray(a, dtype=np.float32) for a in layers]
    if not arrays:
        raise UserError("episode_activations: no layers given")
    shapes = {a.shape[:2] for a in arrays}
    if any(a.ndim != 3 for a in arrays) or len(shapes) != 1:
        raise UserError(
            "every layer must be episodes × steps × width with the same episodes and "
            f"steps, got shapes {[a.shape for a in arrays]}"
        )
    episodes, steps = arrays[0].shape[:2]
    stacked = np.concatenate(arrays, axis=2)
    if lengths is None:
        return list(stacked)
    lens = np.asarray(lengths)
    if lens.shape != (episodes,) or lens.dtype.kind not in "iu":
        raise UserError(f"lengths must be {episodes} integers, got {lens!r}")
    if (lens < 1).any() or (lens > steps).any():
        raise UserError(f"lengths must lie in 1 … {steps}, got {lens.tolist()}")
    return [stacked[e, : int(k)] for e, k in enumerate(lens)]


def layer_maxima(acts: Sequence[ArrayLike], layer_sizes: Sequence[int]) -> list[NDArray]:
    """Eq. 2's Z: each neuron's maximum activation over all episodes, split by layer.

    ``acts`` is the per-episode list of :func:`episode_activations`; 0 marks a silent
    neuron. Returns float64 arrays, one per layer.
    """
    if len(acts) == 0:
        raise UserError("layer_maxima: the episode list is empty")
    z = np.max([np.asarray(a).max(axis=0) for a in acts], axis=0).astype(np.float64)
    if int(np.sum(layer_sizes)) != z.size:
        raise UserError(f"layer_sizes {list(layer_sizes)} do not add up to {z.size} neurons")
    return list(np.split(z, np.cumsum(layer_sizes)[:-1]))
