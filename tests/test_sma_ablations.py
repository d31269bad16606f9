"""SMA study phases of issue 17 parts 2 and 4: the ablations (each configuration through
training, Fig. 11 at 20 C and the drift; their flat results.json keys) and the sensors
phase (exact, noisy and delayed angles; fixed onset lags beside the derived one)."""

import numpy as np
import pytest

from neuromanip.control.baselines import PIDConfig
from neuromanip.control.pwm.config import PWMConfig
from neuromanip.sim.sma.hand import HandConfig
from neuromanip.studies.sma.ablations import ABLATIONS, ablations, flat_ablation_keys
from neuromanip.studies.sma.bench import Bench
from neuromanip.studies.sma.config import SMAStudyConfig
from neuromanip.studies.sma.sensors import ONSET_LAGS, delayed_noisy, flat_sensor_keys, sensors

TINY = SMAStudyConfig(
    step_s=0.5,
    rest_s=0.5,
    train_trials=1,
    train_hands=1,
    fig11_trials=1,
    fig11_hands=1,
    retune_max_trials=1,
    drift_trials=1,
    prior_off_max_trials=2,
    ablation_timing_hidden=2,
)


@pytest.fixture(scope="module")
def bench(tmp_path_factory: pytest.TempPathFactory) -> Bench:
    return Bench(TINY, PWMConfig(), PIDConfig(), HandConfig(), tmp_path_factory.mktemp("abl"))


def test_every_ablation_runs_the_same_protocol_and_writes_flat_keys(bench: Bench) -> None:
    block = ablations(bench)
    assert list(block) == list(ABLATIONS)
    assert block["multilayer"]["changes"] == {"timing_hidden": 2}
    assert block["prior_off"]["changes"] == {"physical_prior": False}
    for row in block.values():
        assert row["fig11_min_error_deg"] <= row["fig11_max_error_deg"]
        assert row["fig11_max_abs_error_deg"] == max(
            -row["fig11_min_error_deg"], row["fig11_max_error_deg"]
        )
        curve = row["train_max_abs_error_deg_per_trial"]
        first = next((i + 1 for i, c in enumerate(curve) if c <= TINY.band_deg), None)
        assert row["staircases_to_band"] == first
    # the prior-off ablation stops at the band or at prior_off_max_trials
    assert block["prior_off"]["staircases_run"] in (block["prior_off"]["staircases_to_band"], 2)
    flat = flat_ablation_keys(block)
    assert flat["prior_off_staircases_to_1deg"] == block["prior_off"]["staircases_to_band"]
    assert flat["prior_off_staircases_run"] == block["prior_off"]["staircases_run"]
    assert flat["prior_off_best_staircase_max_abs_error_deg"] == min(
        block["prior_off"]["train_max_abs_error_deg_per_trial"]
    )
    for name in ABLATIONS:
        assert (
            flat[f"ablation_{name}_max_abs_error_deg_20c"]
            == (block[name]["fig11_max_abs_error_deg"])
        )
        assert (
            flat[f"ablation_{name}_drift_max_abs_error_deg"]
            == (block[name]["drift_max_abs_error_deg"])
        )


def test_the_delayed_noisy_sensor_is_exact_and_seeded() -> None:
    angles = [np.full((1, 2), float(k)) for k in range(5)]
    late = delayed_noisy(0.0, 0.04, seed=0)
    seen = [late(a, 0.02 * k) for k, a in enumerate(angles)]
    # two 20 ms readings late; the first reading until then
    assert [float(s[0, 0]) for s in seen] == [0.0, 0.0, 0.0, 1.0, 2.0]
    a, b = delayed_noisy(0.2, 0.0, seed=3), delayed_noisy(0.2, 0.0, seed=3)
    x, y = a(angles[1], 0.0), b(angles[1], 0.0)
    np.testing.assert_array_equal(x, y)
    assert 0 < float(np.abs(x - 1.0).max()) < np.radians(1.0)


def test_sensors_phase_rows_and_keys(bench: Bench) -> None:
    block = sensors(bench)
    assert block["sensor_setting"]["reading_median_ticks"] == 3
    assert block["sensor_noisy_delayed"]["delay_s"] == TINY.sensor_delay_s
    assert block["sensor_noisy"]["noise_deg"] == TINY.sensor_noise_deg
    flat = flat_sensor_keys(block)
    names = ["sensor_exact", "sensor_noisy", "sensor_noisy_delayed", "onset_lag_derived"]
    names += [f"onset_lag_fixed_{lag:g}".replace(".", "p") for lag in ONSET_LAGS if lag]
    names.append("onset_lag_fixed_0")
    assert sorted(flat) == sorted(f"{n}_max_abs_error_deg_20c" for n in names)
