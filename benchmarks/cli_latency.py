"""How fast the ``neuromanip`` command answers, against the bare start of typer + rich.

The limit (issue "One shape for every study"): ``neuromanip --help``, every subcommand's
``--help`` and a bad-input error answer within 4× the wall time of
``python -c "import typer, rich"``. Each command is a fresh interpreter; rounds are
interleaved (every command once per round) so the machine's load falls on all alike,
and each figure is the median over ``--rounds``.

``--src DIR`` times another checkout's ``src`` (e.g. the tree before the change) with
the same interpreter, so before and after are measured side by side in one run:

    python benchmarks/cli_latency.py --rounds 9
    python benchmarks/cli_latency.py --rounds 9 --src /tmp/base/src --label before
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from neuromanip.runs import atomic_write_json

LIMIT_RATIO = 4.0
BARE = ["-c", "import typer, rich"]
COMMANDS: dict[str, list[str]] = {
    "help": ["--help"],
    "reach_train_help": ["reach", "train", "--help"],
    "reach_prune_help": ["reach", "prune", "--help"],
    "reach_project_help": ["reach", "project", "--help"],
    "grasp_help": ["grasp", "--help"],
    "sma_help": ["sma", "--help"],
    "camera_help": ["camera", "--help"],
    "tele_help": ["tele", "--help"],
    "reproduce_help": ["reproduce", "--help"],
    "bad_option": ["sma", "--out", "{tmp}/x", "--sacle", "quick"],
    "bad_scale": ["reproduce", "--out", "{tmp}/x", "--scale", "huge"],
}


def _time_s(argv: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, *argv], env=env, capture_output=True, check=False)
    return time.perf_counter() - start


def measure(rounds: int, src: str | None) -> dict[str, Any]:
    """Median wall seconds of the bare start and of every command, and their ratios."""
    env = dict(os.environ)
    if src:
        env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    main = ["-c", "import sys; from neuromanip.cli import main; main(sys.argv[1:])"]
    times: dict[str, list[float]] = {"bare_typer_rich": [], **{k: [] for k in COMMANDS}}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(rounds):
            times["bare_typer_rich"].append(_time_s(BARE, env))
            for name, argv in COMMANDS.items():
                args = [a.replace("{tmp}", tmp) for a in argv]
                times[name].append(_time_s([*main, *args], env))
    median = {k: statistics.median(v) for k, v in times.items()}
    bare = median["bare_typer_rich"]
    out: dict[str, Any] = {f"{k}_s": v for k, v in median.items()}
    out.update({f"{k}_ratio": median[k] / bare for k in COMMANDS})
    out["worst_ratio"] = max(median[k] / bare for k in COMMANDS)
    out["limit_ratio"] = LIMIT_RATIO
    out["within_limit"] = out["worst_ratio"] <= LIMIT_RATIO
    return out


def main() -> None:
    """Measure and write benchmarks/results/cli_latency[_LABEL].json."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--src", default=None, help="a checkout's src/ to time instead")
    parser.add_argument("--label", default="", help="suffix of the results file")
    args = parser.parse_args()
    results = measure(args.rounds, args.src)
    results.update(
        rounds=args.rounds,
        src=args.src or "installed",
        python=platform.python_version(),
        machine=f"{platform.machine()} {os.cpu_count()} CPUs",
        load_average=list(os.getloadavg()),
        command=" ".join(["python", "benchmarks/cli_latency.py", *sys.argv[1:]]),
    )
    name = f"cli_latency_{args.label}.json" if args.label else "cli_latency.json"
    path = Path(__file__).parent / "results" / name
    atomic_write_json(path, results)
    for key in ["bare_typer_rich", *COMMANDS]:
        ratio = results.get(f"{key}_ratio")
        extra = f"  {ratio:.2f}x" if ratio is not None else ""
        print(f"{key:20s} {results[f'{key}_s'] * 1000:7.0f} ms{extra}")
    print(f"worst {results['worst_ratio']:.2f}x (limit {LIMIT_RATIO}x); wrote {path}")


if __name__ == "__main__":
    main()
