"""The shear rows across the slip direction (sim.grasp.shear) and the slip network's
inputs made from them (studies.grasp.shear_slip): hand-computed load transfers between
rows, the inputs' ambiguity before and after, and bad input (fast)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import neuromanip.cli
from neuromanip.errors import UserError
from neuromanip.sim.grasp.hand import GraspHandConfig
from neuromanip.sim.grasp.shear import (
    finger_forces_n,
    flamant_fraction,
    row_edges_m,
    row_loads_n,
)
from neuromanip.sim.grasp.tactile import TactileConfig
from neuromanip.studies.grasp.data import TraceBank
from neuromanip.studies.grasp.shear_slip import (
    ambiguous_fraction,
    design_scan,
    mean_label_patterns,
    pattern_table,
    shared_pattern_fraction,
    shear_examples,
    shear_inputs,
    sse_floor,
)

TACTILE = TactileConfig()  # 3 rows, 5 mm apart, 1 mm skin


def test_rows_are_centred_on_the_contact_line() -> None:
    assert row_edges_m(TACTILE) * 1000 == pytest.approx([7.5, 2.5, -2.5, -7.5])


def test_flamant_fraction_by_hand() -> None:
    h = 0.001
    assert flamant_fraction(0.0, h) == 0.5
    # Φ(h) = ½ + (π/4 + ½) / π = ¾ + 1 / (2π)
    assert flamant_fraction(h, h) == pytest.approx(0.75 + 1 / (2 * math.pi), rel=1e-12)
    assert flamant_fraction(-1.0, h) == pytest.approx(0.0, abs=1e-9)
    assert flamant_fraction(1.0, h) == pytest.approx(1.0, abs=1e-9)


def test_load_moves_one_row_down_when_the_object_falls_one_pitch() -> None:
    # 1 N on one finger, 1 mm skin, rows [7.5, 2.5], [2.5, −2.5], [−2.5, −7.5] mm.
    # Held (no fall): the middle row bears 2 (atan 2.5 + 2.5 / 7.25) / π = 0.977286,
    # each neighbour (atan 7.5 + 7.5 / 57.25 − atan 2.5 − 2.5 / 7.25) / π = 0.010864.
    middle = 2 * (math.atan(2.5) + 2.5 / 7.25) / math.pi
    side = (math.atan(7.5) + 7.5 / 57.25 - math.atan(2.5) - 2.5 / 7.25) / math.pi
    held = row_loads_n(np.array([1.0]), np.array(0.0), TACTILE)[0]
    assert held == pytest.approx([side, middle, side], rel=1e-9)
    assert middle == pytest.approx(0.977286, abs=1e-6) and side == pytest.approx(0.010864, abs=1e-6)
    # Fallen 5 mm: the bottom row now sees what the middle row saw; the top row only
    # (atan 12.5 + 12.5 / 157.25 − atan 7.5 − 7.5 / 57.25) / π = 0.000385.
    top = (math.atan(12.5) + 12.5 / 157.25 - math.atan(7.5) - 7.5 / 57.25) / math.pi
    fallen = row_loads_n(np.array([1.0]), np.array(0.005), TACTILE)[0]
    assert fallen == pytest.approx([top, side, middle], rel=1e-9)
    assert top == pytest.approx(0.000385, abs=1e-6)
    # Loads scale with the finger's force; shapes (..., fingers, rows).
    two = row_loads_n(np.array([[2.0, 0.0, 1.0]]), np.array([0.0]), TACTILE)
    assert two.shape == (1, 3, 3)
    assert two[0, 0] == pytest.approx(2 * held) and two[0, 1].tolist() == [0.0, 0.0, 0.0]


def test_finger_forces_sum_each_fingers_taxels() -> None:
    touch = np.zeros((2, 36))
    touch[0, [0, 7]] = [0.5, 0.25]  # finger1
    touch[0, 12] = 1.0  # finger2
    touch[1, 24] = 3.0  # the thumb: only with digits=4
    assert finger_forces_n(touch).tolist() == [[0.75, 1.0, 0.0], [0.0, 0.0, 0.0]]
    assert finger_forces_n(touch, 4)[1].tolist() == [0.0, 0.0, 0.0, 3.0]


def test_shear_inputs_take_the_largest_row_over_the_fingers() -> None:
    counts = np.zeros((2, 3, 3), dtype=np.int64)  # (time, finger, row)
    counts[0, 1, 1] = 12  # finger2's middle row at release
    counts[1, 2, 2] = 1  # finger3's bottom row 0.28 s later
    counts[1, 0, 2] = 127
    assert shear_inputs(counts).tolist() == [0, 1, 0, 0, 0, 1]


def _bank(heights_m: list[list[float]], finger_n: float) -> TraceBank:
    """Trials with every finger pressing ``finger_n`` (one taxel each) and the object at
    the given heights; release at sample 1, the two time steps are samples 1 and 3."""
    n, samples = len(heights_m), len(heights_m[0])
    touch = np.zeros((n, samples, 36))
    touch[:, :, [3, 11, 19]] = finger_n
    obj = np.zeros((n, samples, 3))
    obj[:, :, 2] = heights_m
    return TraceBank(
        object_index=np.zeros(n, dtype=np.int64),
        action=np.zeros(n, dtype=np.int64),
        repeat=np.arange(n, dtype=np.int64),
        touch_n=touch,
        travel=np.zeros((n, samples, 4)),
        object_m=obj,
        compression_m=np.zeros((n, samples)),
        grip_n=np.zeros((n, samples)),
        release_sample=1,
    )


def test_rows_tell_a_slip_that_one_reading_per_finger_cannot() -> None:
    # Trial 0 falls 6 mm in the 0.28 s (a slip: > 5 mm by its end), trial 1 holds; both
    # press 1 N per finger, so one reading per finger is the same for both.
    bank = _bank([[0.0, 0.0, -0.0025, -0.006], [0.0, 0.0, 0.0, 0.0]], 1.0)
    ex = shear_examples(bank, np.array([0]), GraspHandConfig(), TACTILE, np.random.default_rng(0))
    assert ex.label.tolist() == [1.0, 0.0] and ex.interval_label.tolist() == [1.0, 0.0]
    assert ex.rows.tolist() == [[0, 1, 0, 0, 0, 1], [0, 1, 0, 0, 1, 0]]
    assert ex.single_row.tolist() == [[1] * 6, [1] * 6]
    assert ambiguous_fraction(ex.single_row, ex.label) == 0.5
    assert ambiguous_fraction(ex.rows, ex.label) == 0.0
    assert ex.interval_fall_m == pytest.approx([0.006, 0.0])


def test_light_grasps_leave_every_row_under_the_turn_on() -> None:
    # 0.09 N per finger is under the FSR's 0.1 N turn-on: no row reads, slip or not.
    bank = _bank([[0.0, 0.0, -0.0025, -0.006], [0.0, 0.0, 0.0, 0.0]], 0.09)
    ex = shear_examples(bank, np.array([0]), GraspHandConfig(), TACTILE, None)
    assert ex.rows.tolist() == [[0] * 6, [0] * 6]
    assert ambiguous_fraction(ex.rows, ex.label) == 0.5


def test_ambiguity_floor_and_mean_labels_by_hand() -> None:
    x = np.array([[1.0], [1.0], [1.0], [0.0]])
    y = np.array([0.0, 0.0, 1.0, 1.0])
    assert ambiguous_fraction(x, y) == 0.25  # pattern 1: two holds, one slip
    assert shared_pattern_fraction(x, y) == 0.75  # all three trials of pattern 1
    assert sse_floor(x, y) == pytest.approx(3 * (1 / 3) * (2 / 3))  # n q (1 − q)
    patterns, targets = mean_label_patterns(x, y)
    assert patterns.tolist() == [[0.0], [1.0]] and targets == pytest.approx([1.0, 1 / 3])
    assert pattern_table(x, y) == {"1": [2, 1], "0": [0, 1]}


def test_rows_that_do_not_fit_the_pad_are_refused_naming_the_option(tmp_path: Path) -> None:
    with pytest.raises(UserError, match=r"shear_rows=7 × shear_row_pitch_m=0.005"):
        TactileConfig(shear_rows=7)
    with pytest.raises(UserError, match="shear_row_pitch_m"):
        TactileConfig(shear_row_pitch_m=0.0)
    result = CliRunner().invoke(
        neuromanip.cli.app,
        ["grasp", "--out", str(tmp_path / "r"), "--set", "shear_row_pitch_m=0.02", "--quiet"],
    )
    assert result.exit_code == 2 and "shear_row_pitch_m" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not (tmp_path / "r").exists()


def test_designs_whose_load_does_not_ride_with_the_object_cannot_tell_them() -> None:
    # The slip and the hold of the test above: rows left at the simulated contact point,
    # or shifted by the skin's friction moment alone (μ h, the same for both), give both
    # trials one pattern; the pair one sample later still tells them.
    bank = _bank([[0.0, 0.0, -0.0025, -0.006, -0.010], [0.0] * 5], 1.0)
    scan = design_scan(bank, np.array([0]), GraspHandConfig(), TACTILE, seed=0)
    assert scan["rows_at_simulated_contact"] == 0.5 and scan["skin_moment"] == 0.5
    assert scan["pair_1_samples_after_release"] == 0.0
    assert "pair_2_samples_after_release" not in scan  # the trial is too short for it
    assert set(scan) >= {"pitch_1.2mm_human_sa1", "pitch_2.5mm", "rows_on_thumb_too"}
