"""What the pruning study measures on a network: greedy sample episodes (the inputs of
Eq. 2) and the paired accuracy on a network's fixed 300 validation goals."""

from __future__ import annotations

import numpy as np

from neuromanip.analysis.sampling import sample_episode_observations
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.dqn import CONFIRM_STREAM, DQNConfig
from neuromanip.rl.validation import VALIDATION_EPISODES, run_greedy_episodes
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.prune.seeds import EVAL_STREAM

#: Index of the confirmation goals of a reduced network that needs no retraining (its
#: retraining's own confirmations count up from 0 under the same seed).
UNTRAINED_CONFIRM_INDEX = 1_000_000


def total_neurons(widths: tuple[int, ...] | list[int]) -> int:
    """Hidden neurons of a network with these hidden widths."""
    return int(sum(int(w) for w in widths))


def _final_rewards(arm: ArmConfig, net: MLPEnsemble, entropy: list[int]) -> np.ndarray:
    """Greedy final rewards of a one-member network on 300 goals drawn from ``entropy``."""
    rng = np.random.default_rng(entropy)
    return run_greedy_episodes(net, arm, [rng], VALIDATION_EPISODES)[0]


def evaluate(arm: ArmConfig, dqn: DQNConfig, net: MLPEnsemble, m: int) -> tuple[int, float]:
    """Validation test of a one-member network on network m's fixed 300 goals (goal
    stream 3, unused by training): (successes, mean final reward)."""
    rewards = _final_rewards(arm, net, [dqn.member_seed(m), EVAL_STREAM, 0])
    return int((rewards >= arm.success_reward).sum()), float(rewards.mean())


def confirm(arm: ArmConfig, net: MLPEnsemble, seed: int) -> int:
    """Successes of a one-member network on 300 goals never used before: the confirmation
    test's stream (``rl.dqn.CONFIRM_STREAM``) under ``seed`` (a job's own retraining seed)
    at an index no training reaches."""
    rewards = _final_rewards(arm, net, [seed, CONFIRM_STREAM, UNTRAINED_CONFIRM_INDEX])
    return int((rewards >= arm.success_reward).sum())


def sample(arm: ArmConfig, net: MLPEnsemble, seed: int, episodes: int) -> np.ndarray:
    """Observations of ``episodes`` greedy episodes of a one-member network."""
    return sample_episode_observations(net, episodes=episodes, seed=seed, arm=arm, member=0)
