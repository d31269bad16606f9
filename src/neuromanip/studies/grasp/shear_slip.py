"""Stage 3c of the grasp study: the slip network on rows of sensors across the slip
direction (section 2.2, "multiple rows of pressure sensors perpendicular to the
direction of slip"; the rows are ``neuromanip.sim.grasp.shear``).

The seed's network is kept: six inputs (the three rows' 2-level readings at release and
2 samples = 0.28 s later, each row read as the largest of the three fingers' rows at
that height), 6–6–6–1 sigmoid units, batch back-propagation with η = 1.01 to SSE 0.006
(``nets.slip_mlp``). It is trained on the training objects' trials themselves, one
example per grasp trial, labelled by the trial's slip (the object's fall, "visual
feedback"); it is tested on the test objects' trials. Back-propagation runs on the
distinct input patterns, each with its trials' mean label (S(x) is "the probability of
slip existence"): the pattern-wise targets have the same minimiser as the SSE on the
trials, and the gradient summed over at most 64 patterns keeps η = 1.01 stable (summed
over the 192–640 trials themselves it saturates the outputs: measured, SSE stuck at the
slip count).

Reported beside it: the ambiguity of the inputs (the fraction of trials whose pattern
occurs more often with the other label: the errors no detector of these inputs can
avoid), with the rows and with one reading per finger (the seed's layout before), and
the least SSE any detector of the rows' inputs can reach on the training trials (each
pattern answered with its trials' mean label).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch

from neuromanip.nets.slip_mlp import SlipMLP, SlipNetConfig, train_backprop
from neuromanip.sim.grasp.hand import GraspHandConfig, trial_slipped, window_slip_labels
from neuromanip.sim.grasp.shear import finger_forces_n, row_loads_n
from neuromanip.sim.grasp.tactile import (
    MAX_PAD_SPAN_M,
    SLIP_LAG_SAMPLES,
    TactileConfig,
    force_counts,
    six_levels,
    two_levels,
)
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.data import (
    N_TRAIN,
    OBJECTS,
    GraspData,
    TraceBank,
    stream_rng,
    trial_inputs,
)
from neuromanip.studies.grasp.slip import mean_where


def shear_inputs(row_counts: np.ndarray) -> np.ndarray:
    """The six inputs from the rows' 7-bit counts at the two time steps, shape
    (..., 2, fingers, rows) → (..., 2 · rows): each row's 2-level reading (128 → 6 → 2
    levels), the largest over the fingers, first time step then second."""
    levels = two_levels(six_levels(row_counts)).max(axis=-2)
    return levels.reshape(*levels.shape[:-2], -1).astype(np.float64)


def ambiguous_fraction(x: np.ndarray, y: np.ndarray) -> float:
    """Fraction of the trials whose input pattern occurs more often with the other label
    (ties: half of them): the errors any detector of these inputs must make."""
    _, inverse, counts = np.unique(x, axis=0, return_inverse=True, return_counts=True)
    slips = np.bincount(inverse.reshape(-1), weights=(y > 0.5).astype(np.float64))
    return float(np.minimum(slips, counts - slips).sum() / len(y))


def shared_pattern_fraction(x: np.ndarray, y: np.ndarray) -> float:
    """Fraction of the trials whose input pattern also occurs with the other label (all
    of a mixed pattern's trials, the majority included)."""
    _, inverse, counts = np.unique(x, axis=0, return_inverse=True, return_counts=True)
    slips = np.bincount(inverse.reshape(-1), weights=(y > 0.5).astype(np.float64))
    mixed = (slips > 0) & (slips < counts)
    return float(counts[mixed].sum() / len(y))


def mean_label_patterns(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct input rows of ``x``, each with the mean label of its trials: the slip
    probability S(x) of the seed (section 2, "the probability of slip existence")."""
    patterns, inverse, counts = np.unique(x, axis=0, return_inverse=True, return_counts=True)
    slips = np.bincount(inverse.reshape(-1), weights=y.astype(np.float64))
    return patterns, slips / counts


def pattern_table(x: np.ndarray, y: np.ndarray) -> dict[str, list[int]]:
    """Each input pattern (as a bit string) with its trials' counts [no slip, slip]."""
    table: dict[str, list[int]] = {}
    for row, label in zip(x, y, strict=True):
        key = "".join(str(int(v)) for v in row)
        table.setdefault(key, [0, 0])[int(label > 0.5)] += 1
    return dict(sorted(table.items(), key=lambda kv: -sum(kv[1])))


def sse_floor(x: np.ndarray, y: np.ndarray) -> float:
    """The least SSE any detector of inputs ``x`` reaches on (x, y): each pattern answered
    with its trials' mean label, Σ_patterns n q (1 − q)."""
    _, inverse, counts = np.unique(x, axis=0, return_inverse=True, return_counts=True)
    slips = np.bincount(inverse.reshape(-1), weights=y.astype(np.float64))
    q = slips / counts
    return float((counts * q * (1.0 - q)).sum())


@dataclasses.dataclass
class ShearExamples:
    """One example per trial: the rows' inputs, the single-row (per-finger) inputs of the
    same readings' fingers, the trial's slip label and the label of the sensed interval
    (fall > ``window_slip_threshold_m`` between the two samples)."""

    rows: np.ndarray
    single_row: np.ndarray
    label: np.ndarray
    interval_label: np.ndarray
    interval_fall_m: np.ndarray


def shear_examples(
    trials: TraceBank,
    objects: np.ndarray,
    hand: GraspHandConfig,
    tactile: TactileConfig,
    rng: np.random.Generator | None,
) -> ShearExamples:
    """The examples of the trials of ``objects``, sensed with noise from ``rng``."""
    pair = [trials.release, trials.release + SLIP_LAG_SAMPLES]
    chosen = np.flatnonzero(np.isin(trials.object_index, objects))
    touch = trials.touch_n[chosen][:, pair]  # (n, 2, 36)
    height = trials.object_m[chosen][:, :, 2]
    fall = np.maximum(height[:, trials.release, None] - height[:, pair], 0.0)  # (n, 2)
    loads = row_loads_n(finger_forces_n(touch), fall, tactile)  # (n, 2, 3, rows)
    x_rows = shear_inputs(force_counts(loads, tactile, rng))
    x_single = trial_inputs(force_counts(touch, tactile, rng))
    label = np.array([float(trial_slipped(trials.trace(int(i)), hand)) for i in chosen])
    interval = np.array(
        [
            float(window_slip_labels(trials.trace(int(i)), hand, SLIP_LAG_SAMPLES)[pair[0]])
            for i in chosen
        ]
    )
    return ShearExamples(x_rows, x_single, label, interval, fall[:, 1])


SKIN_FRICTION = 0.8
"""Friction of every object in the catalogue (``ObjectSpec.friction``): the largest
traction-to-load ratio Q / N the skin can carry before the object slides."""

PITCH_SCAN_M: dict[str, float] = {
    "pitch_1.2mm_human_sa1": 0.0012,
    "pitch_2.5mm": 0.0025,
    "pitch_10mm": 0.010,
}
"""Row pitches measured beside the default: the spacing of a human fingertip's SA-I
afferents (70 per cm², Johansson and Vallbo 1979: 1.2 mm), half and twice an FSR 400."""


LATER_PAIRS_SAMPLES: tuple[int, ...] = (1, 2)
"""The two time steps taken this many samples after (release, release + 2): the object
has had longer to fall, at the cost of a later detection."""


def _sensed_rows(
    touch: np.ndarray, shift_m: np.ndarray, tactile: TactileConfig, seed: int, digits: int
) -> np.ndarray:
    loads = row_loads_n(finger_forces_n(touch, digits), shift_m, tactile)
    return shear_inputs(force_counts(loads, tactile, stream_rng(seed, 3, 6)))


def design_scan(
    trials: TraceBank,
    objects: np.ndarray,
    hand: GraspHandConfig,
    tactile: TactileConfig,
    seed: int,
) -> dict[str, float]:
    """The ambiguity of the training trials' inputs under other sensor designs (no
    training): other row pitches; rows on the thumb too; "rows_at_simulated_contact",
    the load left where MuJoCo's contact point stays (on the contact line);
    "pair_k_samples_after_release", the two time steps k samples later (where the trial
    is long enough); and "skin_moment", rows whose load does not ride with the object
    but is shifted by the skin's traction moment, Δ = h Q / N, at its friction limit
    μ h at the second sample (statics of a skin of thickness h: a traction Q at the
    surface moves the centre of pressure on the sensor plane by Q h / N; the bound is
    the same for slip and hold)."""
    pair = [trials.release, trials.release + SLIP_LAG_SAMPLES]
    chosen = np.flatnonzero(np.isin(trials.object_index, objects))
    touch = trials.touch_n[chosen][:, pair]
    height = trials.object_m[chosen][:, :, 2]
    fall = np.maximum(height[:, trials.release, None] - height[:, pair], 0.0)
    label = np.array([float(trial_slipped(trials.trace(int(i)), hand)) for i in chosen])
    out: dict[str, float] = {}
    for name, pitch in PITCH_SCAN_M.items():
        if pitch * tactile.shear_rows > MAX_PAD_SPAN_M:
            continue
        other = dataclasses.replace(tactile, shear_row_pitch_m=pitch)
        out[name] = ambiguous_fraction(_sensed_rows(touch, fall, other, seed, 3), label)
    out["rows_on_thumb_too"] = ambiguous_fraction(
        _sensed_rows(touch, fall, tactile, seed, 4), label
    )
    still = np.zeros_like(fall)
    out["rows_at_simulated_contact"] = ambiguous_fraction(
        _sensed_rows(touch, still, tactile, seed, 3), label
    )
    moment = np.zeros_like(fall)
    moment[:, 1] = SKIN_FRICTION * tactile.skin_thickness_m
    out["skin_moment"] = ambiguous_fraction(_sensed_rows(touch, moment, tactile, seed, 3), label)
    for later in LATER_PAIRS_SAMPLES:
        pair_later = [p + later for p in pair]
        if pair_later[-1] >= trials.touch_n.shape[1]:
            continue
        fall_later = np.maximum(height[:, trials.release, None] - height[:, pair_later], 0.0)
        touch_later = trials.touch_n[chosen][:, pair_later]
        out[f"pair_{later}_samples_after_release"] = ambiguous_fraction(
            _sensed_rows(touch_later, fall_later, tactile, seed, 3), label
        )
    return out


def ambiguity_causes(
    examples: ShearExamples, fall_m: np.ndarray, tactile: TactileConfig
) -> dict[str, float]:
    """Where the rows' irreducible errors lie, as fractions of the trials: the minority of
    the all-zero pattern (every row under the FSR's turn-on at both samples), and the
    slipping trials whose fall within the 0.28 s is under half a row pitch (their load
    cannot leave the row it started in)."""
    zero = examples.rows.sum(axis=1) == 0
    slips = float((examples.label[zero] > 0.5).sum())
    untouched = min(slips, float(zero.sum()) - slips) / len(examples.label)
    slow = (examples.label > 0.5) & (fall_m < tactile.shear_row_pitch_m / 2)
    return {
        "slip_ambiguity_untouched_rows": untouched,
        "slip_slow_slip_trial_fraction": float(slow.mean()),
    }


@dataclasses.dataclass
class ShearStage:
    """The rows' slip network and its results."""

    network: SlipMLP
    results: dict[str, Any]
    sse_history: list[float]


def train_shear_network(
    data: GraspData,
    config: GraspStudyConfig,
    hand: GraspHandConfig,
    tactile: TactileConfig,
    slip: SlipNetConfig,
) -> ShearStage:
    """Train the 6–6–6–1 network on the rows' inputs of the training trials (η, SSE target
    and epochs of ``slip``); test it on the test objects' trials."""
    train = shear_examples(
        data.trials, np.arange(N_TRAIN), hand, tactile, stream_rng(config.seed, 3, 4)
    )
    test = shear_examples(
        data.trials,
        np.arange(N_TRAIN, len(OBJECTS)),
        hand,
        tactile,
        stream_rng(config.seed, 3, 5),
    )
    gen = torch.Generator().manual_seed(config.seed + 23)
    net = SlipMLP(2 * tactile.shear_rows, slip.hidden, generator=gen, init_range=slip.init_range)
    patterns, targets = mean_label_patterns(train.rows, train.label)
    run_cfg = dataclasses.replace(slip, max_epochs=config.slip_max_epochs)
    history = train_backprop(net, torch.as_tensor(patterns), torch.as_tensor(targets), run_cfg)
    tx = torch.as_tensor(train.rows)
    # Beside it, the majority label of each pattern (the per-finger network's training
    # set): outputs pushed to 0 or 1, at the cost of the SSE on the trials.
    majority = SlipMLP(
        2 * tactile.shear_rows, slip.hidden, generator=gen, init_range=slip.init_range
    )
    train_backprop(
        majority,
        torch.as_tensor(patterns),
        torch.as_tensor((targets >= 0.5).astype(np.float64)),
        run_cfg,
    )
    with torch.no_grad():
        out_train = net(tx).numpy()
        out_test = net(torch.as_tensor(test.rows)).numpy()
        maj_train = majority(tx).numpy()
        maj_test = majority(torch.as_tensor(test.rows)).numpy()
    slipped = test.label > 0.5
    results: dict[str, Any] = {
        "slip_sse_training_trials": float(((out_train - train.label) ** 2).sum()),
        "slip_sse_training_trials_floor": sse_floor(train.rows, train.label),
        "slip_shear_converged_epoch": history.converged_epoch,
        "slip_mean_output_with_slip": mean_where(out_test, slipped),
        "slip_mean_output_without_slip": mean_where(out_test, ~slipped),
        "slip_shear_accuracy": float(np.mean((out_test > 0.5) == slipped)),
        "slip_sse_training_trials_majority_labels": float(((maj_train - train.label) ** 2).sum()),
        "slip_mean_output_with_slip_majority_labels": mean_where(maj_test, slipped),
        "slip_mean_output_without_slip_majority_labels": mean_where(maj_test, ~slipped),
        "slip_shear_train_trials": len(train.label),
        "slip_shear_test_trials": len(test.label),
        "slip_shear_train_patterns": len(patterns),
        "slip_ambiguous_trial_fraction": ambiguous_fraction(train.rows, train.label),
        "slip_ambiguous_trial_fraction_single_row": ambiguous_fraction(
            train.single_row, train.label
        ),
        "slip_shared_pattern_trial_fraction": shared_pattern_fraction(train.rows, train.label),
        "slip_shared_pattern_trial_fraction_single_row": shared_pattern_fraction(
            train.single_row, train.label
        ),
        "slip_ambiguous_trial_fraction_test": ambiguous_fraction(test.rows, test.label),
        "slip_ambiguous_trial_fraction_single_row_test": ambiguous_fraction(
            test.single_row, test.label
        ),
        # A second labelling measured beside it: the object's fall within the sensed
        # 0.28 s (> window_slip_threshold_m) instead of the trial's outcome.
        "slip_ambiguous_trial_fraction_interval_label": ambiguous_fraction(
            train.rows, train.interval_label
        ),
        "slip_ambiguous_trial_fraction_single_row_interval_label": ambiguous_fraction(
            train.single_row, train.interval_label
        ),
        **ambiguity_causes(train, train.interval_fall_m, tactile),
        "slip_shear_patterns": pattern_table(train.rows, train.label),
        "slip_shear_design_ambiguity": design_scan(
            data.trials, np.arange(N_TRAIN), hand, tactile, config.seed
        ),
    }
    return ShearStage(net, results, history.sse)
