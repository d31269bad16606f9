"""Sample episodes of a trained reaching network, and its activations on them (seed 001, §4).

The seed records neuron activations over m sample episodes of a trained network's own
greedy behaviour (m = 500 for the analysis of Figure 2, m = 300 for pruning, §5). This
module rolls those episodes out and hands them to
:func:`analysis.recording.record_activations`:

* :func:`sample_episode_observations` — greedy episodes of every member (or one member)
  of an :class:`MLPEnsemble`, or of a saved policy file / run folder, on the fast planar
  arm, batched (all episodes of all members step together). Returns the Eq. 1
  observations the network saw, ``episodes × steps × obs_dim`` (one member) or
  ``members × episodes × steps × obs_dim``.
* :func:`record_policy_activations` — the issue's interface
  ``record_policy_activations(policy_or_checkpoint, env_id, episodes, seed)``: the
  episodes above (or, for another registered Gymnasium id such as
  ``neuromanip/ReachPlanarMuJoCo-v0``, episodes stepped through Gymnasium one at a time),
  then every hidden layer's activations on them.
* :func:`record_activations` — the issue's combined form: ``record_activations(net,
  observations)`` records given episodes (:func:`analysis.recording.record_activations`),
  ``record_activations(policy_or_checkpoint, env_id, episodes, seed)`` rolls out first
  (:func:`record_policy_activations`). The package exports this one as
  ``neuromanip.analysis.record_activations``.

Randomness. The batched path draws member m's start poses and goals from
``numpy.random.default_rng([seed, m])``; the Gymnasium path seeds the first ``reset`` with
``seed + m`` and lets later resets continue the environment's generator (the validation
test's convention). Both are fully reproducible; for the same seed they are different
episodes (two generators).

Observation k of an episode is the input the network acted on at step k (k = 0 … T − 1),
so there are exactly ``max_steps`` observations per episode; the reaching tasks never end
early, so every episode has the same length.

Devices. ``device`` (default the CPU) is where the networks run: the batched rollout's
greedy forward passes (the arms stay numpy on the CPU; each step's observations go there
in one batch, the actions come back in one) and the recording. The Gymnasium path steps
one observation at a time, which the CPU does best, so its rollout stays there.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from neuromanip.analysis import recording
from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble, resolve_device
from neuromanip.rl.validation import greedy_actions
from neuromanip.sim.planar_arm import ArmConfig, PlanarArmBatch

#: The fast planar arm's Gymnasium id; episodes on it are rolled out batched.
FAST_ENV_ID = "neuromanip/ReachPlanar-v0"

NetworkSource = MLPEnsemble | str | Path


def sample_episode_observations(
    net_or_path: NetworkSource,
    n_joints: int | None = None,
    episodes: int = 300,
    seed: int = 0,
    *,
    arm: ArmConfig | None = None,
    member: int | None = None,
    device: str | torch.device = "cpu",
) -> NDArray[np.float32]:
    """Greedy episodes of a network on the fast planar arm: the observations it acted on.

    Args:
        net_or_path: an ``MLPEnsemble`` (every member acts on its own arms), or a policy
            file / run folder written by ``neuromanip reach train`` (its arm configuration
            is read from the file).
        n_joints: joints of the arm (for a network given as an object without ``arm``);
            checked against the network's input size.
        episodes: sample episodes per member (paper: 300 for pruning, 500 for analysis).
        seed: member m's goals and start poses come from ``default_rng([seed, m])``.
        arm: the arm configuration (default: the file's, or ``ArmConfig(n_joints)``).
        member: roll out only this member (the result then has no member axis).
        device: torch device of the greedy forward passes (cpu, cuda, cuda:N).

    Returns:
        float32 Eq. 1 observations, ``members × episodes × steps × obs_dim`` (or
        ``episodes × steps × obs_dim`` with ``member``), steps = ``arm.max_steps``.

    Raises:
        UserError: a non-positive episode count, a member out of range, an arm that does
            not fit the network, an unreadable policy file, or a device that is
            malformed or not available here.
    """
    target = resolve_device(device, option="device")
    net, arm_config = _resolve(net_or_path, n_joints, arm)
    if not (isinstance(episodes, int | np.integer) and int(episodes) >= 1):
        raise UserError(f"episodes: {episodes!r} is not allowed; use an integer >= 1")
    episodes = int(episodes)
    if member is not None and not 0 <= int(member) < net.members:
        raise UserError(f"member {member} out of range for an ensemble of {net.members}")
    ids = list(range(net.members)) if member is None else [int(member)]
    state = {k: v[ids] for k, v in net.state_dict().items()}
    acting = MLPEnsemble.from_state(state, in_dim=net.in_dim, out_dim=net.out_dim).to(target)

    count = len(ids)
    steps, obs_dim = arm_config.max_steps, arm_config.obs_dim
    arms = PlanarArmBatch(arm_config, batch=count * episodes)
    for k, m in enumerate(ids):
        mask = np.zeros(count * episodes, dtype=bool)
        mask[k * episodes : (k + 1) * episodes] = True
        arms.reset(np.random.default_rng([int(seed), m]), mask)
    out = np.empty((count, episodes, steps, obs_dim), dtype=np.float32)
    with torch.no_grad():
        for t in range(steps):
            obs = arms.observe().astype(np.float32).reshape(count, episodes, obs_dim)
            out[:, :, t] = obs
            q = acting(torch.from_numpy(obs).to(target))
            act = greedy_actions(q, arm_config.n_joints).reshape(count * episodes, -1)
            arms.step(act.cpu().numpy())
    return out[0] if member is not None else out


def record_policy_activations(
    policy_or_checkpoint: NetworkSource,
    env_id: str = FAST_ENV_ID,
    episodes: int = 500,
    seed: int = 0,
    *,
    n_joints: int | None = None,
    arm: ArmConfig | None = None,
    member: int | None = None,
    device: str | torch.device = "cpu",
) -> list[NDArray[np.float32]]:
    """Hidden-layer activations of a network over its own greedy sample episodes.

    Args:
        policy_or_checkpoint: an ``MLPEnsemble`` or a policy file / run folder.
        env_id: where the episodes run: ``neuromanip/ReachPlanar-v0`` (batched fast arm)
            or any other registered reaching id, e.g. ``neuromanip/ReachPlanarMuJoCo-v0``
            (stepped through Gymnasium, one episode at a time, arm options from ``arm``).
        episodes: sample episodes per member (paper: m = 500).
        seed: see the module docstring.
        n_joints, arm: as for :func:`sample_episode_observations`.
        member: record only this member.
        device: torch device of the batched rollout and of the recording (module
            docstring).

    Returns:
        As :func:`analysis.recording.record_activations`: one float32 array per hidden
        layer, ``members × episodes × steps × width_l`` (members = 1 with ``member``);
        post-ReLU activations.
    """
    target = resolve_device(device, option="device")
    net, arm_config = _resolve(policy_or_checkpoint, n_joints, arm)
    if env_id == FAST_ENV_ID:
        obs = sample_episode_observations(
            net, episodes=episodes, seed=seed, arm=arm_config, member=member, device=target
        )
        if member is not None:
            return recording.record_activations(net, obs, members=[int(member)], device=target)
        return recording.record_activations(net, obs, device=target)
    ids = list(range(net.members)) if member is None else [int(member)]
    if any(not 0 <= m < net.members for m in ids):
        raise UserError(f"member {member} out of range for an ensemble of {net.members}")
    per_member = np.stack(
        [_gym_observations(net, m, env_id, arm_config, episodes, seed + m) for m in ids]
    )
    full = np.zeros((net.members, *per_member.shape[1:]), dtype=np.float32)
    full[ids] = per_member
    return recording.record_activations(net, full, members=ids, device=target)


def record_activations(
    net: NetworkSource,
    observations: ArrayLike | str,
    episodes: int | None = None,
    seed: int | None = None,
    *,
    members: Sequence[int] | None = None,
    device: str | torch.device = "cpu",
) -> list[NDArray[np.float32]]:
    """Post-ReLU activations of every hidden layer, in either of the issue's two forms.

    * ``record_activations(net, observations)``: the network run on given episodes
      (:func:`neuromanip.analysis.recording.record_activations`, which documents the
      arguments and the result).
    * ``record_activations(policy_or_checkpoint, env_id, episodes, seed)``: the network's
      own greedy sample episodes on the Gymnasium id ``env_id`` are rolled out first
      (:func:`record_policy_activations`; ``episodes`` defaults to the paper's m = 500,
      ``seed`` to 0), then ``members`` (default: all) are kept.

    Both run the networks on ``device`` (default the CPU) and return numpy on the CPU.

    Raises:
        UserError: ``episodes`` or ``seed`` with given observations, or as the two
            functions above.
    """
    if isinstance(observations, str):
        return _record_policy(net, observations, episodes, seed, members, device)
    if episodes is not None or seed is not None:
        raise UserError(
            "record_activations: episodes and seed belong to the env_id form "
            "record_activations(policy, env_id, episodes, seed); with given observations "
            "leave them out"
        )
    return recording.record_activations(net, observations, members=members, device=device)


def _record_policy(
    source: NetworkSource,
    env_id: str,
    episodes: int | None,
    seed: int | None,
    members: Sequence[int] | None,
    device: str | torch.device,
) -> list[NDArray[np.float32]]:
    """The env_id form of :func:`record_activations`: roll out, then record."""
    episodes = 500 if episodes is None else episodes  # the paper's m = 500
    layers = record_policy_activations(
        source, env_id, episodes, 0 if seed is None else seed, device=device
    )
    if members is None:
        return layers
    count = layers[0].shape[0]
    ids = [int(k) for k in members]
    if not ids:
        raise UserError("record_activations: members is empty")
    bad = [k for k in ids if not 0 <= k < count]
    if bad:
        raise UserError(f"member ids {bad} out of range for an ensemble of {count}")
    return [np.ascontiguousarray(a[ids]) for a in layers]


def _resolve(
    source: NetworkSource, n_joints: int | None, arm: ArmConfig | None
) -> tuple[MLPEnsemble, ArmConfig]:
    """The network and the arm it acts on; the arm must fit the network's in/out sizes."""
    if isinstance(source, MLPEnsemble):
        net = source
        if arm is None:
            if n_joints is None:
                n_joints = (net.in_dim - 2) // 2
            arm = ArmConfig(n_joints=int(n_joints))
    elif isinstance(source, str | Path):
        from neuromanip.rl.policy import load_network

        net, saved = load_network(source)
        arm = arm if arm is not None else saved
    else:
        raise UserError(
            f"expected a network (MLPEnsemble) or a policy file, got {type(source).__name__}"
        )
    if n_joints is not None and int(n_joints) != arm.n_joints:
        raise UserError(f"n_joints={n_joints} does not match the arm's {arm.n_joints} joints")
    if net.in_dim != arm.obs_dim or net.out_dim != 3 * arm.n_joints:
        raise UserError(
            f"the network ({net.in_dim} inputs, {net.out_dim} outputs) does not fit a "
            f"{arm.n_joints}-joint arm ({arm.obs_dim} inputs, {3 * arm.n_joints} outputs)"
        )
    return net, arm


def _gym_observations(
    net: MLPEnsemble, m: int, env_id: str, arm: ArmConfig, episodes: int, seed: int
) -> NDArray[np.float32]:
    """``episodes × steps × obs_dim`` greedy observations of member m through Gymnasium."""
    import dataclasses

    import gymnasium as gym

    import neuromanip.envs  # noqa: F401  (registers the ids)

    if not (isinstance(episodes, int | np.integer) and int(episodes) >= 1):
        raise UserError(f"episodes: {episodes!r} is not allowed; use an integer >= 1")
    if env_id not in gym.registry:
        raise UserError(f"env_id: {env_id!r} is not a registered Gymnasium id")
    options: dict[str, Any] = {k: v for k, v in dataclasses.asdict(arm).items() if k != "n_joints"}
    env = gym.make(env_id, n_joints=arm.n_joints, **options)
    # One observation a step: on the CPU, wherever the network is.
    weights = [net.weight(k)[m : m + 1].cpu() for k in range(net.n_layers)]
    biases = [net.bias(k)[m : m + 1].cpu() for k in range(net.n_layers)]
    runs: list[NDArray[np.float32]] = []
    try:
        for e in range(int(episodes)):
            obs, _ = env.reset(seed=seed if e == 0 else None)
            rows = []
            done = False
            while not done:
                rows.append(np.asarray(obs, dtype=np.float32))
                h = torch.as_tensor(rows[-1]).reshape(1, 1, -1)
                with torch.no_grad():
                    for k in range(net.n_layers - 1):
                        h = torch.relu(torch.baddbmm(biases[k], h, weights[k]))
                    q = torch.baddbmm(biases[-1], h, weights[-1])
                action = greedy_actions(q, arm.n_joints).reshape(-1).numpy()
                obs, _, terminated, truncated, _ = env.step(action)
                done = bool(terminated or truncated)
            if runs and len(rows) != runs[0].shape[0]:
                raise UserError(
                    f"{env_id}: episodes have different lengths ({len(rows)} vs "
                    f"{runs[0].shape[0]}); sample episodes must be of equal length"
                )
            runs.append(np.stack(rows))
    finally:
        env.close()
    return np.stack(runs)
