"""Figures 8-9 phase: one move to 50 deg at full duty and at 0.6, then the hold duty."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from neuromanip.control.pwm.config import DEG
from neuromanip.studies.sma.bench import Bench


def step_response(bench: Bench) -> dict[str, Any]:
    """Figures 8–9: one move to 50 deg at full duty and at 0.6, then the hold duty.

    The pulse that lands at 50 deg is found by two batched grid searches (64 hands with
    64 pulse lengths, then 64 around the best), all from the same state."""
    hold, amb, target = 0.3, 20.0, 50 * DEG
    start = bench.new_hand(1, amb)
    for _ in range(3000):  # slowly to 10 deg, then 4 s of hold
        start.step(np.where(start.actuated_angles_rad < 10 * DEG, 0.55, hold), amb)
    start.advance(hold, amb, 4000)
    start_deg = float(np.degrees(start.actuated_angles_rad[0, 0]))
    state = {k: np.repeat(v, 64, axis=0) for k, v in start.get_state().items()}
    out: dict[str, Any] = {}
    for duty in (1.0, 0.6):
        lo, hi = 0.0, 2.0
        for _ in range(2):
            pulses = np.linspace(lo, hi, 64)
            hand = bench.new_hand(64, amb)
            hand.set_state(state)
            for k in range(round((hi + 1.0) * 1000)):
                on = (k + 0.5) * 1e-3 < pulses
                angles = hand.step(np.where(on, duty, hold)[:, None] * np.ones(8), amb)
            best = int(np.argmin(np.abs(angles[:, 0] - target)))
            step = pulses[1] - pulses[0]
            lo, hi = max(pulses[best] - step, 0.0), pulses[best] + step
        pulse = float(pulses[best])
        hand = bench.new_hand(1, amb)
        hand.set_state(start.get_state())
        times, series, duties = [], [], []
        for k in range(round((pulse + 2.0) * 1000)):
            d = duty if (k + 0.5) * 1e-3 < pulse else hold
            series.append(math.degrees(hand.step(d, amb)[0, 0]))
            times.append((k + 1) * 1e-3)
            duties.append(d)
        out[f"duty_{duty:g}"] = {
            "pulse_s": pulse,
            "start_deg": start_deg,
            "final_deg": series[-1],
            "t": times[::10],
            "angle_deg": series[::10],
            "duty": duties[::10],
        }
    return out
