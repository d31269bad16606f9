"""The batched PPO learner's parameters (``PPOConfig``); light: no torch, so the CLI can
show their knobs. ``rl.ppo`` re-exports it.

The knobs ``ReachTraining`` reads (``networks``, ``envs_per_network``, ``validate_every``,
``confirm_pass``, ``budget_episodes``, ``torch_threads``, ``width``, ``seed``, ``device``)
mean what they mean in ``DQNConfig``; the rest are PPO's own (Schulman et al. 2017, with
GAE: Schulman et al. 2016). The values are our choices on tuning runs separate from the
measured ones (``benchmarks/reach_ppo_tuning.py``); the paper's network, reward and test
are kept.
"""

from __future__ import annotations

import dataclasses

from neuromanip.config import Knobs, knob
from neuromanip.rl.config import check_network, hidden_widths_of


@dataclasses.dataclass(frozen=True)
class PPOConfig(Knobs):
    """Batched on-policy PPO over many simulated arms per network (beyond the paper)."""

    width: int = knob(48, "neurons in each of the six hidden layers (paper: 48-512)")
    hidden_layers: int = knob(6, "fully connected ReLU hidden layers (paper: 6)", range=(1, 32))
    hidden_widths: tuple[int, ...] = knob(
        (), "explicit per-layer widths; overrides width and layers"
    )
    networks: int = knob(1, "independent networks M trained together", range=(1, 256))
    seed: int = knob(0, "base seed; network m uses seed + m for everything it draws")
    envs_per_network: int = knob(
        256, "arms each network steps in parallel (one episode each per round)", range=(1, 65536)
    )
    gamma: float = knob(0.95, "discount per 50 ms control step", range=(0.0, 0.9999))
    gae_lambda: float = knob(0.95, "GAE lambda", range=(0.0, 1.0))
    clip: float = knob(0.2, "PPO probability-ratio clip", range=(0.0, 1.0))
    epochs: int = knob(4, "passes over each round's rollout", range=(1, 100))
    minibatch: int = knob(4096, "transitions per gradient step and network", range=(16, 10**7))
    learning_rate: float = knob(1e-3, "Adam step size of actor and critic", range=(0.0, 1.0))
    value_coef: float = knob(0.5, "weight of the critic's squared error", range=(0.0, 100.0))
    entropy_coef: float = knob(0.0, "weight of the policy entropy bonus", range=(0.0, 1.0))
    max_grad_norm: float = knob(
        0.5, "gradient norm clip, per network (members stay independent)", range=(0.0, 1e6)
    )
    reward_shift: float = knob(1.0, "learning reward is (r - shift) * scale")
    reward_scale: float = knob(10.0, "learning reward is (r - shift) * scale")
    validate_every: int = knob(1, "rounds (each: one episode per arm) between validations")
    confirm_pass: bool = knob(
        True,
        "a pass counts only when a confirmation test on 300 goals never used before also "
        "reaches the pass mark (False: the first pass of the paper's test counts)",
    )
    budget_episodes: int = knob(
        2_000_000, "training episodes per network before giving up", range=(1, 10**9)
    )
    torch_threads: int = knob(1, "torch intra-op threads while training", range=(1, 256))
    device: str = knob("cpu", "device of the networks and rollouts: cpu, cuda or cuda:N")

    def check(self) -> None:
        """The allowed widths and per-layer widths; the device name's format."""
        check_network(self.width, self.hidden_widths, self.device)

    @property
    def widths(self) -> tuple[int, ...]:
        """Hidden widths of the actor and of the critic."""
        return hidden_widths_of(self.width, self.hidden_layers, self.hidden_widths)

    def member_seed(self, m: int) -> int:
        """Seed of network ``m``."""
        return self.seed + m
