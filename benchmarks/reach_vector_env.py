"""Step throughput of the native vector env of ``neuromanip/ReachPlanar-v0`` against
Gymnasium's ``SyncVectorEnv`` of single envs, side by side (issue 18: at least 50x at 256
envs).

Both are built by ``gymnasium.make_vec`` (``vectorization_mode="vector_entry_point"`` and
``"sync"``), reset with the same seed and stepped with the same random actions, including
the autoresets at every 60-step episode end. Rounds are interleaved (each env once per
round) so that the machine's load falls on both alike; a round runs ``--episodes``
episodes (61 steps each: 60 and the autoreset step). Reported: env steps per second
(vector steps x num_envs) on the wall and the CPU clock, medians over ``--rounds``, and
their ratio. Before timing, the two are checked to return identical observations and
rewards, flags and infos over the first episode and its autoreset.

    nice -n 10 python benchmarks/reach_vector_env.py --num-envs 256 --rounds 5
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import data_equivalence

import neuromanip.envs  # noqa: F401  (registers the ids)
from neuromanip.runs import atomic_write_json

ENV_ID = "neuromanip/ReachPlanar-v0"
GOAL_RATIO = 50.0
EPISODE_STEPS = 61  # 60 steps and the next-step autoreset


def one_round(env: Any, actions: np.ndarray) -> tuple[float, float]:
    """(env steps per wall second, per CPU second) of stepping ``env`` through ``actions``."""
    wall, cpu = time.perf_counter(), time.process_time()
    for act in actions:
        env.step(act)
    steps = actions.shape[0] * actions.shape[1]
    return steps / (time.perf_counter() - wall), steps / (time.process_time() - cpu)


def identical(native: Any, sync: Any, actions: np.ndarray, seed: int) -> bool:
    """Whether both envs return the same reset and step results (observations, rewards,
    flags, infos) over ``actions``, exactly."""
    same = data_equivalence(native.reset(seed=seed), sync.reset(seed=seed), exact=True)
    for act in actions:
        same &= data_equivalence(native.step(act), sync.step(act), exact=True)
    return same


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--joints", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=1, help="episodes per round (sync)")
    parser.add_argument("--native-episodes", type=int, default=20, help="episodes per round")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).parent / "results" / "reach_vector_env.json"
    )
    args = parser.parse_args()
    kwargs = {"num_envs": args.num_envs, "n_joints": args.joints}
    native = gym.make_vec(ENV_ID, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(ENV_ID, vectorization_mode="sync", **kwargs)
    rng = np.random.default_rng(args.seed)
    shape = (args.num_envs, args.joints)
    check = rng.integers(0, 3, size=(EPISODE_STEPS + 5, *shape))
    same = identical(native, sync, check, args.seed)
    load_before = os.getloadavg()
    runs = {
        "native": (native, args.native_episodes * EPISODE_STEPS),
        "sync": (sync, args.episodes * EPISODE_STEPS),
    }
    samples: dict[str, list[tuple[float, float]]] = {k: [] for k in runs}
    for env, _ in runs.values():
        env.reset(seed=args.seed)
        one_round(env, rng.integers(0, 3, size=(5, *shape)))  # warm-up
    for _ in range(args.rounds):
        for key, (env, steps) in runs.items():
            samples[key].append(one_round(env, rng.integers(0, 3, size=(steps, *shape))))
    rates: dict[str, float] = {}
    for key, values in samples.items():
        rates[f"{key}_steps_per_s"] = float(np.median([w for w, _ in values]))
        rates[f"{key}_steps_per_cpu_s"] = float(np.median([c for _, c in values]))
    ratio = rates["native_steps_per_s"] / rates["sync_steps_per_s"]
    ratio_cpu = rates["native_steps_per_cpu_s"] / rates["sync_steps_per_cpu_s"]
    result = {
        **rates,
        "ratio": ratio,
        "ratio_cpu": ratio_cpu,
        "goal_ratio": GOAL_RATIO,
        "meets_goal": bool(min(ratio, ratio_cpu) >= GOAL_RATIO),
        "identical_first_episode": bool(same),
        "num_envs": args.num_envs,
        "n_joints": args.joints,
        "rounds": args.rounds,
        "steps_per_round": {k: steps for k, (_, steps) in runs.items()},
        "gymnasium": gym.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": f"{platform.machine()} {platform.processor()} {os.cpu_count()} CPUs",
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
        "command": " ".join(["nice -n 10 python benchmarks/reach_vector_env.py", *sys.argv[1:]]),
    }
    atomic_write_json(args.out, result)
    print(
        f"native {rates['native_steps_per_s']:,.0f} env steps/s, SyncVectorEnv "
        f"{rates['sync_steps_per_s']:,.0f} env steps/s at {args.num_envs} envs: {ratio:.0f}x "
        f"(CPU clock {ratio_cpu:.0f}x; goal {GOAL_RATIO:.0f}x); identical: {same}; "
        f"results: {args.out}"
    )


if __name__ == "__main__":
    main()
