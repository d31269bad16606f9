"""Replay memory for M independent learners stored side by side (one slot row each).

Every member pushes the same number of transitions per round, so one write pointer
serves all rows; sampling draws each member's indices from that member's generator.
Transitions are n-step: (s_t, a_t, R_t = Σ_k γ^k r_{t+k}, s_{t+k'}, γ^{k'}).

The memory lives on ``device``. Sampled indices are drawn on the CPU, from the members'
CPU generators, and then moved: torch.Generator objects are per device and a CUDA
generator draws other numbers than a CPU one, so drawing on the CPU keeps the samples
(and every number of a CPU run) the same whatever the device. Checkpoints hold CPU
tensors (``state``) and ``load`` copies them onto the memory's device.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch


class EnsembleReplay:
    """Circular n-step replay of capacity ``capacity`` for each of ``members`` learners."""

    def __init__(
        self,
        members: int,
        capacity: int,
        obs_dim: int,
        n_joints: int,
        *,
        device: torch.device | str = "cpu",
    ) -> None:
        """An empty memory on ``device`` (a torch device already checked by the caller)."""
        self.members = members
        self.capacity = capacity
        self.device = torch.device(device)
        on = self.device
        self.obs = torch.zeros(members, capacity, obs_dim, device=on)
        self.next_obs = torch.zeros(members, capacity, obs_dim, device=on)
        self.action = torch.zeros(members, capacity, n_joints, dtype=torch.int64, device=on)
        self.ret = torch.zeros(members, capacity, device=on)
        self.discount = torch.zeros(members, capacity, device=on)
        self.pointer = 0
        self.size = 0

    def push(
        self,
        obs: torch.Tensor,
        action: torch.Tensor,
        ret: torch.Tensor,
        next_obs: torch.Tensor,
        discount: torch.Tensor,
    ) -> None:
        """Append k transitions per member; every argument has leading shape (M, k) and
        lives on the memory's device."""
        k = obs.shape[1]
        idx = (self.pointer + torch.arange(k, device=self.device)) % self.capacity
        self.obs[:, idx] = obs
        self.action[:, idx] = action
        self.ret[:, idx] = ret
        self.next_obs[:, idx] = next_obs
        self.discount[:, idx] = discount
        self.pointer = int((self.pointer + k) % self.capacity)
        self.size = min(self.size + k, self.capacity)

    def sample(self, batch: int, generators: Sequence[torch.Generator]) -> tuple[torch.Tensor, ...]:
        """``batch`` transitions per member, each member from its own (CPU) generator; the
        tensors are on the memory's device."""
        # Drawn on the CPU, then moved (module docstring: CPU numbers stay the same).
        idx = torch.stack([torch.randint(self.size, (batch,), generator=g) for g in generators])
        idx = idx.to(self.device)
        rows = torch.arange(self.members, device=self.device)[:, None]
        return (
            self.obs[rows, idx],
            self.action[rows, idx],
            self.ret[rows, idx],
            self.next_obs[rows, idx],
            self.discount[rows, idx],
        )

    def select(self, rows: Sequence[int]) -> None:
        """Keep only the members at ``rows`` (in that order), e.g. when networks that have
        passed leave the batch; the pointer and size are shared and stay."""
        index = torch.as_tensor(list(rows), dtype=torch.int64, device=self.device)
        for name in ("obs", "next_obs", "action", "ret", "discount"):
            setattr(self, name, getattr(self, name).index_select(0, index))
        self.members = len(index)

    def state(self) -> dict[str, torch.Tensor]:
        """The filled part of the memory, for a checkpoint, as CPU tensors."""
        n = self.size
        return {
            "replay.obs": self.obs[:, :n].cpu(),
            "replay.next_obs": self.next_obs[:, :n].cpu(),
            "replay.action": self.action[:, :n].cpu(),
            "replay.ret": self.ret[:, :n].cpu(),
            "replay.discount": self.discount[:, :n].cpu(),
        }

    def load(self, tensors: dict[str, torch.Tensor], pointer: int) -> None:
        """Restore from ``state()`` output (tensors on any device, copied onto the
        memory's) and the saved write pointer."""
        n = tensors["replay.obs"].shape[1]
        self.obs[:, :n] = tensors["replay.obs"]
        self.next_obs[:, :n] = tensors["replay.next_obs"]
        self.action[:, :n] = tensors["replay.action"]
        self.ret[:, :n] = tensors["replay.ret"]
        self.discount[:, :n] = tensors["replay.discount"]
        self.size = n
        self.pointer = pointer
