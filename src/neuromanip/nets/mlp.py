"""Fully connected ReLU networks as batched ensembles, with hidden-activation capture.

``MLPEnsemble`` holds M networks of identical shape as stacked weights, so M networks
cost one ``baddbmm`` per layer. Member m's initial weights come from its own generator
seeded with ``seeds[m]``: training M members together is the same computation as
training each alone (see ``tests/test_dqn.py``).

Weights are stored as ``weight{l}`` of shape (M, in, out) and ``bias{l}`` of shape
(M, 1, out); layer l maps layer l−1's neurons (or the inputs) to layer l's.

Devices. An ensemble is built (and initialised, from CPU generators) on the CPU and moved
with ``.to(device)``; :func:`resolve_device` is the one check of a device a user names
(the trainer's and the analysis' ``device``).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from neuromanip.errors import UserError

#: What a device option allows, for its error messages.
DEVICES_ALLOWED = "use cpu, cuda or cuda:N"


def resolve_device(device: str | torch.device, *, option: str = "--device") -> torch.device:
    """The torch device ``device`` names; ``UserError`` in one line naming ``option`` unless
    it is the CPU or a CUDA device that exists here (the meta device, other kinds and
    malformed names are refused)."""
    if isinstance(device, torch.device):
        resolved = device
    elif isinstance(device, str):
        try:
            resolved = torch.device(device)
        except RuntimeError:
            raise UserError(f"{option}: {device!r} is not allowed; {DEVICES_ALLOWED}") from None
    else:
        raise UserError(f"{option}: {device!r} is not allowed; {DEVICES_ALLOWED}")
    if resolved.type not in ("cpu", "cuda"):
        raise UserError(f"{option}: {str(resolved)!r} is not allowed; {DEVICES_ALLOWED}")
    if resolved.type == "cuda":
        if not torch.cuda.is_available():
            raise UserError(
                f"{option}: {str(resolved)!r} is not available here "
                "(torch.cuda.is_available() is False); use cpu"
            )
        count = torch.cuda.device_count()
        if resolved.index is not None and resolved.index >= count:
            raise UserError(
                f"{option}: {str(resolved)!r} is not available here (torch.cuda.device_count() "
                f"is {count}); use cuda:0 to cuda:{count - 1} or cpu"
            )
    return resolved


class MLPEnsemble(nn.Module):
    """M ReLU MLPs with hidden widths ``widths`` and a linear output layer."""

    def __init__(
        self,
        in_dim: int,
        widths: Sequence[int],
        out_dim: int,
        *,
        seeds: Sequence[int],
    ) -> None:
        super().__init__()
        if any(w < 1 for w in widths):
            raise ValueError(f"hidden widths must be positive, got {list(widths)}")
        self.in_dim = in_dim
        self.widths = tuple(int(w) for w in widths)
        self.out_dim = out_dim
        self.members = len(seeds)
        sizes = [in_dim, *self.widths, out_dim]
        self.n_layers = len(sizes) - 1
        for layer in range(self.n_layers):
            fan_in, fan_out = sizes[layer], sizes[layer + 1]
            weight = torch.empty(self.members, fan_in, fan_out)
            self.register_parameter(f"weight{layer}", nn.Parameter(weight))
            bias = torch.zeros(self.members, 1, fan_out)
            self.register_parameter(f"bias{layer}", nn.Parameter(bias))
        self.reset_parameters(seeds)

    def reset_parameters(self, seeds: Sequence[int]) -> None:
        """Xavier-uniform weights (Glorot and Bengio 2010) per member, zero biases."""
        with torch.no_grad():
            for m, seed in enumerate(seeds):
                gen = torch.Generator().manual_seed(int(seed))
                for layer in range(self.n_layers):
                    w = self.weight(layer)
                    fan_in, fan_out = w.shape[1], w.shape[2]
                    bound = (6.0 / (fan_in + fan_out)) ** 0.5
                    w[m] = torch.rand(fan_in, fan_out, generator=gen) * (2 * bound) - bound
                    self.bias(layer)[m].zero_()

    def weight(self, layer: int) -> torch.Tensor:
        """Stacked weight of ``layer``, shape (M, in, out)."""
        return getattr(self, f"weight{layer}")

    def bias(self, layer: int) -> torch.Tensor:
        """Stacked bias of ``layer``, shape (M, 1, out)."""
        return getattr(self, f"bias{layer}")

    @property
    def device(self) -> torch.device:
        """The device the weights are on."""
        return self.weight(0).device

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Outputs (M, B, out) for inputs (M, B, in)."""
        h = x
        for layer in range(self.n_layers - 1):
            h = torch.baddbmm(self.bias(layer), h, self.weight(layer)).relu_()
        last = self.n_layers - 1
        return torch.baddbmm(self.bias(last), h, self.weight(last))

    def forward_hidden(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """Outputs and every hidden layer's post-ReLU activations, each (M, B, width)."""
        hidden = []
        h = x
        for layer in range(self.n_layers - 1):
            h = torch.baddbmm(self.bias(layer), h, self.weight(layer)).relu_()
            hidden.append(h)
        last = self.n_layers - 1
        return torch.baddbmm(self.bias(last), h, self.weight(last)), hidden

    def member_state(self, m: int) -> dict[str, torch.Tensor]:
        """Weights of member ``m`` alone, as an ensemble of one (keys as in state_dict),
        copied to the CPU (for saving, whatever device the ensemble is on)."""
        return {k: v[m : m + 1].detach().to("cpu", copy=True) for k, v in self.state_dict().items()}

    def select(self, rows: Sequence[int]) -> MLPEnsemble:
        """A new ensemble of the members at ``rows`` (copies of their weights, on this
        ensemble's device), in that order."""
        index = torch.as_tensor(list(rows), dtype=torch.int64, device=self.device)
        net = type(self)(self.in_dim, self.widths, self.out_dim, seeds=[0] * len(index))
        net.to(self.device)
        with torch.no_grad():
            for name, value in self.state_dict().items():
                getattr(net, name).copy_(value.index_select(0, index))
        net.requires_grad_(any(p.requires_grad for p in self.parameters()))
        return net

    @classmethod
    def from_state(
        cls, state: dict[str, torch.Tensor], *, in_dim: int, out_dim: int
    ) -> MLPEnsemble:
        """Rebuild an ensemble from ``state_dict`` tensors (shapes give the widths)."""
        n_layers = sum(1 for k in state if k.startswith("weight"))
        widths = [int(state[f"weight{layer}"].shape[2]) for layer in range(n_layers - 1)]
        members = int(state["weight0"].shape[0])
        net = cls(in_dim, widths, out_dim, seeds=[0] * members)
        net.load_state_dict(state)
        return net
