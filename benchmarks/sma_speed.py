"""SMA hand speed: the 8-DOF hand with its thermal model at 1 kHz and the PWM controller at
50 Hz, against the issue's limit of 200x faster than real time on one core.

Measures simulated hand-seconds per second for one hand and for batches of hands stepped
together (numba kernels + numpy, one thread), with the two-duty PWM controller (generalised
networks, learning on) driving a Fig. 11 staircase, and the bare simulator (constant duty)
for comparison. Both clocks are reported: the process's CPU time (what one core does;
robust on a shared machine) and wall time (equal to it on an idle machine), with the load
average beside them. The first run compiles the kernels (numba, cached on disk); that
warm-up is excluded. Prints a table and writes benchmarks/results/sma_speed.json.

    python benchmarks/sma_speed.py                  # batches 1, 10, 50, 100
    python benchmarks/sma_speed.py --batches 1 200 --seconds 30
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch

from neuromanip.control.pwm import PWMConfig, PWMController, run_control, staircase
from neuromanip.runs import atomic_write_json
from neuromanip.sim.sma.hand import SMAHand

LIMIT = 200.0  # issue 6: >= 200x faster than real time on one core


def _clocks(run: object, hand_s: float, batch: int) -> dict[str, float]:
    """Run ``run()`` and return its wall and CPU seconds and x real time by each clock."""
    assert callable(run)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    run()
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return {
        "batch": batch,
        "hand_s": hand_s,
        "wall_s": wall,
        "cpu_s": cpu,
        "x_real_time": batch * hand_s / wall,
        "x_real_time_cpu": batch * hand_s / cpu,
    }


def controlled(batch: int, seconds: float) -> dict[str, float]:
    """Hand + PWM controller through staircases until ``seconds`` of hand time."""
    hand = SMAHand(batch=batch)
    ctrl = PWMController(PWMConfig(), batch=batch, limits_rad=hand.actuated_limits_rad)
    protocol = staircase(step_s=2.0, rest_s=2.0)  # 20 s of hand time per staircase
    n = max(1, round(seconds / 20.0))
    run_control(ctrl, hand, protocol[:2], 20.0)  # warm-up: load the compiled kernels

    def run() -> None:
        for _ in range(n):
            ctrl.reset()
            hand.reset()
            run_control(ctrl, hand, protocol, 20.0)

    return _clocks(run, 20.0 * n, batch)


def bare(batch: int, seconds: float) -> dict[str, float]:
    """The simulator alone at a constant duty (1 kHz steps, 20 per advance call)."""
    hand = SMAHand(batch=batch)
    steps = round(seconds * 1000)
    hand.advance(0.4, 20.0, 20)  # warm-up

    def run() -> None:
        for _ in range(steps // 20):
            hand.advance(0.4, 20.0, 20)

    return _clocks(run, steps / 1000, batch)


def main() -> None:
    """Run the measurements, print them beside the limit, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 10, 50, 100])
    parser.add_argument("--seconds", type=float, default=20.0, help="hand time per measurement")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/sma_speed.json"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    load_before = os.getloadavg()
    for batch in args.batches:
        rows.append({"kind": "hand + PWM controller", **controlled(batch, args.seconds)})
        rows.append({"kind": "hand alone", **bare(batch, args.seconds)})
    load_after = os.getloadavg()
    print(
        f"{'what':<24}{'hands':>6}{'hand s':>8}{'wall s':>8}{'cpu s':>8}"
        f"{'x real (wall)':>15}{'x real (cpu)':>14}{'limit':>7}  ok (cpu)"
    )
    for r in rows:
        ok = "yes" if r["x_real_time_cpu"] >= LIMIT else "no"
        print(
            f"{r['kind']:<24}{r['batch']:>6}{r['hand_s']:>8.0f}{r['wall_s']:>8.2f}"
            f"{r['cpu_s']:>8.2f}{r['x_real_time']:>15.1f}{r['x_real_time_cpu']:>14.1f}"
            f"{LIMIT:>7.0f}  {ok}"
        )
    single = next(r for r in rows if r["batch"] == min(args.batches) and "PWM" in r["kind"])
    per_step_us = 1e6 * single["cpu_s"] / (single["hand_s"] * 1000)
    print(f"one hand: {per_step_us:.1f} us CPU per 1 ms step (thermal + mechanics + control share)")
    passing = [r["batch"] for r in rows if "PWM" in r["kind"] and r["x_real_time_cpu"] >= LIMIT]
    print(
        f"limit {LIMIT:.0f}x real time on one core; controlled batches meeting it (cpu clock): "
        + (", ".join(str(b) for b in passing) if passing else "none")
    )
    print(
        "load average (1, 5, 15 min) before "
        + ", ".join(f"{x:.2f}" for x in load_before)
        + "; after "
        + ", ".join(f"{x:.2f}" for x in load_after)
        + " (wall-clock figures shrink under load, the cpu ones much less)"
    )
    atomic_write_json(
        args.out,
        {
            "limit_x_real_time": LIMIT,
            "rows": rows,
            "one_hand_cpu_us_per_step": per_step_us,
            "load_average_before": list(load_before),
            "load_average_after": list(load_after),
            "threads": torch.get_num_threads(),
            "numpy": np.__version__,
        },
    )
    print(f"written: {args.out}")


if __name__ == "__main__":
    main()
