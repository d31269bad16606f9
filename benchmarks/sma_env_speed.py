"""SMAHand-v0 speed: the real-time factor of the single env and of the batched form, side by
side, against the issue's goal of 1,000x real time on one core.

Every design runs the same drive (random duties, Fig. 11 staircase episodes) and is timed
by the process's CPU clock (what one core does; robust on a shared machine), in
interleaved rounds so the machine's load falls on all alike; the best round counts.
x real time = simulated hand-seconds / CPU seconds (for a batch: per hand, summed over
hands). Rows:

* ``hand + PWM controller (run_control)``: the seed's loop as ``benchmarks/sma_speed.py``
  measures it (201x there), for reference;
* ``env over SMAHand.advance``: a plain Gymnasium env on the hand's public ``advance``
  (the first design; a peer kept here, ``AdvanceEnv``);
* ``SMAHandEnv (raw)`` / ``(gym.make)``: the fused design (one compiled call per step,
  ``envs.sma_hand_kernels``), bare and behind make's checker and order wrappers;
* ``kernel floor``: ``advance_kernel`` alone for one hand over long runs: no env can be
  faster on today's kernel;
* ``SMAHandVectorEnv`` at several batch sizes, and ``SyncVectorEnv`` over single envs;
* ``coarse physics``: ``SMAHandEnv`` with a 2 ms thermal step (``mech_substeps=2``, the
  same 1 ms mechanics): another design, not the default hand; its angle error against
  the 1 ms hand on the same drive is reported beside it;
* ``previous kernel``: the hand's kernels without the two changes that made them faster
  and keep every number (checked here bit for bit): the phase-band cosines skipped where
  the band is clipped (cos 0 = 1 and cos π = −1 exactly) and numba's
  ``error_model="numpy"`` (no zero-division checks; every divisor is a checked positive
  config value); rebuilt from the source text in a temporary folder, timed as a kernel
  floor beside today's.

Also a breakdown of one env step (profile by subtraction): the compiled call with 0
physics steps (dispatch and bookkeeping), the 20 physics steps, the rest in Python.

    nice -n 10 python benchmarks/sma_env_speed.py            # ~1 minute
"""

from __future__ import annotations

import argparse
import importlib
import os
import shlex
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numba
import numpy as np
import torch

import neuromanip  # noqa: F401  (registers the ids)
from neuromanip.control.pwm import PWMConfig, PWMController, run_control, staircase
from neuromanip.envs.sma_hand import SMAHandEnv, observation_space
from neuromanip.envs.sma_hand_batch import SMAHandVectorEnv
from neuromanip.envs.sma_hand_kernels import control_step
from neuromanip.runs import atomic_write_json
from neuromanip.sim.sma import hand as hand_module
from neuromanip.sim.sma import hand_kernels, wire_kernels
from neuromanip.sim.sma.datasheet import WireConfig
from neuromanip.sim.sma.hand import HandConfig, SMAHand

GOAL = 1000.0
PERIOD_S = 0.02


class AdvanceEnv(gym.Env[np.ndarray, np.ndarray]):
    """The first design: Fig. 11's staircase on ``SMAHand.advance``, numpy per step."""

    def __init__(self) -> None:
        self.hand = SMAHand()
        self.action_space = gym.spaces.Box(0.0, 1.0, (8,), dtype=np.float32)
        self.observation_space = observation_space(self.hand.actuated_limits_rad, False)
        segs = staircase()
        self.ref = np.concatenate(
            [np.full((round(s.duration_s / PERIOD_S), 8), s.reference_rad) for s in segs]
        )
        self.k = 0

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        self.hand.reset(ambient_c=20.0)
        self.k = 0
        return np.concatenate([np.zeros(8), self.ref[0]]).astype(np.float32), {}

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict]:
        duty = np.clip(np.asarray(action, dtype=np.float64), 0.0, 1.0)
        angles = self.hand.advance(duty[None], 20.0, 20)[0]
        ref = self.ref[self.k]
        self.k += 1
        done = self.k >= len(self.ref)
        nxt = self.ref[min(self.k, len(self.ref) - 1)]
        obs = np.concatenate([angles, nxt]).astype(np.float32)
        return obs, -float(np.mean(np.abs(angles - ref))), False, done, {}


def drive(steps: int, batch: int = 1) -> np.ndarray:
    """The duties every design is given: uniform random, (steps, batch, 8), float32."""
    return np.random.default_rng(0).uniform(0, 1, (steps, batch, 8)).astype(np.float32)


Design = tuple[Callable[[], None], Callable[[], float], int]
"""(prepare: untimed, run: timed, returns the hand-seconds simulated; hands)."""


def single_env(env: Any, steps: int) -> Design:
    """``steps`` steps of a single env (resetting at episode ends, timed)."""
    actions = drive(steps)[:, 0]

    def run() -> float:
        for a in actions:
            if env.step(a)[3]:
                env.reset()
        return steps * PERIOD_S

    return (lambda: env.reset(seed=0) and None), run, 1


def vector_env(env: Any, steps: int, batch: int) -> Design:
    """``steps`` steps of a vector env of ``batch`` hands (its autoresets timed)."""
    actions = drive(steps, batch)

    def run() -> float:
        for a in actions:
            env.step(a)
        return steps * batch * PERIOD_S

    return (lambda: env.reset(seed=0) and None), run, batch


def controlled(seconds: float) -> Design:
    """The hand and the seed's PWM controller through staircases (``sma_speed.py``)."""
    hand = SMAHand()
    ctrl = PWMController(PWMConfig(), batch=1, limits_rad=hand.actuated_limits_rad)
    protocol = staircase(step_s=2.0, rest_s=2.0)  # 20 s of hand time
    n = max(1, round(seconds / 20.0))

    def run() -> float:
        for _ in range(n):
            ctrl.reset()
            hand.reset()
            run_control(ctrl, hand, protocol, 20.0)
        return 20.0 * n

    return (lambda: None), run, 1


def floor_loop(kernel: Any) -> Any:
    """A compiled loop that calls ``kernel`` (an ``advance_kernel``) for 20 physics steps per
    row of a drive: the physics of one hand alone, no dispatch, no env."""

    @numba.njit
    def loop(duties, amb, wire, theta, omega, tension, time_s, joints, pairs, tendon, k):  # type: ignore[no-untyped-def]
        for s in range(duties.shape[0]):
            kernel(
                20, duties[s], amb, wire, theta, omega, tension, time_s, joints, pairs, tendon, k
            )

    return loop


def kernel_floor(kernel: Any, steps: int) -> Design:
    """``kernel`` alone for one hand under the env rows' drive (``floor_loop``); the
    hand-seconds simulated. No env on this kernel can be faster."""
    hand = SMAHand()
    joints, pairs, tendon = hand.kernel_constants()
    duties = np.ascontiguousarray(drive(steps).astype(np.float64))
    amb = np.full((1, 8), 20.0)
    loop = floor_loop(kernel)

    def run() -> float:
        loop(
            duties,
            amb,
            hand.wires.state,
            hand.angle_rad,
            hand.velocity_rad_s,
            hand.tension_n,
            hand.time_s,
            joints,
            pairs,
            tendon,
            hand.wires.constants,
        )
        return steps * PERIOD_S

    return hand.reset, run, 1


def previous_kernel(folder: Path) -> Any:
    """``advance_kernel`` as it was before the two changes (module notes), rebuilt from the
    hand's kernel sources with the changes undone, importable from ``folder``."""
    wire = Path(wire_kernels.__file__).read_text()
    hand = Path(hand_kernels.__file__).read_text()
    clipped = (
        "    if u <= 0.0:\n        return {lo}, k.{s}_scale * 0.0\n    if u >= 1.0:\n"
        "        return {hi}, k.{s}_scale * 0.0\n    c = math.cos(math.pi * u)\n"
    )
    before = "    c = math.cos(math.pi * min(max(u, 0.0), 1.0))\n"
    edits = {
        "wire": [
            (clipped.format(lo="1.0", hi="0.0", s="dg"), before),
            (clipped.format(lo="0.0", hi="1.0", s="dh"), before),
        ],
        "hand": [("from neuromanip.sim.sma.wire_kernels import", "from _wk_previous import")],
    }
    for name, text in (("wire", wire), ("hand", hand)):
        for old, new in edits[name]:
            if text.count(old) != 1:
                raise RuntimeError(f"the {name} kernel source changed; update the rebuild")
            text = text.replace(old, new)
        text = text.replace('@njit(cache=True, error_model="numpy")', "@njit(cache=False)")
        (folder / f"_{name[0]}k_previous.py").write_text(text)
    sys.path.insert(0, str(folder))
    return importlib.import_module("_hk_previous").advance_kernel


def same_numbers(kernel: Any) -> bool:
    """Today's kernel leaves the hand in the state of the previous one, bit for bit, after a
    PWM staircase with a drifting ambient (every branch of the phase rule is visited)."""
    states = []
    for k in (hand_kernels.advance_kernel, kernel):
        hand = SMAHand(ambient_c=15.0)
        hand_module.advance_kernel = k  # what SMAHand.advance calls
        try:
            ctrl = PWMController(PWMConfig(), limits_rad=hand.actuated_limits_rad)
            run_control(ctrl, hand, staircase(step_s=1.0, rest_s=1.0), lambda t: 15.0 + t)
        finally:
            hand_module.advance_kernel = hand_kernels.advance_kernel
        states.append((hand.wires.state.copy(), hand.angle_rad.copy()))
    return all(np.array_equal(a, b) for a, b in zip(states[0], states[1], strict=True))


def coarse_error_deg(steps: int) -> float:
    """Largest angle difference (deg) between the 1 ms hand and the 2 ms one under a
    square wave of duty (0.7 for 2 s, then 0.15 for 2 s, …)."""
    fine = SMAHandEnv()
    coarse = SMAHandEnv(hand=coarse_hand())
    fine.reset(seed=0)
    coarse.reset(seed=0)
    worst = 0.0
    for k in range(steps):
        duty = np.full(8, 0.7 if (k // 100) % 2 == 0 else 0.15, np.float32)
        fine.step(duty)
        coarse.step(duty)
        diff = fine.hand.angle_rad[0, :8] - coarse.hand.angle_rad[0, :8]
        worst = max(worst, float(np.degrees(np.abs(diff)).max()))
    return worst


def coarse_hand() -> HandConfig:
    """The hand with a 2 ms thermal step and two 1 ms mechanical sub-steps."""
    return HandConfig(wire=WireConfig(dt_s=0.002), mech_substeps=2)


def step_breakdown(reps: int) -> dict[str, float]:
    """CPU us of one raw env step, of its compiled call with 0 and 20 physics steps."""
    env = SMAHandEnv()
    env.reset(seed=0)
    hand = env.hand
    action = np.full(8, 0.3)
    obs = np.empty(16, dtype=np.float32)

    fused = env._fused

    def call(n_sub: int) -> None:
        ambient, segment_of_step, segment_refs = env._tables
        control_step(
            action,
            fused.drive,
            env._step,
            ambient,
            segment_of_step,
            segment_refs,
            n_sub,
            hand.wires.state,
            hand.angle_rad,
            hand.velocity_rad_s,
            hand.tension_n,
            hand.time_s,
            fused.joints,
            fused.pairs,
            fused.constants,
            0.0,
            PERIOD_S,
            False,
            fused.out,
            obs,
        )

    out = {}
    for name, n_sub in (("call_0_physics_steps_us", 0), ("call_20_physics_steps_us", 20)):
        call(n_sub)
        best = 1e9
        for _ in range(5):
            t0 = time.process_time()
            for _ in range(reps):
                call(n_sub)
            best = min(best, (time.process_time() - t0) / reps)
        out[name] = best * 1e6
    a32 = action.astype(np.float32)
    best = 1e9
    for _ in range(5):
        env.reset(seed=0)
        t0 = time.process_time()
        for _ in range(min(reps, 2000)):
            env.step(a32)
        best = min(best, (time.process_time() - t0) / min(reps, 2000))
    out["env_step_us"] = best * 1e6
    out["python_us"] = out["env_step_us"] - out["call_20_physics_steps_us"]
    return out


def main() -> None:
    """Measure every design in interleaved rounds; print and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=4000, help="env steps per single run")
    parser.add_argument("--batches", type=int, nargs="+", default=[16, 64, 256])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/sma_env_speed.json"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    steps, hand_s = args.steps, args.steps * PERIOD_S
    tmp = tempfile.TemporaryDirectory()
    previous = previous_kernel(Path(tmp.name))
    designs: dict[str, Design] = {
        "hand + PWM controller (run_control)": controlled(hand_s),
        "env over SMAHand.advance": single_env(AdvanceEnv(), steps),
        "SMAHandEnv (raw)": single_env(SMAHandEnv(), steps),
        "SMAHandEnv (gym.make)": single_env(gym.make("neuromanip/SMAHand-v0"), steps),
        "coarse physics SMAHandEnv (2 ms thermal step)": single_env(
            SMAHandEnv(hand=coarse_hand()), steps
        ),
        "kernel floor (one hand)": kernel_floor(hand_kernels.advance_kernel, steps),
        "previous kernel floor (one hand)": kernel_floor(previous, steps),
    }
    for batch in args.batches:
        n = max(50, steps * 4 // batch)
        designs[f"SMAHandVectorEnv x{batch}"] = vector_env(SMAHandVectorEnv(batch), n, batch)
    sync_batch = args.batches[0]
    sync = gym.vector.SyncVectorEnv([SMAHandEnv for _ in range(sync_batch)])
    designs[f"SyncVectorEnv x{sync_batch}"] = vector_env(
        sync, max(50, steps // sync_batch), sync_batch
    )
    for prepare, run, _ in designs.values():  # warm-up: compile and load the kernels
        prepare()
        run()
    load_before = os.getloadavg()
    best: dict[str, dict[str, float]] = {}
    for _ in range(args.rounds):
        for name, (prepare, run, batch) in designs.items():
            prepare()
            wall0, cpu0 = time.perf_counter(), time.process_time()
            seconds = run()
            wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
            row = {
                "hands": batch,
                "hand_s": seconds,
                "cpu_s": cpu,
                "wall_s": wall,
                "x_real_time_cpu": seconds / cpu,
                "x_real_time_wall": seconds / wall,
            }
            if name not in best or row["x_real_time_cpu"] > best[name]["x_real_time_cpu"]:
                best[name] = row
    load_after = os.getloadavg()
    breakdown = step_breakdown(20000)
    identical = same_numbers(previous)
    coarse_err = coarse_error_deg(2200)
    single = best["SMAHandEnv (raw)"]["x_real_time_cpu"]
    print(f"{'design':<48}{'hands':>6}{'x real (cpu)':>14}{'x real (wall)':>15}{'vs env':>8}")
    for name, row in best.items():
        print(
            f"{name:<48}{row['hands']:>6}{row['x_real_time_cpu']:>14.0f}"
            f"{row['x_real_time_wall']:>15.0f}{row['x_real_time_cpu'] / single:>8.2f}"
        )
    print("one raw env step (CPU us): " + ", ".join(f"{k} {v:.2f}" for k, v in breakdown.items()))
    print(f"today's kernel bit for bit identical to the previous one: {identical}")
    print(f"coarse physics: largest angle difference from the 1 ms hand {coarse_err:.3f} deg")
    goal_met = {name: row["x_real_time_cpu"] >= GOAL for name, row in best.items()}
    print(
        f"goal {GOAL:.0f}x real time (cpu clock): " + ", ".join(k for k, v in goal_met.items() if v)
    )
    command = shlex.join(["python", "benchmarks/sma_env_speed.py", *sys.argv[1:]])
    atomic_write_json(
        args.out,
        {
            "command": f"nice -n 10 {command}",
            "goal_x_real_time": GOAL,
            "clock": "process CPU time; best of interleaved rounds",
            "rounds": args.rounds,
            "rows": best,
            "ratio_to_single_env": {k: v["x_real_time_cpu"] / single for k, v in best.items()},
            "goal_met": goal_met,
            "single_env_step_breakdown_cpu_us": breakdown,
            "previous_kernel_identical": identical,
            "coarse_physics_max_angle_difference_deg": coarse_err,
            "load_average_before": list(load_before),
            "load_average_after": list(load_after),
            "numpy": np.__version__,
        },
    )
    tmp.cleanup()
    print(f"written: {args.out}")


if __name__ == "__main__":
    main()
