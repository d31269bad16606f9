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


def select_adam_state(
    old: torch.optim.Optimizer,
    old_params: Sequence[torch.nn.Parameter],
    new: torch.optim.Optimizer,
    new_params: Sequence[torch.nn.Parameter],
    rows: Sequence[int],
) -> None:
    """Give ``new`` (over ``new_params``, the members at ``rows`` of ``old_params``, member
    axis first) the moments of those members from ``old``; the step count is shared."""
    for p_old, p_new in zip(old_params, new_params, strict=True):
        st = old.state.get(p_old, {})
        if st:
            index = torch.as_tensor(list(rows), dtype=torch.int64, device=p_old.device)
            new.state[p_new] = {
                "exp_avg": st["exp_avg"].index_select(0, index),
                "exp_avg_sq": st["exp_avg_sq"].index_select(0, index),
                "step": st["step"].clone(),
            }
