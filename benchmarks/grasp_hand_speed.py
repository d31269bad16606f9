"""Speed of the simulated grasp hand: simulated seconds per wall second (goal ≥ 50×).

Two protocols of ``neuromanip.sim.grasp.hand.GraspHand`` on one core:

* ``curl``: section 2.1's curling experiment, 8 s simulated (3 s curl, 2 s hold, 3 s
  straighten), the object held by its fixture, one finger moving.
* ``grasp``: one grasp trial, 31 samples = 4.43 s simulated (3 s closing, release,
  1.43 s hold), all four motors moving, the object free after release.

Each protocol runs ``--repeats`` times for each of ``--objects`` stiffnesses (soft to
hard; contact count and penetration differ), the time being the wall time of the whole
protocol including the 7 Hz sensor reads, with physics built once. The table prints the
median and the worst repeat. ``--timestep`` changes the physics step (default 1/350 s;
1/700 for comparison). Results are printed and, with ``--json PATH``, saved.

Run ``python benchmarks/grasp_hand_speed.py`` (about 20 s).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time


def _parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3, help="runs per protocol and object")
    p.add_argument(
        "--objects",
        type=float,
        nargs="+",
        default=[200.0, 1600.0, 12800.0],
        help="object stiffnesses (N/m)",
    )
    p.add_argument("--timestep", type=float, default=None, help="physics step (s)")
    p.add_argument("--json", type=str, default=None, help="write the results here")
    return p.parse_args()


def main() -> int:
    args = _parse()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from neuromanip.sim.grasp.hand import GraspHand, GraspHandConfig
    from neuromanip.sim.grasp.objects import ObjectSpec

    config = (
        GraspHandConfig() if args.timestep is None else GraspHandConfig(timestep_s=args.timestep)
    )
    hand = GraspHand(config)
    hand.contact_travel()  # calibrate once, outside the timing
    rows = []
    for protocol in ("curl", "grasp"):
        factors = []
        for k in args.objects:
            spec = ObjectSpec(name=f"k{k:g}", stiffness_n_per_m=k)
            for _ in range(args.repeats):
                start = time.perf_counter()
                trace = hand.curl(spec) if protocol == "curl" else hand.grasp(spec, 4)
                wall = time.perf_counter() - start
                sim = trace.n_samples / 7.0
                factors.append(sim / wall)
        rows.append(
            {
                "protocol": protocol,
                "sim_s": trace.n_samples / 7.0,
                "median_realtime_factor": statistics.median(factors),
                "worst_realtime_factor": min(factors),
                "runs": len(factors),
            }
        )
    print(f"timestep {config.timestep_s:.6f} s, objects {args.objects} N/m, {args.repeats} repeats")
    print(f"{'protocol':<8} {'sim s':>7} {'median x':>9} {'worst x':>8}  goal 50x")
    for r in rows:
        ok = "ok" if r["worst_realtime_factor"] >= 50 else "BELOW"
        print(
            f"{r['protocol']:<8} {r['sim_s']:7.2f} {r['median_realtime_factor']:9.1f} "
            f"{r['worst_realtime_factor']:8.1f}  {ok}"
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump({"timestep_s": config.timestep_s, "rows": rows}, handle, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
