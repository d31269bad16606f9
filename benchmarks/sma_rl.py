"""SMAHand-v0 as an RL benchmark: Stable-Baselines3 PPO and SAC against the seed's PWM
controller (``control.pwm``), side by side on the same task.

The task: Fig. 11's staircase (8 s rest, then 10, 20, …, 90 deg for 4 s each, every
driven joint alike; 2,200 steps of 20 ms) while the ambient drifts 15 -> 35 C over the
episode (the SMA study's drift), 8 wires, the env's default reward (−mean abs tracking
error, rad, per step). The RL agents also observe their last duties (``observe_duty``).

* PWM: the seed's controller (``PWMController``, networks from the physical prior,
  learning on, as the seed retunes continuously) driven through the env
  (``envs.sma_hand_pwm.PWMPolicy``): ``--pwm-warmup`` episodes, then the evaluation
  episode (still learning).
* PPO, SAC: SB3's MlpPolicy with SB3's defaults except where stated in ``agents()``,
  one torch thread, seed 0; trained on the same env until ``--ppo-s`` / ``--sac-s`` wall
  seconds (or ``--max-steps``) have passed, then one deterministic evaluation episode.
* zero duty: the wires never switched on (the scale of the errors).

Per learner: tracking error (deg): the mean over every step of the episode of the mean
abs error over joints, and at the end of each staircase step (the Fig. 11 reading: RMS,
max, the fraction within +-1 deg); energy: the electrical energy the wires drew (J, from
the hand model) and the drive Σ duty·Δt (duty s); wall time (training, evaluation). The
budgets bound the whole run to <= 15 minutes; a short budget's result is reported as
what it is.

    nice -n 10 python benchmarks/sma_rl.py                     # ~12 minutes
"""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import neuromanip  # noqa: F401  (registers the ids)
from neuromanip.envs.sma_hand import SMAHandEnv
from neuromanip.envs.sma_hand_pwm import PWMPolicy
from neuromanip.runs import atomic_write_json

ENV_ID = "neuromanip/SMAHand-v0"
TASK: dict[str, Any] = {"ambient_c": 15.0, "ambient_end_c": 35.0}  # Fig. 11 staircase
RL_TASK: dict[str, Any] = {**TASK, "observe_duty": True}
BAND_DEG = 1.0
Policy = Callable[[np.ndarray], np.ndarray]


class WallClock(BaseCallback):
    """Stop SB3's training once ``seconds`` of wall time have passed."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds
        self.start = time.perf_counter()

    def _on_training_start(self) -> None:
        self.start = time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self.start < self.seconds


def evaluate(env: SMAHandEnv, policy: Policy, seed: int = 0) -> dict[str, float]:
    """One episode of ``policy`` (observation -> duties) on ``env``: the metrics of the
    module notes."""
    obs, _ = env.reset(seed=seed)
    ep = env.episode
    step_end: list[np.ndarray] = []
    truncated = False
    k = 0
    wall0 = time.perf_counter()
    while not truncated:
        obs, _, _, truncated, info = env.step(policy(obs))
        k += 1
        ends_segment = k == ep.ticks or ep.segment_of_step[k] != ep.segment_of_step[k - 1]
        reference = ep.reference_rad[k - 1]
        if ends_segment and float(reference.max()) > 0.0:  # a staircase step, not the rest
            step_end.append(np.degrees(env.hand.angle_rad[0, :8] - reference))
    err = np.array(step_end)
    return {
        "mean_abs_error_deg": float(info["mean_abs_error_deg"]),
        "step_end_rms_error_deg": float(np.sqrt(np.mean(err**2))),
        "step_end_max_abs_error_deg": float(np.abs(err).max()),
        "step_end_within_1deg_fraction": float(np.mean(np.abs(err) <= BAND_DEG)),
        "step_end_error_deg_per_step": [float(np.abs(e).mean()) for e in err],
        "energy_j": float(info["energy_j"]),
        "duty_s": float(info["duty_s"]),
        "eval_wall_s": time.perf_counter() - wall0,
    }


def pwm(warmup: int) -> dict[str, Any]:
    """The seed's PWM controller: ``warmup`` episodes (learning), then the evaluation."""
    env = SMAHandEnv(**TASK)
    policy = PWMPolicy(env)
    wall0 = time.perf_counter()
    warm = []
    for i in range(warmup):
        policy.reset()
        warm.append(evaluate(env, policy, seed=i + 1)["mean_abs_error_deg"])
    train_s = time.perf_counter() - wall0
    policy.reset()
    out = evaluate(env, policy, seed=0)
    return {
        **out,
        "train_wall_s": train_s,
        "env_steps": (warmup + 1) * env.episode.ticks,
        "warmup_episodes": warmup,
        "warmup_mean_abs_error_deg": warm,
    }


def agents(seed: int) -> dict[str, Callable[[], Any]]:
    """The SB3 learners (built on first use)."""

    def ppo() -> Any:
        venv = make_vec_env(ENV_ID, n_envs=4, seed=seed, env_kwargs=RL_TASK)
        # 4 envs x 512 steps per update, batch 256, 10 epochs (fewer gradient steps per
        # sample than SB3's default batch 64: more env steps in the budget)
        return PPO("MlpPolicy", venv, n_steps=512, batch_size=256, seed=seed, verbose=0)

    def sac() -> Any:
        env = gym.make(ENV_ID, **RL_TASK)
        return SAC(
            "MlpPolicy", env, learning_starts=2200, buffer_size=200_000, seed=seed, verbose=0
        )

    return {"PPO": ppo, "SAC": sac}


def train_rl(name: str, build: Callable[[], Any], seconds: float, max_steps: int) -> dict[str, Any]:
    """Train one SB3 learner for ``seconds`` (wall) or ``max_steps``; evaluate it."""
    wall0 = time.perf_counter()
    model = build()
    model.learn(total_timesteps=max_steps, callback=WallClock(seconds), progress_bar=False)
    train_s = time.perf_counter() - wall0
    env = SMAHandEnv(**RL_TASK)

    def act(obs: np.ndarray) -> np.ndarray:
        action, _ = model.predict(obs, deterministic=True)
        return np.asarray(action, dtype=np.float32)

    out = evaluate(env, act, seed=0)
    steps = int(model.num_timesteps)
    print(f"{name}: {steps} env steps in {train_s:.0f} s", flush=True)
    return {
        **out,
        "train_wall_s": train_s,
        "env_steps": steps,
        "episodes_seen": steps / env.episode.ticks,
        "budget_s": seconds,
    }


def zero_duty() -> dict[str, Any]:
    """The wires never switched on."""
    env = SMAHandEnv(**TASK)
    out = evaluate(env, lambda _obs: np.zeros(8, np.float32))
    return {**out, "train_wall_s": 0.0, "env_steps": 0}


def main() -> None:
    """Run the learners one after another, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ppo-s", type=float, default=300.0, help="PPO training wall budget")
    parser.add_argument("--sac-s", type=float, default=300.0, help="SAC training wall budget")
    parser.add_argument("--max-steps", type=int, default=2_000_000, help="cap per learner")
    parser.add_argument("--pwm-warmup", type=int, default=3, help="PWM episodes before eval")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/sma_rl.json"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    wall0 = time.perf_counter()
    load_before = os.getloadavg()
    rows: dict[str, dict[str, Any]] = {"zero duty": zero_duty(), "PWM (seed)": pwm(args.pwm_warmup)}
    print(f"PWM: {rows['PWM (seed)']['mean_abs_error_deg']:.2f} deg", flush=True)
    budgets = {"PPO": args.ppo_s, "SAC": args.sac_s}
    for name, build in agents(args.seed).items():
        rows[name] = train_rl(name, build, budgets[name], args.max_steps)
    total = time.perf_counter() - wall0
    print(
        f"{'learner':<12}{'env steps':>10}{'train s':>9}{'mean err':>10}{'step-end rms':>14}"
        f"{'max':>7}{'±1°':>6}{'energy J':>10}{'duty s':>8}"
    )
    for name, r in rows.items():
        print(
            f"{name:<12}{r['env_steps']:>10}{r['train_wall_s']:>9.0f}"
            f"{r['mean_abs_error_deg']:>10.2f}{r['step_end_rms_error_deg']:>14.2f}"
            f"{r['step_end_max_abs_error_deg']:>7.1f}{r['step_end_within_1deg_fraction']:>6.2f}"
            f"{r['energy_j']:>10.1f}{r['duty_s']:>8.1f}"
        )
    print(f"total wall {total:.0f} s")
    command = shlex.join(["python", "benchmarks/sma_rl.py", *sys.argv[1:]])
    atomic_write_json(
        args.out,
        {
            "command": f"nice -n 10 {command}",
            "task": {
                "env": ENV_ID,
                "options": TASK,
                "rl_options": RL_TASK,
                "protocol": "Fig. 11 staircase: 8 s rest, 10..90 deg x 4 s, 2200 steps of 20 ms",
                "reward": "-mean abs tracking error (rad) per step",
            },
            "budgets": {
                "ppo_wall_s": args.ppo_s,
                "sac_wall_s": args.sac_s,
                "max_steps": args.max_steps,
                "pwm_warmup_episodes": args.pwm_warmup,
            },
            "hyperparameters": {
                "PPO": "MlpPolicy, 4 envs, n_steps 512, batch 256, other SB3 defaults",
                "SAC": "MlpPolicy, learning_starts 2200, buffer 200000, other SB3 defaults",
            },
            "rows": rows,
            "total_wall_s": total,
            "torch_threads": torch.get_num_threads(),
            "load_average_before": list(load_before),
            "load_average_after": list(os.getloadavg()),
            "machine": platform.processor() or platform.machine(),
            "units": {
                "errors": "deg",
                "energy_j": "J (electrical, the wires)",
                "duty_s": "duty x s summed over wires",
            },
        },
    )
    print(f"written: {args.out}")


if __name__ == "__main__":
    main()
