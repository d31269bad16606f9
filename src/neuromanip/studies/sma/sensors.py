"""Sensors phase (issue 17 part 2): one controller setting for exact, noisy and delayed
angles, the onset lag derived from the observer and the sensor's delay
(``observer.derived_onset_lag``), and fixed onset lags beside the derived one.

Each row: a controller from the prior trained at 20 C (``train_trials`` staircases), then
the Fig. 11 trials at 20 C (``fig11_trials`` on ``fig11_hands`` hands), both through the
row's sensor; errors are of the true angles.

* ``sensor_*``: ``NOISY_SENSOR``'s setting (median of 3, 1 deg thresholds) with
  ``sensor_delay_s`` = the sensor's delay: exact angles; ``sensor_noise_deg`` of Gaussian
  noise per reading; that noise and ``sensor_delay_s`` of delay (whole control periods).
* ``onset_lag_*``: the seed's exact-angle setting with a fixed ``onset_lag`` (the first
  design's hand-set constant, 0.015 there) against the derived lag (``derived``).
"""

from __future__ import annotations

import collections
import dataclasses
import functools
from collections.abc import Callable
from typing import Any

import numpy as np

from neuromanip.control.pwm.config import NOISY_SENSOR, FloatArray
from neuromanip.control.pwm.loop import MeasureFn
from neuromanip.studies.sma.bench import Bench, step_errors_deg

ONSET_LAGS: tuple[float | None, ...] = (None, 0.0, 0.015, 0.03, 0.05)


def delayed_noisy(noise_deg: float, delay_s: float, seed: int) -> MeasureFn:
    """A sensor: the true angles ``delay_s`` ago (the first reading until then) plus
    Gaussian noise of ``noise_deg`` per reading, seeded."""
    rng = np.random.default_rng(seed)
    sigma = np.radians(noise_deg)
    past: collections.deque[tuple[float, FloatArray]] = collections.deque()

    def measure(angles: FloatArray, t_s: float) -> FloatArray:
        past.append((t_s, angles.copy()))
        while len(past) > 1 and past[1][0] <= t_s - delay_s + 1e-9:
            past.popleft()
        seen = past[0][1]
        return seen + rng.normal(0.0, sigma, seen.shape) if sigma > 0 else seen.copy()

    return measure


def _fig11_through(bench: Bench, sensor: Callable[[], MeasureFn] | None) -> dict[str, Any]:
    """Train at 20 C and measure Fig. 11 at 20 C, the controller seeing a new ``sensor()``
    each time (None: the true angles)."""
    cfg = bench.config
    controller = bench.new_pwm(cfg.train_hands)
    hand = bench.new_hand(cfg.train_hands, 20.0)
    measure = sensor() if sensor else None
    bench.staircases(controller, hand, cfg.train_trials, 20.0, measure=measure)
    wide = bench.with_batch(controller, cfg.fig11_hands)
    hands = bench.new_hand(cfg.fig11_hands, 20.0)
    measure = sensor() if sensor else None
    trials, _, _ = bench.staircases(wide, hands, cfg.fig11_trials, 20.0, measure=measure)
    err = np.stack([step_errors_deg(t) for t in trials])
    return {
        "max_abs_error_deg": float(np.abs(err).max()),
        "min_error_deg": float(err.min()),
        "max_error_deg": float(err.max()),
    }


def sensors(bench: Bench) -> dict[str, Any]:
    """The sensor rows and the onset-lag rows (module notes)."""
    cfg = bench.config
    out: dict[str, Any] = {"sensor_setting": dict(NOISY_SENSOR)}
    rows = {
        "exact": (0.0, 0.0),
        "noisy": (cfg.sensor_noise_deg, 0.0),
        "noisy_delayed": (cfg.sensor_noise_deg, cfg.sensor_delay_s),
    }
    for name, (noise, delay) in rows.items():
        pwm = dataclasses.replace(bench.pwm, **NOISY_SENSOR, sensor_delay_s=delay)  # type: ignore[arg-type]
        sensor = (
            None
            if noise == 0 and delay == 0
            else functools.partial(delayed_noisy, noise, delay, cfg.seed)
        )
        out[f"sensor_{name}"] = _fig11_through(dataclasses.replace(bench, pwm=pwm), sensor) | {
            "noise_deg": noise,
            "delay_s": delay,
        }
    for lag in ONSET_LAGS:
        pwm = dataclasses.replace(bench.pwm, onset_lag=lag)
        key = "derived" if lag is None else "fixed_" + f"{lag:g}".replace(".", "p")
        out[f"onset_lag_{key}"] = _fig11_through(dataclasses.replace(bench, pwm=pwm), None)
    return out


def flat_sensor_keys(block: dict[str, Any]) -> dict[str, Any]:
    """results.json's flat keys of the sensors phase."""
    out: dict[str, Any] = {}
    for name, row in block.items():
        if isinstance(row, dict) and "max_abs_error_deg" in row:
            out[f"{name}_max_abs_error_deg_20c"] = row["max_abs_error_deg"]
    return out
