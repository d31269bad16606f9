"""Why retraining after pruning fails, and which retraining brings every network back:
one reduction step at τ = 0.2 of the same trained networks under several retraining
designs, each to a confirmed pass (the rule of ``studies.reach.training``) within the
10,000-episode budget.

The networks are trained once (3-joint arm, six layers of 48, ``--networks`` of them,
seed 0, to a confirmed pass) in ``WORK/base/train`` (or taken from ``--trained``); every
design prunes the same networks (``trained=``), so the clustering is identical and only
what follows it differs.
Designs (``PruneConfig`` retraining knobs):

* ``as_before``: Eq. 4 weights alone, then Adam 1e-3 with fresh moments, one round (32
  episodes) in the replay before the first update, exploring at the end temperature
  0.02 (the retraining defaults);
* ``refit``: the same retraining after the least-squares refit of the reduced network
  (``analysis.refit``, the default now);
* ``small_step``: Adam 1e-4;
* ``warm_replay``: ten rounds (320 episodes of the reduced policy) in the replay first;
* ``small_step_warm_replay``: both;
* ``explore``: temperature 0.1;
* ``refit_small_step_warm_replay``: the refit, then Adam 1e-4 after ten rounds in the
  replay;
* ``refit_training_budget``: the refit, retrained until it passes within a fresh
  training's budget (200,000 episodes) instead of 10,000.

Per design and network: successes on the network's fixed goals before and after the
reduction, whether the retraining reached a confirmed pass, its episodes (to the first
pass and to the confirmed one) and wall seconds.

    nice -n 10 python benchmarks/prune_retraining.py --networks 3
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import torch

from neuromanip.rl.dqn import DQNConfig
from neuromanip.runs import atomic_write_json
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.prune.config import RETRAIN_BUDGET_EPISODES, PruneConfig
from neuromanip.studies.prune.study import run

DESIGNS: dict[str, dict[str, Any]] = {
    "as_before": {"refit": False},
    "refit": {"refit": True},
    "small_step": {"refit": False, "retrain_learning_rate": 1e-4},
    "warm_replay": {"refit": False, "retrain_warmup_rounds": 10},
    "small_step_warm_replay": {
        "refit": False,
        "retrain_learning_rate": 1e-4,
        "retrain_warmup_rounds": 10,
    },
    "explore": {"refit": False, "retrain_temperature": 0.1},
    "refit_small_step_warm_replay": {
        "refit": True,
        "retrain_learning_rate": 1e-4,
        "retrain_warmup_rounds": 10,
    },
    "refit_training_budget": {"refit": True, "retrain_budget_episodes": RETRAIN_BUDGET_EPISODES},
}


def design_row(results: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """The per-network records of the one reduction step, and their summary."""
    nets = results["steps"][0]["networks"]
    keys = (
        "network",
        "neurons_per_layer",
        "successes_before_reduction",
        "successes_after_reduction",
        "passed_without_retraining",
        "validated",
        "first_pass",
        "episodes_to_first_pass",
        "episodes_to_revalidate",
        "episodes_retrained",
        "confirmation_successes",
        "successes_after_retraining",
        "retrain_s",
    )
    passed = [n for n in nets if n["validated"]]
    return {
        "networks": [{k: n.get(k) for k in keys} for n in nets],
        "passed_again": f"{len(passed)}/{len(nets)}",
        "all_passed_again": len(passed) == len(nets),
        "mean_episodes_to_revalidate": (
            sum(n["episodes_to_revalidate"] for n in passed) / len(passed) if passed else None
        ),
        "retrain_s_total": round(sum(float(n["retrain_s"]) for n in nets), 1),
        "wall_s_this_run": wall_s,  # small when a rerun reuses finished jobs
    }


def main() -> None:
    """Train once, then prune and retrain under every design; write the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--networks", type=int, default=3)
    parser.add_argument("--width", type=int, default=48)
    parser.add_argument("--tau", type=float, default=0.2)
    parser.add_argument("--designs", nargs="+", default=list(DESIGNS), choices=list(DESIGNS))
    parser.add_argument("--work", type=Path, default=Path("/tmp/neuromanip-prune-retraining"))
    parser.add_argument("--trained", type=Path, default=None, help="a finished training")
    parser.add_argument(
        "--out", type=Path, default=Path("benchmarks/results/prune_retraining.json")
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    arm = ArmConfig(n_joints=3)
    dqn = DQNConfig(width=args.width, networks=args.networks, seed=0)
    base = PruneConfig(
        tau=args.tau,
        steps=1,
        max_layer_removals=0,
        analysis_episodes=20,
        retrain_budget_episodes=10_000,  # the budget these designs were measured under
    )
    command = shlex.join(["python", f"benchmarks/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    if os.nice(0):
        command = f"nice -n {os.nice(0)} {command}"
    rows: dict[str, Any] = {}
    given = args.trained is not None
    trained = args.trained if given else args.work / "base" / "train"
    for name in args.designs:
        prune = dataclasses.replace(base, **DESIGNS[name])
        out = args.work / ("base" if name == "as_before" and not given else name)
        start = time.perf_counter()
        results = run(
            prune,
            out,
            resume=out.exists(),
            arm=arm,
            dqn=dqn,
            trained=None if name == "as_before" and not given else trained,
            figures=False,
        )
        rows[name] = {
            "knobs": DESIGNS[name],
            "retrain_budget_episodes": prune.retrain_budget_episodes,
            **design_row(results, time.perf_counter() - start),
        }
        print(f"{name:<24} passed again {rows[name]['passed_again']}", flush=True)
        atomic_write_json(
            args.out,
            {
                "command": command,
                "trained_networks": args.networks,
                "width": args.width,
                "tau": args.tau,
                "base_retrain_budget_episodes": base.retrain_budget_episodes,
                "rule": "confirmed pass (paper's test and 300 fresh goals, both >= 279)",
                "designs": rows,
            },
        )


if __name__ == "__main__":
    main()
