"""Beyond the paper: slip detectors on every 2-sample window after release.

The paper's 2-level 6–6–6–1 network (back-propagation, on the distinct majority-labelled
window patterns) against a detector on the raw 7-bit readings of the three fingers (48
inputs, Adam); their accuracy on the test objects' windows and their detection delay
in ms from the slip onset.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch

from neuromanip.nets.slip_mlp import SlipMLP, SlipNetConfig, train_adam, train_backprop
from neuromanip.sim.grasp.hand import GraspHandConfig, trial_slipped, window_slip_labels
from neuromanip.sim.grasp.tactile import SAMPLE_PERIOD_S, SLIP_LAG_SAMPLES, TactileConfig
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.data import (
    N_TRAIN,
    OBJECTS,
    GraspData,
    TraceBank,
    binary_windows,
    raw_windows,
    stream_rng,
    window_starts,
)
from neuromanip.studies.grasp.slip import RAW_HIDDEN, majority_patterns

Windows = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def slip_windows(
    trials: TraceBank,
    objects: np.ndarray,
    hand: GraspHandConfig,
    tactile: TactileConfig,
    rng: np.random.Generator,
) -> Windows:
    """(binary inputs, raw inputs, labels, trial index, window end) of the trials of
    the given objects, sensed with noise from ``rng``."""
    release = trials.release
    xb, xr, ys, idx, ends = [], [], [], [], []
    for i in np.flatnonzero(np.isin(trials.object_index, objects)):
        trace = trials.trace(int(i))
        s = trials.sensed(int(i), tactile, rng)
        starts = window_starts(trace.n_samples, release)
        labels = window_slip_labels(trace, hand, SLIP_LAG_SAMPLES)[starts]
        xb.append(binary_windows(s.counts, starts))
        xr.append(raw_windows(s.counts, starts))
        ys.append(labels)
        idx.append(np.full(len(starts), i))
        ends.append(starts + SLIP_LAG_SAMPLES)
    return (
        np.concatenate(xb),
        np.concatenate(xr),
        np.concatenate(ys).astype(np.float64),
        np.concatenate(idx),
        np.concatenate(ends),
    )


def detection_delays(
    trials: TraceBank,
    output: np.ndarray,
    trial: np.ndarray,
    end: np.ndarray,
    hand: GraspHandConfig,
) -> dict[str, Any]:
    """Detection delay (ms) on slipping test trials: from the slip onset (the first
    instant the object has fallen ``window_slip_threshold_m`` since release,
    interpolated between samples) to the end of the first window the detector
    flags (output > 0.5)."""
    release = trials.release
    threshold = hand.window_slip_threshold_m
    delays = []
    slipping = 0
    for i in np.unique(trial):
        trace = trials.trace(int(i))
        if not trial_slipped(trace, hand):
            continue
        slipping += 1
        fall = trace.object_m[release, 2] - trace.object_m[:, 2]
        k = int(np.argmax(fall > threshold))
        if k == 0:
            continue
        f0, f1 = fall[k - 1], fall[k]
        onset = (k - 1 + (threshold - f0) / (f1 - f0)) * SAMPLE_PERIOD_S
        mine = (trial == i) & (output > 0.5) & (end >= release)
        if mine.any():
            delays.append((end[mine].min() * SAMPLE_PERIOD_S - onset) * 1000.0)
    return {
        "median_ms": float(np.median(delays)) if delays else None,
        "detected": float(len(delays) / slipping) if slipping else None,
        "trials": slipping,
    }


@dataclasses.dataclass
class WindowStage:
    """The two window detectors and their results."""

    binary: SlipMLP
    raw: SlipMLP
    results: dict[str, Any]


def compare_window_detectors(
    data: GraspData,
    config: GraspStudyConfig,
    hand: GraspHandConfig,
    tactile: TactileConfig,
    slip: SlipNetConfig,
) -> WindowStage:
    """Train the 2-level and the raw window detectors; test them on the test objects."""
    xb, xr, y, _, _ = slip_windows(
        data.trials, np.arange(N_TRAIN), hand, tactile, stream_rng(config.seed, 3, 2)
    )
    wxb, wxr, wy, widx, wend = slip_windows(
        data.trials, np.arange(N_TRAIN, len(OBJECTS)), hand, tactile, stream_rng(config.seed, 3, 3)
    )
    wpat, wlab, _ = majority_patterns(xb, y)
    gen = torch.Generator().manual_seed(config.seed + 22)
    binary = SlipMLP(6, slip.hidden, generator=gen, init_range=slip.init_range)
    binary_run = train_backprop(binary, torch.as_tensor(wpat), torch.as_tensor(wlab), slip)
    gen = torch.Generator().manual_seed(config.seed + 31)
    raw = SlipMLP(xr.shape[1], RAW_HIDDEN, generator=gen, init_range=0.3)
    train_adam(raw, torch.as_tensor(xr), torch.as_tensor(y), epochs=config.raw_epochs)
    with torch.no_grad():
        b_test = binary(torch.as_tensor(wxb)).numpy()
        r_test = raw(torch.as_tensor(wxr)).numpy()
    w_slip = wy > 0.5
    d_bin = detection_delays(data.trials, b_test, widx, wend, hand)
    d_raw = detection_delays(data.trials, r_test, widx, wend, hand)
    results = {
        "window_train_windows": len(y),
        "window_test_windows": len(wy),
        "window_test_slip_fraction": float(wy.mean()),
        "binary_window_converged_epoch": binary_run.converged_epoch,
        "binary_window_slip_accuracy": float(np.mean((b_test > 0.5) == w_slip)),
        "raw_slip_accuracy": float(np.mean((r_test > 0.5) == w_slip)),
        "raw_slip_mean_output_with_slip": float(r_test[w_slip].mean()) if w_slip.any() else None,
        "raw_slip_mean_output_without_slip": float(r_test[~w_slip].mean())
        if (~w_slip).any()
        else None,
        "slip_detection_delay_ms": d_bin["median_ms"],
        "slip_detected_fraction": d_bin["detected"],
        "raw_slip_detection_delay_ms": d_raw["median_ms"],
        "raw_slip_detected_fraction": d_raw["detected"],
        "slip_test_trials_slipping": d_bin["trials"],
    }
    return WindowStage(binary, raw, results)
