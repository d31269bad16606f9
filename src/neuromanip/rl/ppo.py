"""Batched PPO (Schulman et al. 2017, GAE: Schulman et al. 2016) for M independent
networks over many simulated arms at once: the second learner of ``reach train``
(``--learner ppo``), beyond the paper.

The actor is the paper's network (an ``MLPEnsemble`` with 3n outputs read as n triplets
of action logits, one categorical distribution per joint); its greedy action per joint
is the argmax of the triplet, so the validation test, the saved policies and every
analysis read it exactly as they read a DQN's Q-values. The critic is a second
ensemble of the same hidden shape with one output.

One round is one 60-step episode on every arm (``envs_per_network`` per network), then
``epochs`` passes of clipped-surrogate updates over that rollout in minibatches. As in
``rl.dqn``: the learning reward is (r − shift)·scale (the paper's reward stays the
test), a time-limit truncation bootstraps from the critic (the observation holds no
clock), and members never share data: member m's weights, arms, action draws and
minibatch order come from generators seeded by ``seed + m``, its loss is its own and its
gradient is clipped by its own norm, so M networks together compute what M separate
runs would.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch

from neuromanip.nets.mlp import MLPEnsemble, resolve_device
from neuromanip.rl.optim_state import adam_state_tensors, load_adam_state
from neuromanip.rl.ppo_config import PPOConfig as PPOConfig
from neuromanip.rl.sampling import gumbel_triplets, reset_members
from neuromanip.rl.validation import GreedyTests
from neuromanip.sim.planar_arm import ArmConfig, PlanarArmBatch


def _streams(seed: int) -> dict[str, Any]:
    """Independent random streams of one network, all derived from its seed (CPU
    generators, as in ``rl.dqn._streams``)."""
    children = np.random.SeedSequence([seed, 7]).spawn(4)
    actor, critic, env, draw = (int(c.generate_state(1, np.uint64)[0] >> 1) for c in children)
    return {
        "actor_seed": actor,
        "critic_seed": critic,
        "env": np.random.default_rng(env),
        "draw": torch.Generator().manual_seed(draw),
    }


def joint_log_probs(logits: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """Log-probability of the actions (..., n) under n categorical triplets of ``logits``
    (..., 3n): the sum over joints of log softmax(triplet)[action]."""
    n = actions.shape[-1]
    log_p = torch.log_softmax(logits.reshape(*logits.shape[:-1], n, 3), dim=-1)
    return log_p.gather(-1, actions[..., None]).squeeze(-1).sum(dim=-1)


def joint_entropy(logits: torch.Tensor, n_joints: int) -> torch.Tensor:
    """Entropy of the n independent triplets, summed over joints: (..., 3n) -> (...)."""
    log_p = torch.log_softmax(logits.reshape(*logits.shape[:-1], n_joints, 3), dim=-1)
    return -(log_p.exp() * log_p).sum(dim=(-1, -2))


def gae(
    rewards: torch.Tensor, values: torch.Tensor, gamma: float, lam: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns of one rollout (no terminal states: the last step bootstraps
    from ``values[T]``): rewards (T, ...), values (T + 1, ...)."""
    steps = rewards.shape[0]
    advantages = torch.empty_like(rewards)
    running = torch.zeros_like(rewards[0])
    for t in range(steps - 1, -1, -1):
        delta = rewards[t] + gamma * values[t + 1] - values[t]
        running = delta + gamma * lam * running
        advantages[t] = running
    return advantages, advantages + values[:steps]


class EnsemblePPO(GreedyTests):
    """M PPO learners on the planar arm, stepped and updated as one batched computation
    (the agent protocol of ``studies.reach.training.ReachTraining``)."""

    def __init__(
        self,
        arm: ArmConfig,
        config: PPOConfig,
        *,
        initial_state: dict[str, torch.Tensor] | None = None,
    ) -> None:
        """M learners; ``initial_state`` (an actor ``MLPEnsemble`` state dict) replaces the
        actor's Xavier initialisation."""
        self.arm_config = arm
        self.config = config
        self.device = resolve_device(config.device)
        m, n = config.networks, arm.n_joints
        self.seeds = [config.member_seed(i) for i in range(m)]
        streams = [_streams(s) for s in self.seeds]
        self.env_rngs: list[np.random.Generator] = [s["env"] for s in streams]
        self.draw_gens: list[torch.Generator] = [s["draw"] for s in streams]
        self.online = MLPEnsemble(
            arm.obs_dim, config.widths, 3 * n, seeds=[s["actor_seed"] for s in streams]
        )
        if initial_state is not None:
            self.online.load_state_dict(initial_state)
        self.critic = MLPEnsemble(
            arm.obs_dim, config.widths, 1, seeds=[s["critic_seed"] for s in streams]
        )
        self.online.to(self.device)
        self.critic.to(self.device)
        self.optimizer = torch.optim.Adam(self._params(), lr=config.learning_rate, foreach=True)
        self.arms = PlanarArmBatch(arm, batch=m * config.envs_per_network)
        self.rounds = 0
        self.steps_per_arm = 0
        self.members: list[int] = list(range(m))  # PPO networks never leave the batch
        self.retired_steps: dict[int, int] = {}
        self.updates = 0
        self.validations = 0
        self.confirmations = 0
        self._last_loss = math.nan

    @property
    def last_loss(self) -> float:
        """Mean PPO loss over networks of the latest round's last minibatch."""
        return self._last_loss

    def temperature(self) -> float:
        """PPO explores by sampling its own policy: no temperature (NaN in the metrics)."""
        return math.nan

    # -- one round: one episode on every arm, then the update -------------------------------
    def _observe(self) -> torch.Tensor:
        c = self.config
        obs = torch.as_tensor(self.arms.observe(), dtype=torch.float32)
        return obs.reshape(c.networks, c.envs_per_network, -1).to(self.device)

    def _sample(self, logits: torch.Tensor) -> torch.Tensor:
        """Actions (M, B, n) drawn from the triplets by Gumbel-max, uniforms from the
        members' CPU generators."""
        return gumbel_triplets(logits, self.draw_gens, self.arm_config.n_joints)

    def run_round(self) -> dict[str, float]:
        """One 60-step episode on every arm with the current policy, then PPO's update."""
        c, arm = self.config, self.arm_config
        m, b, n, steps = c.networks, c.envs_per_network, arm.n_joints, arm.max_steps
        reset_members(self.arms, self.env_rngs, b)
        dev = self.device
        obs_hist = torch.empty(steps + 1, m, b, arm.obs_dim, device=dev)
        act_hist = torch.empty(steps, m, b, n, dtype=torch.int64, device=dev)
        logp_hist = torch.empty(steps, m, b, device=dev)
        rew_hist = torch.empty(steps, m, b, dtype=torch.float64, device=dev)
        obs = self._observe()
        with torch.no_grad():
            for t in range(steps):
                obs_hist[t] = obs
                logits = self.online(obs)
                act = self._sample(logits)
                act_hist[t] = act
                logp_hist[t] = joint_log_probs(logits, act)
                reward = self.arms.step(act.reshape(m * b, n).cpu().numpy())
                rew_hist[t] = torch.as_tensor(reward, device=dev).reshape(m, b)
                obs = self._observe()
            obs_hist[steps] = obs
            # (T + 1, M, B, obs) -> member-major, each member's own critic, and back.
            member_obs = obs_hist.transpose(0, 1).reshape(m, -1, arm.obs_dim)
            values = self.critic(member_obs).reshape(m, steps + 1, b).transpose(0, 1)
            learn_r = ((rew_hist - c.reward_shift) * c.reward_scale).float()
            advantages, returns = gae(learn_r, values, c.gamma, c.gae_lambda)
        self.steps_per_arm += steps
        self._update(obs_hist[:steps], act_hist, logp_hist, advantages, returns)
        self.rounds += 1
        final = rew_hist[-1]
        return {
            "train_final_reward": float(final.mean()),
            "train_success_rate": float((final >= arm.success_reward).double().mean()),
        }

    # -- learning ---------------------------------------------------------------------------
    def _update(
        self,
        obs: torch.Tensor,
        act: torch.Tensor,
        logp: torch.Tensor,
        adv: torch.Tensor,
        ret: torch.Tensor,
    ) -> None:
        """``epochs`` passes of the clipped surrogate (Eq. 7 of Schulman et al. 2017) plus
        the critic's squared error over the rollout, per network, in minibatches."""
        c, n = self.config, self.arm_config.n_joints
        m = c.networks

        def per_member(x: torch.Tensor) -> torch.Tensor:  # (T, M, B, ...) -> (M, T·B, ...)
            return x.transpose(0, 1).reshape(m, -1, *x.shape[3:])

        obs_f, act_f, logp_f, adv_f, ret_f = (per_member(x) for x in (obs, act, logp, adv, ret))
        total = obs_f.shape[1]
        batches = max(1, total // c.minibatch)
        size = total // batches
        rows = torch.arange(m, device=self.device)[:, None]
        for _ in range(c.epochs):
            order = torch.stack([torch.randperm(total, generator=g) for g in self.draw_gens])
            order = order.to(self.device)
            for k in range(batches):
                idx = order[:, k * size : (k + 1) * size]
                loss = self._loss(
                    obs_f[rows, idx], act_f[rows, idx], logp_f[rows, idx],
                    adv_f[rows, idx], ret_f[rows, idx], n,
                )  # fmt: skip
                self.optimizer.zero_grad(set_to_none=True)
                loss.sum().backward()
                self._clip_per_member()
                self.optimizer.step()
                self.updates += 1
                self._last_loss = float(loss.detach().mean())

    def _loss(
        self,
        obs: torch.Tensor,
        act: torch.Tensor,
        old_logp: torch.Tensor,
        adv: torch.Tensor,
        ret: torch.Tensor,
        n_joints: int,
    ) -> torch.Tensor:
        """PPO's loss per network (M,) on one minibatch (advantages normalised per network)."""
        c = self.config
        adv = (adv - adv.mean(dim=1, keepdim=True)) / (adv.std(dim=1, keepdim=True) + 1e-8)
        logits = self.online(obs)
        ratio = torch.exp(joint_log_probs(logits, act) - old_logp)
        clipped = torch.clamp(ratio, 1.0 - c.clip, 1.0 + c.clip)
        policy = -torch.minimum(ratio * adv, clipped * adv).mean(dim=1)
        value = (self.critic(obs).squeeze(-1) - ret).pow(2).mean(dim=1)
        entropy = joint_entropy(logits, n_joints).mean(dim=1)
        return policy + c.value_coef * value - c.entropy_coef * entropy

    def _params(self) -> list[torch.nn.Parameter]:
        """The actor's parameters, then the critic's (the optimiser's order)."""
        return [*self.online.parameters(), *self.critic.parameters()]

    def _clip_per_member(self) -> None:
        """Scale each network's gradient (actor and critic together) to norm at most
        ``max_grad_norm``, by its own norm: the members stay independent."""
        grads = [p.grad for p in self._params() if p.grad is not None]
        m = self.config.networks
        sq = torch.stack([g.reshape(m, -1).pow(2).sum(dim=1) for g in grads]).sum(dim=0)
        scale = (self.config.max_grad_norm / (sq.sqrt() + 1e-6)).clamp(max=1.0)
        for g in grads:
            g.mul_(scale.reshape(m, *([1] * (g.dim() - 1))))

    # -- evaluation: GreedyTests (final_rewards, successes, validate, confirm, passes) --

    # -- checkpoint state -------------------------------------------------------------------
    def state_tensors(self) -> dict[str, torch.Tensor]:
        """Everything needed to resume, as named CPU tensors."""
        tensors: dict[str, torch.Tensor] = {}
        for name, net in (("online", self.online), ("critic", self.critic)):
            for k, v in net.state_dict().items():
                tensors[f"{name}.{k}"] = v.cpu()
        tensors.update(adam_state_tensors(self.optimizer, self._params()))
        for i, g in enumerate(self.draw_gens):
            tensors[f"rng.draw.{i}"] = g.get_state()
        return tensors

    def state_meta(self) -> dict[str, Any]:
        """Counters and numpy generator states (JSON)."""
        return {
            "rounds": self.rounds,
            "steps_per_arm": self.steps_per_arm,
            "updates": self.updates,
            "validations": self.validations,
            "confirmations": self.confirmations,
            "env_rngs": [r.bit_generator.state for r in self.env_rngs],
        }

    def load_state(self, tensors: dict[str, torch.Tensor], meta: dict[str, Any]) -> None:
        """Restore from ``state_tensors`` and ``state_meta``."""
        for name, net in (("online", self.online), ("critic", self.critic)):
            prefix = f"{name}."
            net.load_state_dict(
                {k[len(prefix) :]: v for k, v in tensors.items() if k.startswith(prefix)}
            )
        load_adam_state(self.optimizer, self._params(), tensors)
        for i, g in enumerate(self.draw_gens):
            g.set_state(tensors[f"rng.draw.{i}"].cpu())
        for rng, state in zip(self.env_rngs, meta["env_rngs"], strict=True):
            rng.bit_generator.state = state
        self.rounds = int(meta["rounds"])
        self.steps_per_arm = int(meta["steps_per_arm"])
        self.updates = int(meta["updates"])
        self.validations = int(meta["validations"])
        self.confirmations = int(meta["confirmations"])
