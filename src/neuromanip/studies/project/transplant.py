"""Layers of a pruned source network transplanted into a fresh target network (the reuse
experiment of reaching study III, beyond the paper).

The first hidden layer's inputs differ between arms (Eq. 1 has 2n + 2 entries); its
weights are carried over as the *naive* input transform (the balanced one is not linear):
rows of joints both arms have and of the goal are copied, a source joint the target lacks
sits at angle 0, so its cos row (cos 0 = 1) is added to the bias and its sin row dropped.
Then the transplanted layer computes exactly what the source layer computes on
naive-transformed inputs (``tests/test_project_study.py``).
"""

from __future__ import annotations

import numpy as np
import torch

from neuromanip.nets.mlp import MLPEnsemble


def transplant_first_layer(
    weight: torch.Tensor, bias: torch.Tensor, source_joints: int, target_joints: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Input-layer weights (2 n_s + 2, w) and bias (1, w) of a source network as weights
    (2 n_t + 2, w) and bias for a target arm, equal to the naive input transform.

    Eq. 1 layout [sin θ1, cos θ1, …, sin θn, cos θn, x*, y*]; joints 1 … min(n_s, n_t) and
    the goal are copied, source joints beyond the target's are at angle 0 (their cos row
    joins the bias), target joints beyond the source's get zero weights.
    """
    common = min(source_joints, target_joints)
    out = torch.zeros(2 * target_joints + 2, weight.shape[1], dtype=weight.dtype)
    out[: 2 * common] = weight[: 2 * common]
    out[-2:] = weight[-2:]
    new_bias = bias.clone()
    for k in range(target_joints, source_joints):
        new_bias = new_bias + weight[2 * k + 1]
    return out, new_bias


def transplant(
    donor: MLPEnsemble,
    base: dict[str, torch.Tensor],
    layers: list[int],
    source_joints: int,
    target_joints: int,
) -> dict[str, torch.Tensor]:
    """One-member state ``base`` with hidden layers ``layers`` (0-based) taken from
    ``donor``: layer h's incoming weights ``weight{h}`` and ``bias{h}``."""
    state = {k: v.clone() for k, v in base.items()}
    for h in layers:
        w, b = donor.weight(h)[0].detach(), donor.bias(h)[0].detach()
        if h == 0:
            w, b = transplant_first_layer(w, b, source_joints, target_joints)
        if tuple(state[f"weight{h}"].shape[1:]) != tuple(w.shape):
            raise ValueError(f"layer {h}: donor shape {tuple(w.shape)} does not fit")
        state[f"weight{h}"][0] = w
        state[f"bias{h}"][0] = b
    return state


def choose_layers(layer_projection: list[list[float | None]]) -> tuple[int, int]:
    """(best, worst) 0-based hidden layers by the diagonal of the mean 𝒫."""
    P = np.asarray(layer_projection, dtype=np.float64)
    diag = np.nan_to_num(np.diag(P), nan=-np.inf)
    best = int(np.argmax(diag))
    worst = int(np.argmin(np.where(np.isfinite(diag), diag, np.inf)))
    return best, worst
