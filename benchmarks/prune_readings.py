"""Which reading of the seed's "maximum cluster distance" reproduces the paper's pruned
shape: one reduction step at τ = 0.2 of the same trained networks under every reading of
d_τ = τ · max (``analysis.clustering.READINGS``), per-layer sizes with their spread and
the successes on each network's fixed goals before and after.

The networks come from finished trainings (``--trained DIR ...``: the ``train/`` folders of
``neuromanip reach prune`` studies, or ``neuromanip reach train`` runs) or are trained here
(``--width W --networks M``, 3-joint arm, seed 0, to a confirmed pass, in ``--work``).
Only the cut differs between readings: the same sample episodes (the study's seeds), the
same Eq. 2 distances and trees.

The paper's pruned 256/512-wide networks after three steps: [51.6 21 15.9 12.6 10.2 16.7]
(inner layers cut most, the last layer larger than the one before).

    nice -n 10 python benchmarks/prune_readings.py --width 256 --networks 3
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

from neuromanip.analysis.clustering import READINGS
from neuromanip.analysis.merge import prune_member
from neuromanip.rl.config_json import config_from_json
from neuromanip.rl.dqn import DQNConfig
from neuromanip.rl.policy import load_network
from neuromanip.runs import atomic_write_json
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.prune.measure import evaluate, sample
from neuromanip.studies.prune.seeds import SAMPLE, derived_seed
from neuromanip.studies.reach.training import ReachTraining

PAPER_SHAPE = [51.6, 21.0, 15.9, 12.6, 10.2, 16.7]


def shape_marks(mean: list[float]) -> dict[str, bool]:
    """Whether a mean pruned shape (six layers) has the paper's two features: the inner
    layers cut most (their mean below the first and the last layer) and the last layer
    larger than the one before."""
    inner = float(np.mean(mean[1:5])) < min(mean[0], mean[5])
    return {"inner_layers_cut_most": bool(inner), "last_layer_above_penultimate": mean[5] > mean[4]}


def trained_networks(args: argparse.Namespace, arm: ArmConfig, dqn: DQNConfig) -> Path:
    """The training folder to prune: given, or trained here (resumable)."""
    if args.trained is not None:
        return Path(args.trained)
    folder = args.work / f"w{args.width}_m{args.networks}" / "train"
    if not (folder / "results.json").exists():
        ReachTraining(arm, dqn, folder, resume=folder.exists(), transfer_episodes=0).run()
    return folder


def main() -> None:
    """Reduce every passed network once under each reading; write the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--trained", type=Path, default=None)
    parser.add_argument("--width", type=int, default=256)
    parser.add_argument("--networks", type=int, default=3)
    parser.add_argument("--tau", type=float, default=0.2)
    parser.add_argument("--sample-episodes", type=int, default=300)
    parser.add_argument("--criterion", choices=["eq3", "linkage"], default="eq3")
    parser.add_argument("--work", type=Path, default=Path("/tmp/neuromanip-prune-readings"))
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument(
        "--include-unpassed", action="store_true", help="also networks that never passed"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    arm = ArmConfig(n_joints=3)
    dqn = DQNConfig(width=args.width, networks=args.networks, seed=0)
    folder = trained_networks(args, arm, dqn)
    saved = json.loads((folder / "config.json").read_text())  # the networks' own arm
    arm = config_from_json(ArmConfig, saved["arm"], source=str(folder / "config.json"))
    dqn = config_from_json(DQNConfig, saved["dqn"], source=str(folder / "config.json"))
    trained = json.loads((folder / "results.json").read_text())
    passed = [m for m, ok in enumerate(trained["passed"]) if ok or args.include_unpassed]
    rows: dict[str, Any] = {r: {"networks": []} for r in READINGS}
    for m in passed:
        net, _ = load_network(folder / "policies" / f"net{m}.safetensors")
        obs = sample(arm, net, derived_seed(dqn.seed, m, SAMPLE, 0), args.sample_episodes)
        before, _ = evaluate(arm, dqn, net, m)
        for reading in READINGS:
            result = prune_member(net, 0, obs, args.tau, criterion=args.criterion, reading=reading)
            after, _ = evaluate(arm, dqn, result.net, m)
            rows[reading]["networks"].append(
                {
                    "network": m,
                    "neurons_per_layer": list(result.widths_after),
                    "successes_before": before,
                    "successes_after": after,
                }
            )
        print(f"network {m}: reduced under every reading", flush=True)
    for row in rows.values():
        widths = np.array([n["neurons_per_layer"] for n in row["networks"]], dtype=float)
        if widths.size:
            row["mean_neurons_per_layer"] = widths.mean(axis=0).round(1).tolist()
            row["sd_neurons_per_layer"] = widths.std(axis=0).round(1).tolist()
            row["mean_total_neurons"] = float(widths.sum(axis=1).mean())
            row.update(shape_marks(widths.mean(axis=0).tolist()))
            row["mean_successes_after"] = float(
                np.mean([n["successes_after"] for n in row["networks"]])
            )
    command = shlex.join(["python", f"benchmarks/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    if os.nice(0):
        command = f"nice -n {os.nice(0)} {command}"
    out = args.out or Path(f"benchmarks/results/prune_readings_w{dqn.widths[0]}.json")
    atomic_write_json(
        out,
        {
            "command": command,
            "width": dqn.widths[0],
            "tau": args.tau,
            "criterion": args.criterion,
            "trained_networks": len(trained["passed"]),
            "networks_pruned": len(passed),
            "trained_folder": str(folder),
            "paper_shape_after_three_steps": PAPER_SHAPE,
            "readings": rows,
        },
    )
    for reading, row in rows.items():
        print(
            f"{reading:<18} {row.get('mean_neurons_per_layer')} ± {row.get('sd_neurons_per_layer')}"
        )
    print(f"written: {out}")


if __name__ == "__main__":
    main()
