"""The paper's pruning protocol on wide networks under each reading of d_τ: three
reduction steps at τ = 0.2, each retrained to a confirmed pass, of the same trained
networks (``--trained DIR``, e.g. the 256- or 512-wide trainings of
``benchmarks/prune_readings.py``), once per reading of "the maximum cluster distance"
(``analysis.clustering.READINGS``).

Per reading and step: the neurons per layer (mean and spread over the networks), how
many networks pass again (the confirmed rule) and the retraining episodes; beside them
the paper's pruned shape of the 256/512-wide networks after three steps,
[51.6 21 15.9 12.6 10.2 16.7] (inner layers cut most, the last layer larger than the
one before). Each reading is one resumable ``neuromanip reach prune`` study in
``WORK/<reading>/`` (the same as ``neuromanip reach prune --trained DIR --steps 3
--max-layer-removals 0 --max-distance R``).

    nice -n 5 python benchmarks/prune_wide.py --trained /tmp/neuromanip-prune-readings/w256_m3/train
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from neuromanip.analysis.clustering import READINGS
from neuromanip.rl.config_json import config_from_json
from neuromanip.rl.dqn import DQNConfig
from neuromanip.runs import atomic_write_json
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.prune.config import PruneConfig
from neuromanip.studies.prune.study import run
from prune_readings import PAPER_SHAPE, shape_marks  # benchmarks/ is the script's path


def step_row(step: dict[str, Any]) -> dict[str, Any]:
    """One reduction step over the networks: sizes with spread, passes, episodes."""
    nets = step["networks"]
    sizes = np.array([n["neurons_per_layer"] for n in nets], dtype=float)
    passed = [n for n in nets if n["validated"]]
    return {
        "mean_neurons_per_layer": [round(float(v), 1) for v in sizes.mean(axis=0)],
        "sd_neurons_per_layer": [round(float(v), 1) for v in sizes.std(axis=0)],
        "mean_total_neurons": round(float(sizes.sum(axis=1).mean()), 1),
        "passed_again": f"{len(passed)}/{len(nets)}",
        "successes_after_reduction": [n["successes_after_reduction"] for n in nets],
        "successes_after_retraining": [n["successes_after_retraining"] for n in nets],
        "episodes_to_revalidate": [n["episodes_to_revalidate"] for n in nets],
        "episodes_retrained": [n["episodes_retrained"] for n in nets],
        "retrain_s": [round(float(n["retrain_s"]), 1) for n in nets],
    }


def main() -> None:
    """Prune the trained networks three steps under every reading; write the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trained", type=Path, required=True, help="a finished training")
    parser.add_argument("--readings", nargs="+", default=list(READINGS), choices=list(READINGS))
    parser.add_argument("--tau", type=float, default=0.2)
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--retrain-budget-episodes", type=int, default=10_000)
    parser.add_argument("--work", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    torch.set_num_threads(1)
    saved = json.loads((args.trained / "config.json").read_text())
    source = str(args.trained / "config.json")
    arm = config_from_json(ArmConfig, saved["arm"], source=source)
    dqn = config_from_json(DQNConfig, saved["dqn"], source=source)
    work = args.work or Path(f"/tmp/neuromanip-prune-wide/w{dqn.width}_m{dqn.networks}")
    out = args.out or Path(f"benchmarks/results/prune_wide_w{dqn.width}.json")
    command = shlex.join(["python", f"benchmarks/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    if os.nice(0):
        command = f"nice -n {os.nice(0)} {command}"
    base = PruneConfig(
        tau=args.tau,
        steps=args.steps,
        max_layer_removals=0,
        analysis_episodes=20,
        retrain_budget_episodes=args.retrain_budget_episodes,
    )
    trained = json.loads((args.trained / "results.json").read_text())
    rows: dict[str, Any] = {}
    for reading in args.readings:
        prune = dataclasses.replace(base, max_distance=reading)
        folder = work / reading
        start = time.perf_counter()
        results = run(
            prune,
            folder,
            resume=folder.exists(),
            arm=arm,
            dqn=dqn,
            trained=args.trained,
            figures=False,
        )
        steps = [step_row(s) for s in results["steps"]]
        rows[reading] = {
            "steps": steps,
            **shape_marks(steps[-1]["mean_neurons_per_layer"]),
            "retrain_s_total": round(sum(sum(st["retrain_s"]) for st in steps), 1),
            "wall_s_this_run": round(time.perf_counter() - start, 1),  # small on reuse
        }
        last = steps[-1]
        print(f"{reading:<18} {last['mean_neurons_per_layer']} passed {last['passed_again']}")
        atomic_write_json(
            out,
            {
                "command": command,
                "trained_folder": str(args.trained),
                "width": dqn.width,
                "trained_networks": dqn.networks,
                "trained_episodes_to_confirm": trained.get("episodes_to_confirm"),
                "trained_successes": trained.get("successes"),
                "tau": args.tau,
                "steps": args.steps,
                "retrain_budget_episodes": args.retrain_budget_episodes,
                "rule": "confirmed pass (paper's test and 300 fresh goals, both >= 279)",
                "paper_shape_after_three_steps": PAPER_SHAPE,
                "load_average_1min_at_end": round(os.getloadavg()[0], 2),
                "readings": rows,
            },
        )


if __name__ == "__main__":
    main()
