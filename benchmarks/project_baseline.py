"""Study III's 3-3 baseline at the width the seed names (§6, Figure 6: "initialization
with six layers each 256 neurons before pruning"): M = 5 networks of the 3-joint arm,
six layers of ``--width``, trained to a confirmed pass, pruned in three steps at τ = 0.2
(each retrained to a confirmed pass), then every ordered pair mapped layer-wise (linear
Eq. 5 with λ = 50, and greedy), with random networks of the pruned shapes as baselines.

It is the projection study (``neuromanip reach project``) at the paper scale on one arm
without the reuse experiment, the same as

    neuromanip reach project --scale paper --joints 3 --no-reuse --set width=256 --out DIR

run (or continued) in ``--work``; this script then writes the 3-3 cell's numbers, the
pruning it rests on and finding (5) ("corresponding layers map best; layers 1 and 6
show the strongest correlation") to ``benchmarks/results/project_baseline_w<W>.json``
and the Figure 7 panel to ``docs/figures/``.

    python benchmarks/project_baseline.py --width 256
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.config import config_hash, with_overrides
from neuromanip.runs import atomic_write_json
from neuromanip.studies.project.config import ProjectConfig
from neuromanip.studies.project.study import run

JOINTS = 3
#: Metrics of the cell kept in the summary, each with mean and spread over the mappings.
METRICS = ("normalized_error", "coverage", "saturation")


def matrix_rows(matrix: list[list[float]], name: str) -> dict[str, dict[str, float]]:
    """A 6 × 6 layer matrix (source rows, target columns) as named table rows."""
    return {
        f"{name} source {i + 1}": {f"target {j + 1}": round(v, 3) for j, v in enumerate(row)}
        for i, row in enumerate(matrix)
    }


def summary(results: dict[str, Any], prune: dict[str, Any]) -> dict[str, Any]:
    """The numbers of the 3-3 cell a reader compares with the paper."""
    cell = results["cells"]["3-3"]
    out: dict[str, Any] = {
        "networks": results["networks"],
        "networks_trained_validated": results[f"n{JOINTS}_trained_validated"],
        "passed_again_after_each_step": [s["validated"] for s in prune["steps"]],
        "pruned_neurons_per_layer": results[f"n{JOINTS}_pruned_neurons_per_layer"],
        # the paper's random baselines take the pruned networks' mean shape (Figure 6)
        "paper_random_baseline_shape_256": results.get("paper_random_shape_256"),
        "mappings": results["3_3_mappings"],
    }
    for method in ("linear", "greedy"):
        for metric in METRICS:
            for kind, prefix in (("trained", ""), ("random", "random_")):
                key = f"{prefix}{method}_3_3_{metric}"
                out[f"{kind}_{method}_{metric}_mean"] = results[f"{key}_mean"]
                out[f"{kind}_{method}_{metric}_sd"] = results[f"{key}_sd"]
    finding = results["findings"]["5_layerwise_diagonal"]
    best = np.argmax(np.asarray(cell["layer_projection"]), axis=0).tolist()  # per target
    out["finding_5"] = {
        "holds": finding["holds"],
        "diagonal_is_column_max": finding["diagonal_is_column_max"],
        "first_and_last_strongest": finding["first_and_last_strongest"],
        "strongest_layers": finding["strongest_layers"],
        "target_layers_best_mapped_from_their_own": sum(b == j for j, b in enumerate(best)),
        "best_source_layer_per_target": [b + 1 for b in best],
        "diagonal": [round(v, 3) for v in finding["diagonal"]],
        "off_diagonal_mean": [round(v, 3) for v in finding["off_diagonal_mean"]],
    }
    out["finding_1_linear_beats_greedy"] = results["findings"]["1_linear_beats_greedy"]["holds"]
    out["layer_projection"] = matrix_rows(cell["layer_projection"], "P")
    return out


def main() -> None:
    """Run or continue the baseline; write its summary and figure."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--width", type=int, default=256)
    parser.add_argument("--networks", type=int, default=5)
    parser.add_argument("--work", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    config = with_overrides(
        ProjectConfig.paper(),
        joints=(JOINTS,),
        reuse=False,
        width=args.width,
        networks=args.networks,
    )
    work = args.work or Path(f"/tmp/neuromanip-project-baseline/w{args.width}")
    out = args.out or Path(f"benchmarks/results/project_baseline_w{args.width}.json")
    command = shlex.join(["python", f"benchmarks/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    if os.nice(0):
        command = f"nice -n {os.nice(0)} {command}"
    results = run(config, work, resume=True, progress=print)
    prune = json.loads((work / "prune" / f"n{JOINTS}" / "results.json").read_text())
    record = {
        "command": command,
        "study_folder": str(work),
        "width": args.width,
        "config_hash": config_hash(config),
        **summary(results, prune),
    }
    atomic_write_json(out, record)
    figure = work / "figures" / "fig7_layer_projections.png"
    if figure.exists():
        target = Path("docs/figures") / f"project_baseline_w{args.width}_fig7.png"
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(figure, target)
    print(f"written: {out}")


if __name__ == "__main__":
    main()
