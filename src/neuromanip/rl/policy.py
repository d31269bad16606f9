"""Greedy reaching policies saved as safetensors: save one network, load it as a callable."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.validation import greedy_actions
from neuromanip.runs import load_checkpoint, save_checkpoint
from neuromanip.sim.arm_config import ArmConfig

POLICY_KIND = "reach-policy"

Policy = Callable[[np.ndarray], np.ndarray]


def save_policy(path: str | Path, state: dict[str, torch.Tensor], arm: ArmConfig) -> None:
    """Write one network's weights (an ensemble of one) with its arm configuration."""
    save_checkpoint(path, state, {"arm": dataclasses.asdict(arm)}, kind=POLICY_KIND)


def load_network(path: str | Path) -> tuple[MLPEnsemble, ArmConfig]:
    """Load a saved policy network and its arm configuration.

    ``path`` is a policy file or a run folder (its first network is taken).
    """
    target = Path(path)
    if target.is_dir():
        target = target / "policies" / "net0.safetensors"
    tensors, meta = load_checkpoint(target, kind=POLICY_KIND)
    try:
        arm = ArmConfig(**meta["arm"])
        net = MLPEnsemble.from_state(tensors, in_dim=arm.obs_dim, out_dim=3 * arm.n_joints)
    except (KeyError, TypeError, RuntimeError) as exc:
        raise UserError(f"checkpoint: {str(target)!r} is damaged ({exc})") from None
    return net, arm


def load_policy(path: str | Path) -> Policy:
    """A callable mapping one observation (numpy, Eq. 1) to a ``MultiDiscrete`` action.

    Usable on ``gymnasium.make("neuromanip/ReachPlanar-v0", n_joints=N)``.
    """
    net, arm = load_network(path)
    net.eval()

    def policy(obs: np.ndarray) -> np.ndarray:
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32)).reshape(1, 1, -1)
        if x.shape[-1] != arm.obs_dim:
            raise ValueError(f"observation has {x.shape[-1]} values, expected {arm.obs_dim}")
        with torch.no_grad():
            act = greedy_actions(net(x), arm.n_joints)
        return act.reshape(-1).numpy().astype(np.int64)

    return policy
