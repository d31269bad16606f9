"""Ours vs Stable-Baselines3 PPO on the planar reaching task: env steps and wall time to a
confirmed pass of the paper's validation test, both learners in one run on one machine.

A pass is confirmed (the rule of ``studies.reach.training``): at the validation where the
paper's test passes, a confirmation test on 300 goals never used before
(``CONFIRM_STREAM``) passes too; both learners are held to it.

Both learners use the paper's network (six hidden ReLU layers of ``--width``) and are
judged by the project's validation code (``neuromanip.rl.validation``): 300 fresh goals
per validation (``validation_rngs([seed], stream 1, index)``), greedy actions
(``greedy_actions``: the per-joint argmax of the network's 3n outputs read as n
triplets), final reward >= 0.9, a pass at >= 279 successes (``passes``).

* ours: ``EnsembleDQN`` through ``ReachTraining`` (one network, ``DQNConfig``'s defaults:
  32 arms, validated every 2 rounds = 3,840 env steps), until it passes.
* ours, batched PPO (``--learner ppo``, beyond the paper): ``EnsemblePPO`` through the
  same ``ReachTraining`` (one network, ``PPOConfig``'s defaults: one episode on each of
  its arms per round, validated every round), until it passes; ``--no-ours-ppo`` leaves
  it out.
* PPO (the main peer): ``MultiDiscrete`` actions natively, on
  ``gymnasium.make("neuromanip/ReachPlanar-v0", n_joints=n)``, 16 envs (``make_vec_env``),
  the paper's network as policy and as value network (separate), n_steps 256 and batch
  256 (4,096 steps and 16 minibatches per update), SB3's other defaults (10 epochs, Adam
  3e-4, gamma 0.99, GAE 0.95, clip 0.2). n_steps and batch were chosen on tuning runs
  separate from the measured one (``results/reach_vs_sb3_ppo_tuning.json``: 900 s each,
  two at a time; the SB3 defaults n_steps 2048 / batch 64 reached 22/300 in 1,200 s,
  512/512 195/300, 256/256 274/300, 128/128 220/300, 256/256 with Adam 1e-3 129/300).
  Its greedy action per joint is the argmax of that joint's 3 action logits, which
  ``greedy_actions`` computes from the concatenated logits, so it is SB3's deterministic
  action. It is validated after every policy update until a confirmed pass,
  ``--ppo-max-steps`` are spent or ``--ppo-wall-s`` have passed.
* SB3 DQN (optional, ``--dqn-wall-s`` > 0): actions flattened to Discrete(3**n); it never
  passed before (best 201/300 in 600 s: ``results/reach_vs_sb3_600s.json``), so the
  default run leaves it out.

Wall time counts training and validation, from the start of training to the pass; both
run with one torch thread.

    nice -n 10 python benchmarks/reach_vs_sb3.py --joints 3 --width 48
"""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import neuromanip  # noqa: F401  (registers the env ids)
from neuromanip.envs import FlattenReachActions
from neuromanip.rl.dqn import CONFIRM_STREAM, DQNConfig, validation_rngs
from neuromanip.rl.ppo_config import PPOConfig
from neuromanip.rl.validation import VALIDATION_EPISODES, passes, run_greedy_episodes
from neuromanip.runs import atomic_write_json
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.reach.training import ReachTraining

ENV_ID = "neuromanip/ReachPlanar-v0"
QFunction = Callable[[torch.Tensor], torch.Tensor]


def successes(q_function: QFunction, arm: ArmConfig, seed: int, index: int, stream: int = 1) -> int:
    """The paper's validation test ``index`` for one learner (the code ours uses); stream
    ``CONFIRM_STREAM``: the confirmation test on goals never used before."""
    rngs = validation_rngs([seed], stream=stream, index=index)
    rewards = run_greedy_episodes(q_function, arm, rngs, VALIDATION_EPISODES)
    return int((rewards[0] >= arm.success_reward).sum())


def run_ours(
    arm: ArmConfig, width: int, seed: int, learner: str = "dqn", sets: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Train our DQN (or batched PPO, ``learner="ppo"``; ``sets``: its knobs) with one
    network to a confirmed pass; its steps and wall time to the pass."""
    with tempfile.TemporaryDirectory() as tmp:
        fields = {"width": width, "seed": seed, "networks": 1, **(sets or {})}
        dqn = PPOConfig(**fields) if learner == "ppo" else DQNConfig(**fields)
        training = ReachTraining(
            arm, dqn, Path(tmp) / "run", checkpoint_every_s=1e9, transfer_episodes=0
        )
        cpu_start = time.process_time()
        results = training.run()
        cpu_s = time.process_time() - cpu_start
        validations = training.agent.validations
    return {
        "passed": bool(results["passed"][0]),
        "env_steps": int(results["env_steps"]),
        "wall_s": float(results["wall_s"]),
        "cpu_s": cpu_s,
        "env_steps_per_s": results["env_steps"] / results["wall_s"],
        "successes": results["successes_at_confirmation"][0],
        "confirmation_successes": results["confirmation_successes"][0],
        "first_pass_successes": int(results["successes"][0]),
        "episodes_to_first_pass": results["episodes_to_validate"][0],
        "episodes_to_confirm": results["episodes_to_confirm"][0],
        "validations": validations,
        "gradient_steps": int(results["gradient_steps"]),
    }


def ppo_logits(model: Any) -> QFunction:
    """PPO's action logits, (M, B, obs) -> (M, B, 3n): joint j's three at 3j .. 3j + 2."""
    policy = model.policy

    def q(obs: torch.Tensor) -> torch.Tensor:
        dist = policy.get_distribution(obs.reshape(-1, obs.shape[-1]))
        logits = torch.cat([d.logits for d in dist.distribution], dim=-1)
        return logits.reshape(*obs.shape[:-1], -1)

    return q


def dqn_triplets(model: Any, n_joints: int) -> QFunction:
    """SB3 DQN's greedy flat action as n one-hot triplets (the same argmax read back)."""
    powers = 3 ** torch.arange(n_joints)

    def q(obs: torch.Tensor) -> torch.Tensor:
        flat = model.q_net(obs.reshape(-1, obs.shape[-1])).argmax(dim=-1)
        digits = (flat[:, None] // powers) % 3
        one_hot = torch.nn.functional.one_hot(digits, 3).float()
        return one_hot.reshape(*obs.shape[:-1], 3 * n_joints)

    return q


def train_until_pass(
    model: Any, q_function: QFunction, arm: ArmConfig, seed: int, max_steps: int, wall_s: float
) -> dict[str, Any]:
    """``model.learn`` with the validation test after every policy update; stops at the
    first pass, after ``max_steps`` env steps or ``wall_s`` seconds."""
    from stable_baselines3.common.callbacks import BaseCallback

    state: dict[str, Any] = {
        "curve": [],
        "passed_at": None,
        "first_pass": None,
        "confirmations": 0,
        "stop": False,
        "seen": -1,
    }
    start = time.perf_counter()
    cpu_start = time.process_time()

    def validate(num_timesteps: int, updates: int) -> None:
        if updates == state["seen"] or state["passed_at"] is not None:
            return
        state["seen"] = updates
        k = successes(q_function, arm, seed, len(state["curve"]))
        confirmation = None
        if passes(k):  # the confirmed rule: 300 goals never used before must pass too
            if state["first_pass"] is None:
                state["first_pass"] = (round(time.perf_counter() - start, 3), num_timesteps, k)
            confirmation = successes(
                q_function, arm, seed, state["confirmations"], stream=CONFIRM_STREAM
            )
            state["confirmations"] += 1
        elapsed = time.perf_counter() - start
        state["curve"].append([round(elapsed, 3), num_timesteps, k, confirmation])
        if confirmation is not None and passes(confirmation):
            state["passed_at"] = (elapsed, num_timesteps, k, confirmation)
            state["cpu_s"] = time.process_time() - cpu_start
            state["stop"] = True

    class Validate(BaseCallback):
        def _on_rollout_start(self) -> None:  # after each update (and before the first)
            validate(self.num_timesteps, int(getattr(self.model, "_n_updates", 0)))

        def _on_step(self) -> bool:
            if time.perf_counter() - start >= wall_s:
                state["stop"] = True
            return not state["stop"]

        def _on_training_end(self) -> None:  # the last update of the step budget
            validate(self.num_timesteps, int(getattr(self.model, "_n_updates", 0)))

    model.learn(total_timesteps=max_steps, callback=Validate())
    total_s = time.perf_counter() - start
    best = max((row[2] for row in state["curve"]), default=0)
    passed = state["passed_at"]
    first = state["first_pass"]
    return {
        "passed": passed is not None,
        "env_steps": passed[1] if passed else int(model.num_timesteps),
        "wall_s": passed[0] if passed else total_s,
        "cpu_s": state.get("cpu_s", time.process_time() - cpu_start),
        "env_steps_per_s": model.num_timesteps / total_s,
        "successes": passed[2] if passed else best,
        "confirmation_successes": passed[3] if passed else None,
        "best_successes": best,
        "first_pass_wall_s_steps_successes": list(first) if first else None,
        "validations": len(state["curve"]),
        "confirmations": state["confirmations"],
        "curve_wall_s_steps_successes_confirmation": state["curve"],
    }


def run_ppo(args: argparse.Namespace, arm: ArmConfig) -> dict[str, Any]:
    """SB3 PPO on 16 Gymnasium envs with the paper's network as actor and critic."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    env = make_vec_env(
        ENV_ID, n_envs=args.ppo_envs, seed=args.seed, env_kwargs={"n_joints": arm.n_joints}
    )
    net = [args.width] * 6
    model = PPO(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": {"pi": net, "vf": net}, "activation_fn": torch.nn.ReLU},
        n_steps=args.ppo_n_steps,
        batch_size=args.ppo_batch_size,
        learning_rate=args.ppo_learning_rate,
        seed=args.seed,
        device="cpu",
    )
    names = (
        "n_steps",
        "batch_size",
        "n_epochs",
        "gamma",
        "gae_lambda",
        "learning_rate",
        "ent_coef",
    )
    hyper = {k: getattr(model, k) for k in names}
    out = train_until_pass(
        model, ppo_logits(model), arm, args.seed, args.ppo_max_steps, args.ppo_wall_s
    )
    return {**out, "envs": args.ppo_envs, **hyper}


def run_dqn(args: argparse.Namespace, arm: ArmConfig) -> dict[str, Any]:
    """SB3 DQN on flattened actions (the earlier peer; it has never passed)."""
    from stable_baselines3 import DQN

    env = FlattenReachActions(gym.make(ENV_ID, n_joints=arm.n_joints))
    total_steps = 3_000_000
    model = DQN(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": [args.width] * 6},
        learning_rate=1e-3,
        buffer_size=100_000,
        learning_starts=1_000,
        batch_size=256,
        gamma=0.95,
        tau=0.005,
        target_update_interval=1,
        train_freq=1,
        exploration_fraction=0.2 * 300_000 / total_steps,
        exploration_final_eps=0.02,
        seed=args.seed,
        device="cpu",
    )
    q = dqn_triplets(model, arm.n_joints)
    return train_until_pass_every(model, q, arm, args.seed, total_steps, args.dqn_wall_s)


def train_until_pass_every(
    model: Any, q_function: QFunction, arm: ArmConfig, seed: int, max_steps: int, wall_s: float
) -> dict[str, Any]:
    """For an off-policy learner (updated every step): validate every 20,000 env steps."""
    from stable_baselines3.common.callbacks import BaseCallback

    curve: list[list[float]] = []
    start = time.perf_counter()

    class Every(BaseCallback):
        def _on_step(self) -> bool:
            elapsed = time.perf_counter() - start
            if self.num_timesteps % 20_000 == 0:
                k = successes(q_function, arm, seed, len(curve))
                curve.append([round(elapsed, 3), self.num_timesteps, k])
                if passes(k):
                    return False
            return elapsed < wall_s

    model.learn(total_timesteps=max_steps, callback=Every())
    total_s = time.perf_counter() - start
    passed = bool(curve) and passes(int(curve[-1][2]))
    return {
        "passed": passed,
        "env_steps": int(curve[-1][1]) if passed else int(model.num_timesteps),
        "wall_s": curve[-1][0] if passed else total_s,
        "env_steps_per_s": model.num_timesteps / total_s,
        "best_successes": int(max((k for *_, k in curve), default=0)),
        "validations": len(curve),
        "curve_wall_s_steps_successes": curve,
    }


def ratios(ours: dict[str, Any], peer: dict[str, Any]) -> dict[str, Any]:
    """Peer / ours in wall time, process CPU time and env steps to the pass (lower bounds
    when the peer did not pass). The CPU-time ratio is the one a busy machine disturbs
    least: both learners run in this one process with one torch thread."""
    out = {
        "wall_time_ratio": peer["wall_s"] / ours["wall_s"],
        "env_steps_ratio": peer["env_steps"] / ours["env_steps"],
        "lower_bound": not peer["passed"],
    }
    if "cpu_s" in peer and "cpu_s" in ours:
        out["cpu_time_ratio"] = peer["cpu_s"] / ours["cpu_s"]
    return out


#: The goals of the issue on performance: our DQN to a confirmed pass in at most 1/5 of
#: SB3 PPO's wall time and in fewer env steps; the batched PPO in at most 1/10.
GOALS = {"ppo_vs_ours": 5.0, "ppo_vs_ours_batched_ppo": 10.0}


def goals(result: dict[str, Any]) -> dict[str, Any]:
    """Whether each measured comparison meets its goal (wall time, and for the DQN env
    steps too), from the ratios in ``result``."""
    out: dict[str, Any] = {}
    for key, ratio in GOALS.items():
        if key in result:
            out[f"{key}.wall_time_goal"] = ratio
            out[f"{key}.wall_time_met"] = result[key]["wall_time_ratio"] >= ratio
    if "ppo_vs_ours" in result:
        out["ppo_vs_ours.fewer_env_steps_met"] = result["ppo_vs_ours"]["env_steps_ratio"] > 1.0
    return out


def machine() -> dict[str, Any]:
    """Where it ran: CPU, load, versions, niceness."""
    import stable_baselines3

    return {
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "load_average_1_5_15": list(os.getloadavg()),
        "niceness": os.nice(0),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "gymnasium": gym.__version__,
        "numpy": np.__version__,
        "torch_threads": torch.get_num_threads(),
    }


def main() -> None:
    """Run both learners one after the other; print and write the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--joints", type=int, default=3)
    parser.add_argument("--width", type=int, default=48)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--ppo-envs", type=int, default=16)
    parser.add_argument("--ppo-max-steps", type=int, default=4_000_000)
    parser.add_argument("--ppo-wall-s", type=float, default=2_700.0)
    parser.add_argument("--ppo-n-steps", type=int, default=256, help="steps per env per update")
    parser.add_argument("--ppo-batch-size", type=int, default=256)
    parser.add_argument("--ppo-learning-rate", type=float, default=3e-4)
    parser.add_argument("--ppo-only", action="store_true", help="tuning runs: PPO alone")
    parser.add_argument(
        "--no-ours-ppo", action="store_true", help="leave our batched PPO learner out"
    )
    parser.add_argument("--dqn-wall-s", type=float, default=0.0, help="0: leave SB3 DQN out")
    parser.add_argument(
        "--out", type=Path, default=Path("benchmarks/results/reach_vs_sb3_ppo.json")
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    niceness = os.nice(0)
    command = shlex.join(["python", f"benchmarks/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    if niceness:
        command = f"nice -n {niceness} {command}"
    arm = ArmConfig(n_joints=args.joints)
    before = machine()
    rows: dict[str, Any] = {}
    if not args.ppo_only:
        rows["ours_ensemble_dqn"] = ours = run_ours(arm, args.width, args.seed)
        print(f"ours: passed={ours['passed']} {ours['env_steps']} steps {ours['wall_s']:.1f} s")
        if not args.no_ours_ppo:
            rows["ours_batched_ppo"] = ours_ppo = run_ours(arm, args.width, args.seed, "ppo")
            print(f"ours ppo: passed={ours_ppo['passed']} {ours_ppo['wall_s']:.1f} s")
    rows["sb3_ppo"] = ppo = run_ppo(args, arm)
    print(f"ppo: passed={ppo['passed']} {ppo['env_steps']} steps {ppo['wall_s']:.1f} s")
    result: dict[str, Any] = {}
    if not args.ppo_only:
        result["ppo_vs_ours"] = ratios(ours, ppo)
        if not args.no_ours_ppo:
            result["ppo_vs_ours_batched_ppo"] = ratios(rows["ours_batched_ppo"], ppo)
    if args.dqn_wall_s > 0:
        rows["sb3_dqn"] = run_dqn(args, arm)
        if not args.ppo_only:
            result["dqn_vs_ours"] = ratios(ours, rows["sb3_dqn"])
    else:
        result["sb3_dqn_note"] = (
            "left out: SB3 DQN on flattened actions never passed (best 201/300 in 600 s, "
            "103/300 in 1,500 s under load: results/reach_vs_sb3_600s.json, "
            "reach_vs_sb3_1500s_loaded.json); run with --dqn-wall-s to add it"
        )
    print(f"n = {args.joints}, width {args.width}, one torch thread, one run, seed {args.seed}")
    print(f"{'learner':<20}{'passed':>8}{'k/300':>7}{'env steps':>12}{'wall s':>9}{'steps/s':>9}")
    for name, r in rows.items():
        k = r.get("successes") or r.get("best_successes") or 0
        print(
            f"{name:<20}{int(r['passed']):>8}{k:>7}{r['env_steps']:>12}"
            f"{r['wall_s']:>9.1f}{r['env_steps_per_s']:>9.0f}"
        )
    if "ppo_vs_ours" in result:
        ppo_ratio = result["ppo_vs_ours"]
        bound = ">= " if ppo_ratio["lower_bound"] else ""
        print(
            f"PPO / ours to the pass: wall time {bound}{ppo_ratio['wall_time_ratio']:.2f}x, "
            f"env steps {bound}{ppo_ratio['env_steps_ratio']:.2f}x"
        )
    result["goals"] = goals(result)
    if "ppo_vs_ours_batched_ppo" in result:
        mine = result["ppo_vs_ours_batched_ppo"]
        bound = ">= " if mine["lower_bound"] else ""
        print(f"SB3 PPO / our batched PPO: wall time {bound}{mine['wall_time_ratio']:.2f}x")
    atomic_write_json(
        args.out,
        {
            "command": command,
            "arguments": {k: str(v) for k, v in vars(args).items()},
            "validation": "neuromanip.rl.validation: run_greedy_episodes on "
            "validation_rngs([seed], 1, index), 300 episodes, final reward >= 0.9, "
            "passes() at >= 279",
            "machine_before": before,
            "machine_after": machine(),
            **rows,
            **result,
        },
    )


if __name__ == "__main__":
    main()
