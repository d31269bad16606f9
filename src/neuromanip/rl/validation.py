"""The paper's validation test (Feldotto et al. 2022, section 3).

300 test episodes; an episode succeeds when its final reward is at least r̄ = 0.9; a
network passes when the one-sided binomial test rejects "accuracy ≤ ρ̄ = 0.9" at
α = 0.05, i.e. when P(X ≥ k | n = 300, p = 0.9) ≤ 0.05 for its k successes (k ≥ 279).

The arms are simulated on the CPU (numpy); the Q-function may live on any torch device:
each step's observations go to it in one batch and the actions come back in one.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from functools import lru_cache

import numpy as np
import torch
from scipy.stats import binom

from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.sim.planar_arm import ArmConfig, PlanarArmBatch

VALIDATION_EPISODES = 300
REQUIRED_ACCURACY = 0.9
SIGNIFICANCE = 0.05


@lru_cache(maxsize=64)
def required_successes(
    episodes: int = VALIDATION_EPISODES,
    accuracy: float = REQUIRED_ACCURACY,
    alpha: float = SIGNIFICANCE,
) -> int:
    """Smallest k with P(X ≥ k) ≤ α for X ~ Binomial(episodes, accuracy)."""
    ks = np.arange(episodes + 1)
    p_at_least = binom.sf(ks - 1, episodes, accuracy)
    return int(ks[np.argmax(p_at_least <= alpha)])


def greedy_actions(q_values: torch.Tensor, n_joints: int) -> torch.Tensor:
    """Per-joint argmax of Q-values (..., 3n) read as n triplets -> (..., n) in {0, 1, 2}."""
    return q_values.reshape(*q_values.shape[:-1], n_joints, 3).argmax(dim=-1)


def device_of(q_function: Callable[[torch.Tensor], torch.Tensor]) -> torch.device:
    """The device a Q-function's inputs belong on: that of its first parameter when it is
    a ``torch.nn.Module`` (or a bound method of one), else the CPU."""
    module = q_function if isinstance(q_function, torch.nn.Module) else None
    if module is None and isinstance(getattr(q_function, "__self__", None), torch.nn.Module):
        module = q_function.__self__  # type: ignore[attr-defined]
    if module is not None:
        for tensor in itertools.chain(module.parameters(), module.buffers()):
            return tensor.device
    return torch.device("cpu")


def run_greedy_episodes(
    q_function: Callable[[torch.Tensor], torch.Tensor],
    config: ArmConfig,
    rngs: list[np.random.Generator],
    episodes: int,
    *,
    device: torch.device | str | None = None,
) -> np.ndarray:
    """Final rewards (M, episodes) of M greedy policies, member m on goals from ``rngs[m]``.

    ``q_function`` maps observations (M, B, obs_dim) to Q-values (M, B, 3n); the
    observations are moved to ``device`` (default: the network's, see ``device_of``) and
    the Q-values, on whatever device, back to the CPU. The rewards are numpy.
    """
    target = device_of(q_function) if device is None else torch.device(device)
    members = len(rngs)
    arm = PlanarArmBatch(config, batch=members * episodes)
    for m, rng in enumerate(rngs):
        mask = np.zeros(members * episodes, dtype=bool)
        mask[m * episodes : (m + 1) * episodes] = True
        arm.reset(rng, mask)
    reward = np.zeros(members * episodes)
    with torch.no_grad():
        for _ in range(config.max_steps):
            obs = torch.as_tensor(arm.observe(), dtype=torch.float32).to(target)
            q = q_function(obs.reshape(members, episodes, -1))
            act = greedy_actions(q, config.n_joints).reshape(members * episodes, -1)
            reward = arm.step(act.cpu().numpy())
    return reward.reshape(members, episodes)


def passes(successes: int, episodes: int = VALIDATION_EPISODES) -> bool:
    """Whether ``successes`` of ``episodes`` pass the one-sided binomial test."""
    return successes >= required_successes(episodes)


#: Goal stream of the confirmation tests (``GreedyTests.confirm``); see ``validation_rngs``.
CONFIRM_STREAM = 4


def validation_rngs(seeds: list[int], stream: int, index: int) -> list[np.random.Generator]:
    """Fresh, reproducible goal generators for validation ``index`` of ``stream``: 1 the
    paper's validation test, 2 the held-out test, 3 the pruning study's fixed goals
    (``studies.prune.measure``), 4 the confirmation test (``CONFIRM_STREAM``)."""
    return [np.random.default_rng([s, stream, index]) for s in seeds]


class GreedyTests:
    """The tests of a reach learner's greedy policy, shared by every learner: the class
    provides ``online`` (the network whose 3n outputs are read as triplets),
    ``arm_config``, ``seeds`` (one per row), ``members`` (the network each row belongs
    to), ``retired_steps`` (where networks that left the batch left it), ``device`` and
    the counters ``steps_per_arm``, ``validations`` and ``confirmations``."""

    online: MLPEnsemble
    arm_config: ArmConfig
    seeds: list[int]
    members: list[int]
    retired_steps: dict[int, int]
    device: torch.device
    steps_per_arm: int
    validations: int
    confirmations: int

    def env_steps_per_network(self) -> list[int]:
        """Control steps per arm each network has run (the batch's count, or where it
        left), in network order."""
        total = len(self.members) + len(self.retired_steps)
        return [self.retired_steps.get(m, self.steps_per_arm) for m in range(total)]

    def final_rewards(
        self, stream: int, index: int, episodes: int = VALIDATION_EPISODES
    ) -> np.ndarray:
        """Greedy final rewards (M, episodes) on fresh goals of ``stream``/``index``."""
        rngs = validation_rngs(self.seeds, stream, index)
        return run_greedy_episodes(self.online, self.arm_config, rngs, episodes, device=self.device)

    def successes(self, stream: int, index: int) -> np.ndarray:
        """Successes per network (final reward ≥ r̄) on 300 greedy episodes of goals
        ``stream``/``index``."""
        rewards = self.final_rewards(stream=stream, index=index)
        return (rewards >= self.arm_config.success_reward).sum(axis=1)

    def validate(self) -> np.ndarray:
        """The paper's validation test on 300 fresh episodes: successes per network."""
        self.validations += 1
        return self.successes(stream=1, index=self.validations - 1)

    def confirm(self) -> np.ndarray:
        """The confirmation test: the paper's test on 300 goals never used before (stream
        4, a new index each time): successes per network."""
        self.confirmations += 1
        return self.successes(stream=CONFIRM_STREAM, index=self.confirmations - 1)

    def passes(self, successes: int) -> bool:
        """Whether a success count passes the validation test."""
        return passes(int(successes))
