"""What the pruning study measures on a network: greedy sample episodes (the inputs of
Eq. 2) and the paired accuracy on a network's fixed 300 validation goals."""

from __future__ import annotations

import numpy as np

from neuromanip.analysis.sampling import sample_episode_observations
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.dqn import DQNConfig
from neuromanip.rl.validation import VALIDATION_EPISODES, run_greedy_episodes
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.prune.seeds import EVAL_STREAM


def total_neurons(widths: tuple[int, ...] | list[int]) -> int:
    """Hidden neurons of a network with these hidden widths."""
    return int(sum(int(w) for w in widths))


def evaluate(arm: ArmConfig, dqn: DQNConfig, net: MLPEnsemble, m: int) -> tuple[int, float]:
    """Validation test of a one-member network on network m's fixed 300 goals (goal
    stream 3, unused by training): (successes, mean final reward)."""
    rng = np.random.default_rng([dqn.member_seed(m), EVAL_STREAM, 0])
    rewards = run_greedy_episodes(net, arm, [rng], VALIDATION_EPISODES)
    return int((rewards >= arm.success_reward).sum()), float(rewards.mean())


def sample(arm: ArmConfig, net: MLPEnsemble, seed: int, episodes: int) -> np.ndarray:
    """Observations of ``episodes`` greedy episodes of a one-member network."""
    return sample_episode_observations(net, episodes=episodes, seed=seed, arm=arm, member=0)
