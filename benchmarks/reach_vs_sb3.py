"""Ours vs Stable-Baselines3 DQN on the planar reaching task, side by side on one machine.

Both learners use the paper's network (six hidden ReLU layers of ``--width``), the same
environment and the paper's validation test (300 episodes, final reward ≥ 0.9, pass at
≥ 279 successes). SB3 gets the actions flattened to Discrete(3**n) and sensible settings
(Adam 1e-3, batch 256, γ = 0.95, ε-greedy 1 → 0.02 over 20 % of its step budget, soft
target updates); it is validated every ``--sb3-validate-every`` steps (validation time
counts for both). SB3 runs until it passes or ``--sb3-wall-s`` is spent; if it never
passes, its best accuracy within the wall time is reported and the speed-up is a lower
bound.

    python benchmarks/reach_vs_sb3.py --joints 3 --width 48 --sb3-wall-s 900
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

import neuromanip  # noqa: F401  (registers the env ids)
from neuromanip.envs import FlattenReachActions
from neuromanip.rl.dqn import DQNConfig, validation_rngs
from neuromanip.rl.validation import VALIDATION_EPISODES, passes
from neuromanip.runs import atomic_write_json
from neuromanip.sim.planar_arm import ArmConfig, PlanarArmBatch
from neuromanip.studies.reach.training import ReachTraining


def run_ours(arm: ArmConfig, width: int, seed: int, networks: int) -> dict[str, float]:
    """Train our ensemble DQN to validation; return its speed figures."""
    with tempfile.TemporaryDirectory() as tmp:
        dqn = DQNConfig(width=width, seed=seed, networks=networks)
        results = ReachTraining(arm, dqn, Path(tmp) / "run", checkpoint_every_s=1e9).run()
    eps = [e for e in results["episodes_to_validate"] if e is not None]
    return {
        "wall_s": results["wall_s"],
        "env_steps": results["env_steps"],
        "env_steps_per_s": results["env_steps"] / results["wall_s"],
        "validated": float(all(results["validated"])),
        "episodes_to_validate": float(max(eps)) if eps else float("nan"),
        "best_successes": float(max(results["successes"])),
    }


def sb3_successes(model: object, arm: ArmConfig, index: int) -> int:
    """The validation test for an SB3 model with flattened actions."""
    rng = validation_rngs([0], stream=1, index=index)[0]
    arms = PlanarArmBatch(arm, batch=VALIDATION_EPISODES)
    arms.reset(rng)
    powers = 3 ** np.arange(arm.n_joints)
    reward = np.zeros(VALIDATION_EPISODES)
    for _ in range(arm.max_steps):
        flat, _ = model.predict(arms.observe().astype(np.float32), deterministic=True)  # type: ignore[attr-defined]
        digits = (np.asarray(flat)[:, None] // powers) % 3
        reward = arms.step(digits)
    return int((reward >= arm.success_reward).sum())


def run_sb3(
    arm: ArmConfig, width: int, seed: int, wall_s: float, validate_every: int
) -> dict[str, float]:
    """Train SB3 DQN until it passes validation or ``wall_s`` runs out."""
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    env = FlattenReachActions(gym.make("neuromanip/ReachPlanar-v0", n_joints=arm.n_joints))
    total_steps = 3_000_000
    model = DQN(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": [width] * 6},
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
        seed=seed,
        device="cpu",
    )
    state: dict[str, Any] = {
        "best": 0,
        "passed_at": None,
        "validations": 0,
        "start": time.perf_counter(),
        "curve": [],
    }

    class Stop(BaseCallback):
        def _on_step(self) -> bool:
            elapsed = time.perf_counter() - state["start"]
            if self.num_timesteps % validate_every == 0:
                k = sb3_successes(self.model, arm, state["validations"])
                state["validations"] += 1
                state["best"] = max(state["best"], k)
                state["curve"].append([elapsed, self.num_timesteps, k])
                if passes(k):
                    state["passed_at"] = elapsed
                    return False
            return elapsed < wall_s

    model.learn(total_timesteps=total_steps, callback=Stop())
    wall = time.perf_counter() - state["start"]
    return {
        "wall_s": wall,
        "env_steps": float(model.num_timesteps),
        "env_steps_per_s": model.num_timesteps / wall,
        "validated": float(state["passed_at"] is not None),
        "episodes": model.num_timesteps / arm.max_steps,
        "best_successes": float(state["best"]),
        "curve_wall_s_steps_successes": state["curve"],
    }


def successes_by(curve: list[list[float]], wall_s: float) -> int:
    """Best SB3 validation result reached within ``wall_s`` (0 when none yet)."""
    return int(max([k for t, _, k in curve if t <= wall_s], default=0))


def main() -> None:
    """Run both and print the comparison table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--joints", type=int, default=3)
    parser.add_argument("--width", type=int, default=48)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sb3-wall-s", type=float, default=900.0)
    parser.add_argument("--sb3-validate-every", type=int, default=20_000)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/reach_vs_sb3.json"))
    parser.add_argument(
        "--ours-from", type=Path, default=None, help="reuse our figures from an earlier JSON"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    arm = ArmConfig(n_joints=args.joints)
    if args.ours_from is not None:
        ours = json.loads(args.ours_from.read_text())["ours"]
    else:
        ours = run_ours(arm, args.width, args.seed, networks=1)
    sb3 = run_sb3(arm, args.width, args.seed, args.sb3_wall_s, args.sb3_validate_every)
    speedup = sb3["wall_s"] / ours["wall_s"]
    if sb3["validated"]:
        note = "SB3 passed"
    else:
        note = f"SB3 did not pass in {sb3['wall_s']:.0f} s: speed-up is a lower bound"
    print(f"n = {args.joints}, width {args.width}, torch threads 1")
    print(f"{'learner':<10}{'env steps/s':>14}{'wall s':>10}{'passed':>8}{'best k/300':>12}")
    for name, r in (("ours", ours), ("sb3", sb3)):
        print(
            f"{name:<10}{r['env_steps_per_s']:>14.0f}{r['wall_s']:>10.1f}"
            f"{int(r['validated']):>8}{int(r['best_successes']):>12}"
        )
    print(f"wall-time speed-up to validation: >= {speedup:.1f}x ({note})")
    at_ours = successes_by(sb3["curve_wall_s_steps_successes"], ours["wall_s"])
    print(f"SB3 at our wall time to pass ({ours['wall_s']:.0f} s): {at_ours}/300")
    atomic_write_json(
        args.out,
        {
            "ours": ours,
            "sb3": sb3,
            "speedup": speedup,
            "sb3_successes_at_our_wall_s": at_ours,
            "note": note,
            **{k: str(v) for k, v in vars(args).items()},
        },
    )


if __name__ == "__main__":
    main()
