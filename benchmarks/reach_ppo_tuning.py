"""Tuning runs of the batched PPO learner (``--learner ppo``): env steps and wall time to
a confirmed pass for a few settings of its open knobs, on a tuning seed (1) kept apart
from the measured runs (seed 0 in ``reach_vs_sb3.py``).

Env steps to the pass do not depend on the machine's load; wall time does (the load
averages are recorded), so the settings are compared by steps first.

    nice -n 10 python benchmarks/reach_ppo_tuning.py
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import torch

from neuromanip.rl.ppo_config import PPOConfig
from neuromanip.runs import atomic_write_json
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.reach.training import ReachTraining

#: The settings tried: the defaults, then one knob changed at a time.
SETTINGS: dict[str, dict[str, Any]] = {
    "default": {},
    "lr_3e-4": {"learning_rate": 3e-4},
    "epochs_2": {"epochs": 2},
    "epochs_8": {"epochs": 8},
    "envs_128_mb_2048": {"envs_per_network": 128, "minibatch": 2048},
    "envs_512_mb_8192": {"envs_per_network": 512, "minibatch": 8192},
    "gamma_0.99": {"gamma": 0.99},
}


def run(setting: dict[str, Any], seed: int, max_steps: int) -> dict[str, Any]:
    """One network trained to a confirmed pass (or ``max_steps`` env steps)."""
    budget = max(1, max_steps // ArmConfig(n_joints=3).max_steps)
    config = PPOConfig(seed=seed, budget_episodes=budget, **setting)
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        training = ReachTraining(
            ArmConfig(n_joints=3), config, Path(tmp) / "run", transfer_episodes=0,
            checkpoint_every_s=1e9,
        )  # fmt: skip
        results = training.run()
    return {
        "passed": bool(results["passed"][0]),
        "env_steps": int(results["env_steps"]),
        "wall_s": float(results["wall_s"]),
        "best_successes": int(results["successes"][0]),
        "confirmation_successes": results["confirmation_successes"][0],
        "gradient_steps": int(results["gradient_steps"]),
        "load_average_1min_at_start": load,
        **{k: str(v) for k, v in setting.items()},
    }


def main() -> None:
    """Run every setting (or those named) one after the other and write the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--max-steps", type=int, default=4_000_000)
    parser.add_argument("--only", nargs="*", default=list(SETTINGS), choices=list(SETTINGS))
    parser.add_argument(
        "--out", type=Path, default=Path("benchmarks/results/reach_ppo_tuning.json")
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    niceness = os.nice(0)
    command = shlex.join(["python", f"benchmarks/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    if niceness:
        command = f"nice -n {niceness} {command}"
    # Settings already measured in --out (same seed and step cap) are kept: rerunning
    # resumes the table instead of redoing it.
    rows: dict[str, Any] = {}
    if args.out.exists():
        saved = json.loads(args.out.read_text())
        if (saved.get("seed"), saved.get("max_env_steps")) == (args.seed, args.max_steps):
            rows = dict(saved.get("settings", {}))
    start = time.perf_counter()
    for name in [n for n in args.only if n not in rows]:
        rows[name] = row = run(SETTINGS[name], args.seed, args.max_steps)
        print(
            f"{name:<20} passed={row['passed']} {row['env_steps']:>9} steps {row['wall_s']:7.1f} s"
        )
        atomic_write_json(
            args.out,
            {
                "command": command,
                "seed": args.seed,
                "max_env_steps": args.max_steps,
                "defaults": {k: str(v) for k, v in vars(PPOConfig()).items()},
                "settings": rows,
                "total_wall_s": time.perf_counter() - start,
                "cpu_count": os.cpu_count(),
            },
        )


if __name__ == "__main__":
    main()
