"""What both reach learners do with their arms and their triplets each round: reset each
network's arms from its own generator, and draw one action per joint triplet by the
Gumbel-max trick from the networks' own CPU generators (the same draws on every device)."""

from __future__ import annotations

import numpy as np
import torch

from neuromanip.sim.planar_arm import PlanarArmBatch


def reset_members(arms: PlanarArmBatch, rngs: list[np.random.Generator], per_member: int) -> None:
    """Reset network m's ``per_member`` arms (a contiguous block) from ``rngs[m]``."""
    for m, rng in enumerate(rngs):
        mask = np.zeros(arms.batch, dtype=bool)
        mask[m * per_member : (m + 1) * per_member] = True
        arms.reset(rng, mask)


def gumbel_triplets(
    scores: torch.Tensor, generators: list[torch.Generator], n_joints: int
) -> torch.Tensor:
    """One action per joint, (M, B, 3n) -> (M, B, n): the argmax of each triplet of
    ``scores`` (logits, or Q-values over a temperature) plus Gumbel noise, i.e. a draw
    from its softmax; member m's uniforms come from ``generators[m]`` on the CPU."""
    m, b, _ = scores.shape
    u = torch.stack([torch.rand(b, n_joints, 3, generator=g) for g in generators])
    gumbel = -torch.log(-torch.log(u.to(scores.device).clamp(1e-12, 1.0 - 1e-7)))
    return (scores.reshape(m, b, n_joints, 3) + gumbel).argmax(dim=-1)
