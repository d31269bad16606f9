"""Adam's state as named CPU tensors and back: the part of a learner's checkpoint that
every reach learner (``rl.dqn``, ``rl.ppo``) writes the same way."""

from __future__ import annotations

from collections.abc import Sequence

import torch


def adam_state_tensors(
    optimizer: torch.optim.Optimizer, params: Sequence[torch.nn.Parameter]
) -> dict[str, torch.Tensor]:
    """``adam.{i}.exp_avg``, ``.exp_avg_sq`` and ``.step`` of each parameter ``i`` that has
    a state, on the CPU (whatever the device)."""
    tensors: dict[str, torch.Tensor] = {}
    for i, p in enumerate(params):
        st = optimizer.state.get(p, {})
        if st:
            tensors[f"adam.{i}.exp_avg"] = st["exp_avg"].cpu()
            tensors[f"adam.{i}.exp_avg_sq"] = st["exp_avg_sq"].cpu()
            tensors[f"adam.{i}.step"] = torch.as_tensor(st["step"]).cpu().reshape(1).float()
    return tensors


def load_adam_state(
    optimizer: torch.optim.Optimizer,
    params: Sequence[torch.nn.Parameter],
    tensors: dict[str, torch.Tensor],
) -> None:
    """Restore what ``adam_state_tensors`` wrote onto each parameter's device (Adam keeps
    its non-capturable step count on the CPU, the moments beside the parameter)."""
    for i, p in enumerate(params):
        if f"adam.{i}.exp_avg" in tensors:
            optimizer.state[p] = {
                "exp_avg": tensors[f"adam.{i}.exp_avg"].to(p.device, copy=True),
                "exp_avg_sq": tensors[f"adam.{i}.exp_avg_sq"].to(p.device, copy=True),
                "step": torch.tensor(float(tensors[f"adam.{i}.step"][0])),
            }
