"""DQN (Mnih et al. 2015) for M independent networks trained side by side.

The network has 3n outputs read as n triplets of Q-values, one triplet per joint (the
paper's output layer). Each triplet is a branch of a factored Q-function (the action
branching of Tavakoli et al. 2018): the branches share the TD target
y = R + γᵏ · mean_j Q̄_j(s', argmax_a Q_j(s', a)) (double Q-learning per branch).

Design choices beyond the paper (it fixes the reward, step, horizon and threshold only):

* Softmax (Boltzmann) exploration per joint triplet (paper), sampled by the Gumbel-max
  trick with a temperature decaying exponentially to ``temperature_end``.
* Reward (r − 1)·10 for learning: an affine map with positive scale, so the optimal
  policy is unchanged, but values near the goal are ≈ −20·d/(1−γ) rather than ≈ 1/(1−γ):
  the paper's flat reward ((1/(d+1))² changes by 0.017 between d = 0.05 and 0.06) no
  longer drowns in the size of Q. The paper's reward and 0.9 threshold remain the test.
* γ = 0.95 (20-step horizon ≈ one reach), 3-step returns, Polyak target updates,
  Huber loss, Adam, many arms stepped in parallel per network.
* Time-limit truncation bootstraps (the observation holds no clock).

Members never share data: member m's initial weights, arms, exploration and replay
sampling come only from generators seeded by ``seed + m``, and the loss is the sum of
the members' own losses, so training M networks together computes what M separate
runs would.

Networks that have passed leave the batch (``retire``, called by the training when
``DQNConfig.retire_passed``): their rows go from the networks, Adam moments, replay
memory, arms and generators, so a round costs only what the networks still learning
need, and every remaining network computes exactly what it did before. ``members``
names the networks the rows belong to.

Devices (``DQNConfig.device``): the online and target networks, the Adam moments, the
replay memory and the round's histories live on the configured torch device; the arms
are simulated on the CPU (numpy), so each control step moves the observations there in
one batch and the chosen actions back in one. Random draws stay on the CPU (see
``_streams``), and checkpoints hold CPU tensors that load onto the configured device, so
a run saved on one device resumes on another. On the CPU every number is the same as
before devices existed (``tests/test_device.py``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch

from neuromanip.nets.mlp import MLPEnsemble, resolve_device
from neuromanip.rl.config import ALLOWED_WIDTHS as ALLOWED_WIDTHS
from neuromanip.rl.config import DQNConfig as DQNConfig
from neuromanip.rl.optim_state import adam_state_tensors, load_adam_state, select_adam_state
from neuromanip.rl.replay import EnsembleReplay
from neuromanip.rl.sampling import gumbel_triplets, reset_members
from neuromanip.rl.validation import CONFIRM_STREAM as CONFIRM_STREAM
from neuromanip.rl.validation import GreedyTests, greedy_actions
from neuromanip.rl.validation import validation_rngs as validation_rngs
from neuromanip.sim.planar_arm import ArmConfig, PlanarArmBatch


def _streams(seed: int) -> dict[str, Any]:
    """Independent random streams of one network, all derived from its seed.

    The torch generators are CPU generators whatever ``DQNConfig.device`` is: a
    torch.Generator belongs to one device and a CUDA generator draws different numbers
    from the same seed, so exploration noise and replay indices are drawn on the CPU and
    then moved. That keeps a CPU run's numbers exactly what they were, keeps the draws the
    same on every device, and lets a checkpoint's generator states resume anywhere.
    """
    children = np.random.SeedSequence(seed).spawn(4)
    init, env, explore, sample = (int(c.generate_state(1, np.uint64)[0] >> 1) for c in children)
    return {
        "init_seed": init,
        "env": np.random.default_rng(env),
        "explore": torch.Generator().manual_seed(explore),
        "sample": torch.Generator().manual_seed(sample),
    }


class EnsembleDQN(GreedyTests):
    """M DQN learners on the planar arm, stepped and updated as one batched computation."""

    def __init__(
        self,
        arm: ArmConfig,
        config: DQNConfig,
        *,
        initial_state: dict[str, torch.Tensor] | None = None,
    ) -> None:
        """M learners; ``initial_state`` (an ``MLPEnsemble`` state dict) replaces the
        Xavier initialisation, e.g. to retrain a pruned network."""
        self.arm_config = arm
        self.config = config
        self.device = resolve_device(config.device)
        m = config.networks
        self.seeds = [config.member_seed(i) for i in range(m)]
        streams = [_streams(s) for s in self.seeds]
        self.env_rngs: list[np.random.Generator] = [s["env"] for s in streams]
        self.explore_gens: list[torch.Generator] = [s["explore"] for s in streams]
        self.sample_gens: list[torch.Generator] = [s["sample"] for s in streams]
        n = arm.n_joints
        # Built and initialised on the CPU (CPU generators), then moved to the device.
        self.online = MLPEnsemble(
            arm.obs_dim, config.widths, 3 * n, seeds=[s["init_seed"] for s in streams]
        )
        if initial_state is not None:
            self.online.load_state_dict(initial_state)
        self.online.to(self.device)
        self.target = MLPEnsemble(arm.obs_dim, config.widths, 3 * n, seeds=[0] * m)
        self.target.to(self.device)
        self.target.load_state_dict(self.online.state_dict())
        self.target.requires_grad_(False)
        self.optimizer = torch.optim.Adam(
            self.online.parameters(), lr=config.learning_rate, foreach=True
        )
        self.replay = EnsembleReplay(m, config.buffer_size, arm.obs_dim, n, device=self.device)
        self.arms = PlanarArmBatch(arm, batch=m * config.envs_per_network)
        self.members: list[int] = list(range(m))
        """The network each row belongs to (all of them until some retire)."""
        self.retired_steps: dict[int, int] = {}
        """Control steps per arm at which each retired network left the batch."""
        self.rounds = 0
        self.steps_per_arm = 0
        self.updates = 0
        self.validations = 0
        self.confirmations = 0
        self._last_loss: torch.Tensor | None = None

    @property
    def last_loss(self) -> float:
        """Mean loss over networks of the latest update (NaN before the first); read
        once per round, so a device run does not wait for it at every step."""
        return math.nan if self._last_loss is None else float(self._last_loss)

    # -- acting ---------------------------------------------------------------------------
    def temperature(self) -> float:
        """Softmax temperature at the current step (exponential decay, then constant)."""
        c = self.config
        frac = min(1.0, self.steps_per_arm / max(1, c.temperature_decay_steps))
        return float(c.temperature_start * (c.temperature_end / c.temperature_start) ** frac)

    def explore_actions(self, q: torch.Tensor) -> torch.Tensor:
        """Softmax exploration per joint triplet via Gumbel-max: (M, B, 3n) -> (M, B, n),
        on the device of ``q``."""
        # Uniforms from the members' CPU generators, then moved (``_streams``: the same
        # draws on every device).
        return gumbel_triplets(q / self.temperature(), self.explore_gens, self.arm_config.n_joints)

    # -- one round: one episode on every arm ------------------------------------------------
    def run_round(self) -> dict[str, float]:
        """Run one 60-step episode on every arm, learning once per step; store transitions."""
        c, arm = self.config, self.arm_config
        m, b, n, steps = len(self.members), c.envs_per_network, arm.n_joints, arm.max_steps
        reset_members(self.arms, self.env_rngs, b)
        dev = self.device
        obs_hist = torch.empty(steps + 1, m, b, arm.obs_dim, device=dev)
        act_hist = torch.empty(steps, m, b, n, dtype=torch.int64, device=dev)
        rew_hist = torch.empty(steps, m, b, dtype=torch.float64, device=dev)
        obs = self._observe()
        learning_starts = c.learning_starts_rounds * b * steps
        for t in range(steps):
            obs_hist[t] = obs
            with torch.no_grad():
                act = self.explore_actions(self.online(obs))
            # The arms are numpy on the CPU: the actions go there in one batch.
            act_cpu = act.reshape(m * b, n).cpu().numpy()
            # The update learns from the replay memory only (this round's transitions are
            # pushed at its end), so it is issued before the arms step: on a GPU it runs
            # while the CPU simulates; on the CPU the order changes no number.
            if self.replay.size >= learning_starts:
                self._last_loss = self._update()
            reward = self.arms.step(act_cpu)
            obs = self._observe()
            act_hist[t] = act
            rew_hist[t] = torch.as_tensor(reward, device=dev).reshape(m, b)
            self.steps_per_arm += 1
        obs_hist[steps] = obs
        self._store(obs_hist, act_hist, rew_hist)
        self.rounds += 1
        final = rew_hist[-1]
        return {
            "train_final_reward": float(final.mean()),
            "train_success_rate": float((final >= arm.success_reward).double().mean()),
        }

    def _observe(self) -> torch.Tensor:
        """The arms' observations (M, B, obs_dim) as float32 on the device, in one move."""
        c = self.config
        obs = torch.as_tensor(self.arms.observe(), dtype=torch.float32)
        return obs.reshape(len(self.members), c.envs_per_network, -1).to(self.device)

    # -- networks leaving the batch -------------------------------------------------------
    def retire(self, networks: list[int]) -> None:
        """Take ``networks`` (network ids, see ``members``) out of the batch: their rows
        leave the online and target networks, the Adam moments, the replay memory, the
        arms and the generator lists. The others' numbers are unchanged."""
        gone = set(networks) & set(self.members)
        if not gone:
            return
        rows = [r for r, mid in enumerate(self.members) if mid not in gone]
        if not rows:
            raise ValueError("retire: at least one network must stay in the batch")
        for mid in sorted(gone):
            self.retired_steps[mid] = self.steps_per_arm
        old_params = list(self.online.parameters())
        online = self.online.select(rows)
        optimizer = torch.optim.Adam(
            online.parameters(), lr=self.config.learning_rate, foreach=True
        )
        select_adam_state(self.optimizer, old_params, optimizer, list(online.parameters()), rows)
        self.online, self.optimizer = online, optimizer
        self.target = self.target.select(rows)
        self.target.requires_grad_(False)
        self.replay.select(rows)
        self.arms = PlanarArmBatch(self.arm_config, batch=len(rows) * self.config.envs_per_network)
        for name in ("members", "seeds", "env_rngs", "explore_gens", "sample_gens"):
            values = getattr(self, name)
            setattr(self, name, [values[r] for r in rows])

    def _store(self, obs: torch.Tensor, act: torch.Tensor, rew: torch.Tensor) -> None:
        """Turn one round's histories (on one device) into n-step transitions and push
        them."""
        c = self.config
        steps = act.shape[0]
        r = ((rew - c.reward_shift) * c.reward_scale).float()
        t_index = torch.arange(steps, device=r.device)
        horizon = torch.clamp(steps - t_index, max=c.n_step)  # h_t = min(n, T − t)
        ret = torch.zeros_like(r)
        for k in range(c.n_step):
            valid = (t_index + k < steps).float()[:, None, None]
            shifted = torch.roll(r, -k, dims=0) * valid
            ret += (c.gamma**k) * shifted
        next_obs = obs[t_index + horizon]
        discount = (c.gamma ** horizon.double()).float()[:, None, None].expand_as(r)

        def flat(x: torch.Tensor) -> torch.Tensor:
            # (T, M, B, ...) -> (M, T·B, ...)
            return x.transpose(0, 1).reshape(x.shape[1], steps * x.shape[2], *x.shape[3:])

        self.replay.push(flat(obs[:steps]), flat(act), flat(ret), flat(next_obs), flat(discount))

    # -- learning ---------------------------------------------------------------------------
    def update(self) -> float:
        """One gradient step on every network; returns the mean loss over networks."""
        loss = self._update()
        self._last_loss = loss
        return float(loss)

    def _update(self) -> torch.Tensor:
        """``update`` without waiting for the device: the mean loss as a 0-d tensor."""
        c = self.config
        n = self.arm_config.n_joints
        obs, act, ret, next_obs, discount = self.replay.sample(c.batch_size, self.sample_gens)
        m, bs = ret.shape
        # Step 1: Q(s, a_j) of the taken action in every joint branch.
        q_taken = self.online(obs).reshape(m, bs, n, 3).gather(-1, act[..., None]).squeeze(-1)
        with torch.no_grad():
            # Step 2: double Q — the online net picks a', the target net values it.
            best_next = self.online(next_obs).reshape(m, bs, n, 3).argmax(dim=-1, keepdim=True)
            q_next = self.target(next_obs).reshape(m, bs, n, 3).gather(-1, best_next)
            # Step 3: shared target over branches, y = R + γᵏ · mean_j Q̄_j(s', a'_j).
            target = ret + discount * q_next.squeeze(-1).mean(dim=-1)
        # Step 4: Huber loss per network, summed so each network sees only its own loss.
        per_elem = torch.nn.functional.smooth_l1_loss(
            q_taken, target[..., None].expand_as(q_taken), reduction="none"
        )
        loss_per_net = per_elem.mean(dim=(1, 2))
        self.optimizer.zero_grad(set_to_none=True)
        loss_per_net.sum().backward()
        self.optimizer.step()
        # Step 5: Polyak-average the target network towards the online one.
        with torch.no_grad():
            torch._foreach_lerp_(
                list(self.target.parameters()), list(self.online.parameters()), c.target_tau
            )
        self.updates += 1
        return loss_per_net.detach().mean()

    # -- evaluation (GreedyTests: final_rewards, successes, validate, confirm) ---------
    def act_greedy(self, obs: torch.Tensor) -> torch.Tensor:
        """Greedy actions (M, B, n) on the CPU for observations (M, B, obs_dim) on any
        device."""
        with torch.no_grad():
            q = self.online(obs.to(self.device))
            return greedy_actions(q, self.arm_config.n_joints).cpu()

    # -- checkpoint state -------------------------------------------------------------------
    def state_tensors(self) -> dict[str, torch.Tensor]:
        """Everything needed to resume, as named CPU tensors (whatever the device)."""
        tensors: dict[str, torch.Tensor] = {}
        for k, v in self.online.state_dict().items():
            tensors[f"online.{k}"] = v.cpu()
        for k, v in self.target.state_dict().items():
            tensors[f"target.{k}"] = v.cpu()
        tensors.update(adam_state_tensors(self.optimizer, list(self.online.parameters())))
        for mid, g in zip(self.members, self.explore_gens, strict=True):
            tensors[f"rng.explore.{mid}"] = g.get_state()
        for mid, g in zip(self.members, self.sample_gens, strict=True):
            tensors[f"rng.sample.{mid}"] = g.get_state()
        tensors.update(self.replay.state())
        return tensors

    def state_meta(self) -> dict[str, Any]:
        """Counters and numpy generator states (JSON)."""
        return {
            "rounds": self.rounds,
            "steps_per_arm": self.steps_per_arm,
            "updates": self.updates,
            "validations": self.validations,
            "confirmations": self.confirmations,
            "replay_pointer": self.replay.pointer,
            "env_rngs": [r.bit_generator.state for r in self.env_rngs],
            "members": list(self.members),
            "retired_steps": {str(k): v for k, v in self.retired_steps.items()},
        }

    def load_state(self, tensors: dict[str, torch.Tensor], meta: dict[str, Any]) -> None:
        """Restore from ``state_tensors`` and ``state_meta`` (tensors on any device,
        placed on this learner's: a run resumes on another device than it was saved on).
        Networks that had left the batch leave it here too, before the rows are filled."""
        members = [int(x) for x in meta.get("members", self.members)]
        self.retire([m for m in self.members if m not in members])
        if members != self.members:
            raise ValueError(f"the checkpoint's networks {members} are not {self.members}")
        prefix_online = {k[7:]: v for k, v in tensors.items() if k.startswith("online.")}
        prefix_target = {k[7:]: v for k, v in tensors.items() if k.startswith("target.")}
        self.online.load_state_dict(prefix_online)
        self.target.load_state_dict(prefix_target)
        load_adam_state(self.optimizer, list(self.online.parameters()), tensors)
        for mid, g in zip(self.members, self.explore_gens, strict=True):
            g.set_state(tensors[f"rng.explore.{mid}"].cpu())
        for mid, g in zip(self.members, self.sample_gens, strict=True):
            g.set_state(tensors[f"rng.sample.{mid}"].cpu())
        self.replay.load(tensors, int(meta["replay_pointer"]))
        for rng, state in zip(self.env_rngs, meta["env_rngs"], strict=True):
            rng.bit_generator.state = state
        self.rounds = int(meta["rounds"])
        self.steps_per_arm = int(meta["steps_per_arm"])
        self.updates = int(meta["updates"])
        self.validations = int(meta["validations"])
        self.confirmations = int(meta.get("confirmations", 0))
        self.retired_steps = {int(k): int(v) for k, v in meta.get("retired_steps", {}).items()}
