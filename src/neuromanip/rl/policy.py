"""Saved learners loaded the same way: ``load_policy(path)`` reads the checkpoint's
recorded kind and returns a callable for its environment.

* ``reach-policy`` (``save_policy``: a reach run's ``policies/net{m}``): a callable
  obs (Eq. 1) -> ``MultiDiscrete`` action of ``neuromanip/ReachPlanar-v0``;
* ``grasp-policy`` (``rl.grasp_policy.save_grasp_policy``, ``HardnessNetwork.save_policy``):
  a ``GraspPolicy``, obs of ``neuromanip/Grasp-v0`` -> ``Discrete(8)`` action;
* ``sma-pwm-controller`` (the SMA study's ``checkpoints/<phase>.safetensors``): an
  ``SMAControllerPolicy``, (reference, measured angles) -> PWM duty per wire.

A reach run folder stands for its first network. Any other file (not safetensors, not
neuromanip's, or a checkpoint that is no policy) is refused with one ``UserError``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError, safe_open

from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.kinds import (
    GRASP_POLICY_KIND,
    POLICY_KINDS,
    REACH_POLICY_KIND,
    SMA_CONTROLLER_KIND,
)
from neuromanip.rl.validation import greedy_actions
from neuromanip.runs import CHECKPOINT_FORMAT, load_checkpoint, save_checkpoint
from neuromanip.sim.arm_config import ArmConfig

POLICY_KIND = REACH_POLICY_KIND
NOT_A_POLICY = {
    "dqn-ensemble": "a reach training checkpoint; give its run folder or "
    "policies/net{m}.safetensors",
    "grasp-hardness": "the grasp study's hardness network alone; save it with an RPN "
    "(HardnessNetwork.save_policy or rl.grasp_policy.save_grasp_policy)",
    "grasp-slip": "the grasp study's slip networks, which choose no action",
    "grasp-data": "the grasp study's recorded data",
}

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


def load_reach_policy(path: str | Path) -> Policy:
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


def checkpoint_kind(path: str | Path) -> str:
    """The kind a neuromanip checkpoint records; ``UserError`` for any other file."""
    target = Path(path)
    try:
        with safe_open(str(target), framework="pt") as handle:
            meta = handle.metadata() or {}
    except (SafetensorError, OSError, ValueError, RuntimeError):
        meta = {}
    if meta.get("format") != CHECKPOINT_FORMAT:
        load_checkpoint(target)  # raises the UserError that says what is wrong
        raise UserError(f"checkpoint: {str(target)!r} is not a neuromanip checkpoint")
    return str(meta.get("kind"))


def load_policy(path: str | Path, **options: Any) -> Callable[..., Any]:
    """The saved learner at ``path`` as a callable for its environment (module table).

    ``options`` go to the kind's loader: ``hand`` (a ``HandConfig``) and ``batch`` for an
    SMA controller; none for the others.
    """
    target = Path(path)
    if target.is_dir():
        net0 = target / "policies" / "net0.safetensors"
        if not net0.is_file():
            raise UserError(
                f"policy: {str(target)!r} is a folder without policies/net0.safetensors; "
                "give a policy or controller checkpoint file"
            )
        target = net0
    kind = checkpoint_kind(target)
    if kind in NOT_A_POLICY:
        raise UserError(f"policy: {str(target)!r} is {NOT_A_POLICY[kind]}")
    if kind not in POLICY_KINDS:
        expected = ", ".join(repr(k) for k in POLICY_KINDS)
        raise UserError(f"checkpoint: {str(target)!r} holds a {kind!r}, expected {expected}")
    if options and kind != SMA_CONTROLLER_KIND:
        raise UserError(f"policy: a {kind!r} takes no options, got {', '.join(sorted(options))}")
    if kind == GRASP_POLICY_KIND:
        from neuromanip.rl.grasp_policy import load_grasp_policy

        return load_grasp_policy(target)
    if kind == SMA_CONTROLLER_KIND:
        from neuromanip.rl.sma_policy import load_sma_policy

        return load_sma_policy(target, **options)
    return load_reach_policy(target)
