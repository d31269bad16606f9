"""Ensemble scaling: M networks trained together against one network (issue 19, goal 1:
20 networks to a confirmed pass in ≤ 3× the wall time of one).

Two measurements, side by side in one run:

* ``--per-round``: the wall time of one training round (one 60-step episode on every
  arm, one update per step, the replay already filled) for M = 1, 2, 5, 10, 20 networks
  at 1 and 2 torch threads, with the arithmetic of an update (multiply-adds of the
  forward and backward passes) and the rate it reaches, so the cost per network that no
  batching can remove is visible;
* ``--train``: one network (seed s) and then M networks (seeds s … s+M−1; network 0 is
  the single run bit for bit, ``tests/test_dqn.py``) trained to a confirmed pass, the
  networks that pass leaving the batch (``DQNConfig.retire_passed``): wall times,
  rounds, the rounds each network needed, and the ratio.

    python benchmarks/reach_ensemble.py --per-round
    python benchmarks/reach_ensemble.py --train --networks 20 --threads 2
"""

from __future__ import annotations

import argparse
import itertools
import os
import shlex
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import torch

from neuromanip.rl.dqn import DQNConfig, EnsembleDQN
from neuromanip.runs import atomic_write_json
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.reach.training import ReachTraining


def update_flops(arm: ArmConfig, dqn: DQNConfig) -> float:
    """Floating-point operations of one update of one network: the online forward and
    backward on the batch (3 matrix products per layer), the online and target forwards
    on the next states (2 more), 2 operations per multiply-add."""
    sizes = [arm.obs_dim, *dqn.widths, 3 * arm.n_joints]
    macs = sum(a * b for a, b in itertools.pairwise(sizes)) * dqn.batch_size
    return 2.0 * macs * 5


def per_round(arm: ArmConfig, counts: list[int], threads: list[int], rounds: int) -> list[dict]:
    """Seconds per learning round and per update for each (threads, M)."""
    rows = []
    for t in threads:
        torch.set_num_threads(t)
        for m in counts:
            dqn = DQNConfig(networks=m, seed=0, torch_threads=t)
            agent = EnsembleDQN(arm, dqn)
            agent.run_round()  # fills the replay: the next rounds learn at every step
            start = time.perf_counter()
            for _ in range(rounds):
                agent.run_round()
            s_round = (time.perf_counter() - start) / rounds
            start = time.perf_counter()
            for _ in range(arm.max_steps):
                agent.update()
            s_update = (time.perf_counter() - start) / arm.max_steps
            flops = update_flops(arm, dqn) * m
            rows.append(
                {
                    "threads": t,
                    "networks": m,
                    "s_per_round": round(s_round, 4),
                    "s_per_update": round(s_update, 5),
                    "update_share_of_round": round(s_update * arm.max_steps / s_round, 3),
                    "update_gflop": round(flops / 1e9, 4),
                    "update_gflops_per_s": round(flops / s_update / 1e9, 2),
                }
            )
            print(rows[-1], flush=True)
    for row in rows:  # cost against one network at the same thread count
        one = next(r for r in rows if r["threads"] == row["threads"] and r["networks"] == 1)
        row["round_cost_vs_one"] = round(row["s_per_round"] / one["s_per_round"], 2)
    return rows


def train(arm: ArmConfig, networks: int, seed: int, threads: int) -> dict[str, Any]:
    """Train ``networks`` networks to a confirmed pass; wall time, rounds, passes."""
    dqn = DQNConfig(networks=networks, seed=seed, torch_threads=threads)
    with tempfile.TemporaryDirectory() as tmp:
        training = ReachTraining(
            arm, dqn, Path(tmp) / "run", checkpoint_every_s=1e9, transfer_episodes=0
        )
        results = training.run()
        rounds = training.agent.rounds
    episodes = [e for e in results["episodes_to_confirm"] if e is not None]
    return {
        "networks": networks,
        "wall_s": round(results["wall_s"], 1),
        "rounds": rounds,
        "s_per_round": round(results["wall_s"] / rounds, 4),
        "confirmed": sum(results["confirmed"]),
        "episodes_to_confirm": results["episodes_to_confirm"],
        "max_episodes_to_confirm": max(episodes) if episodes else None,
        "env_steps": results["env_steps"],
    }


def main() -> None:
    """Measure what was asked; write the results with the command and the load."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--per-round", action="store_true")
    parser.add_argument("--train", action="store_true")
    parser.add_argument("--joints", type=int, default=3)
    parser.add_argument("--networks", type=int, default=20)
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 2, 5, 10, 20])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1, help="torch threads of --train")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/reach_ensemble.json"))
    args = parser.parse_args()
    command = shlex.join(["python", f"benchmarks/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    if os.nice(0):
        command = f"nice -n {os.nice(0)} {command}"
    arm = ArmConfig(n_joints=args.joints)
    out: dict[str, Any] = {"command": command, "cpu_count": os.cpu_count()}
    out["load_average_1min_at_start"] = round(os.getloadavg()[0], 2)
    if args.per_round:
        out["per_round"] = per_round(arm, args.counts, [1, 2], args.rounds)
    if args.train:
        torch.set_num_threads(args.threads)
        one = train(arm, 1, args.seed, args.threads)
        many = train(arm, args.networks, args.seed, args.threads)
        out["train"] = {"one": one, "many": many}
        out["wall_ratio"] = round(many["wall_s"] / one["wall_s"], 2)
        out["goal_ratio_at_most"] = 3.0
        out["goal_met"] = out["wall_ratio"] <= 3.0
        print(f"wall-time ratio {args.networks} / 1: {out['wall_ratio']} (goal <= 3)")
    out["load_average_1min_at_end"] = round(os.getloadavg()[0], 2)
    atomic_write_json(args.out, out)


if __name__ == "__main__":
    main()
