"""Ensemble scaling: M networks trained together vs one network, to the validation test.

Trains one network (seed s) and then M networks (seeds s … s+M−1, member 0 identical to
the single run, see tests/test_dqn.py) on the same task, and prints the wall time until
every network has passed, the wall time per training round, and the ratio. Goal (issue
2): 20 networks in ≤ 4× the wall time of one, on 2 CPU cores.

    python benchmarks/reach_ensemble.py --networks 20 --threads 2
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import torch

from neuromanip.rl.dqn import DQNConfig
from neuromanip.runs import atomic_write_json
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.reach.training import ReachTraining


def train(arm: ArmConfig, networks: int, seed: int, threads: int) -> dict[str, float]:
    """Train ``networks`` networks to validation; wall time, rounds and pass count."""
    dqn = DQNConfig(networks=networks, seed=seed, torch_threads=threads)
    with tempfile.TemporaryDirectory() as tmp:
        training = ReachTraining(
            arm, dqn, Path(tmp) / "run", checkpoint_every_s=1e9, transfer_episodes=0
        )
        results = training.run()
        rounds = training.agent.rounds
    return {
        "networks": networks,
        "wall_s": results["wall_s"],
        "rounds": rounds,
        "s_per_round": results["wall_s"] / rounds,
        "validated": sum(results["validated"]),
        "max_episodes_to_validate": max(e or 0 for e in results["episodes_to_validate"]),
    }


def main() -> None:
    """Run the single network and the ensemble, print both and the ratio."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--joints", type=int, default=3)
    parser.add_argument("--networks", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1, help="torch threads for both runs")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/reach_ensemble.json"))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    arm = ArmConfig(n_joints=args.joints)
    one = train(arm, 1, args.seed, args.threads)
    many = train(arm, args.networks, args.seed, args.threads)
    ratio = many["wall_s"] / one["wall_s"]
    print(f"{'networks':>9}{'validated':>10}{'rounds':>8}{'s/round':>9}{'wall s':>9}")
    for r in (one, many):
        print(
            f"{r['networks']:>9}{r['validated']:>10}{r['rounds']:>8}"
            f"{r['s_per_round']:>9.3f}{r['wall_s']:>9.1f}"
        )
    print(f"wall-time ratio {args.networks} networks / 1 network: {ratio:.2f} (goal <= 4)")
    atomic_write_json(args.out, {"one": one, "many": many, "ratio": ratio, **vars(args)})


if __name__ == "__main__":
    main()
