"""SMA wire: datasheet validation (Flexinol), Liang–Rogers hysteresis, exact heat balance."""

import math

import numpy as np
import pytest

from neuromanip.config import with_overrides
from neuromanip.errors import UserError
from neuromanip.sim.sma.wire import (
    FLEXINOL_SIZES,
    SMAWireBank,
    WireConfig,
    contraction_time_s,
    flexinol,
    relaxation_time_s,
)

SIZES = tuple(FLEXINOL_SIZES)


def test_default_wire_is_flexinol_0006_ht() -> None:
    assert WireConfig() == flexinol("0.006in", "HT")
    cfg = WireConfig()
    # 0.41 A through 0.2 m of 55 ohm/m wire
    assert cfg.voltage_v == pytest.approx(0.41 * 55.0 * 0.2)
    assert cfg.resistance_austenite_ohm == pytest.approx(11.0)


@pytest.mark.parametrize("size", SIZES)
def test_flexinol_table_agrees_with_resistivity_and_172_mpa(size: str) -> None:
    row = FLEXINOL_SIZES[size]
    area = math.pi * row.diameter_m**2 / 4
    # austenite resistivity "approx." 100 µΩ cm = 1e-6 Ω m (Dynalloy F1140): within 7 %
    assert row.resistance_ohm_per_m == pytest.approx(1e-6 / area, rel=0.07)
    # "maximum pull force" is 172 MPa times the cross-section
    assert row.pull_force_n == pytest.approx(172e6 * area, rel=0.03)


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("alloy", ["LT", "HT"])
def test_contraction_time_at_rated_current_is_about_one_second(size: str, alloy: str) -> None:
    # Datasheet: the rated current gives "approximately 1 second" contractions. Model,
    # from 20 C under 172 MPa until 3.5 % of the 4 % stroke is recovered: 0.74-1.46 s.
    # Tolerance: +-50 % (the datasheet notes its times vary with air currents and mounting).
    t = contraction_time_s(flexinol(size, alloy))  # type: ignore[arg-type]
    assert 0.5 <= t <= 1.5, t


@pytest.mark.parametrize("size", SIZES)
def test_ht_relaxation_time_matches_datasheet(size: str) -> None:
    # h is calibrated per size on the HT cooling time; this guards the calibration (5 %).
    row = FLEXINOL_SIZES[size]
    t = relaxation_time_s(flexinol(size, "HT"))  # type: ignore[arg-type]
    assert t == pytest.approx(row.cooling_time_ht_s, rel=0.05)


@pytest.mark.parametrize("size", ["0.004in", "0.006in", "0.010in"])
def test_lt_relaxation_time_is_predicted_within_50_percent(size: str) -> None:
    # An out-of-sample check: the same h predicts the LT wire's relaxation. The model is
    # 33-45 % slower than the datasheet (LT's M_f = 42 C is close to ambient, so the
    # lumped convection law makes the last part of the re-transformation slow).
    row = FLEXINOL_SIZES[size]
    t = relaxation_time_s(flexinol(size, "LT"))  # type: ignore[arg-type]
    assert row.cooling_time_lt_s <= t <= 1.5 * row.cooling_time_lt_s, t


def test_thermal_step_response_is_the_exact_explicit_euler_solution() -> None:
    # Below A_s nothing transforms: T_k = T_ss − (T_ss − T_0)(1 − dt/τ)^k, exactly.
    cfg = WireConfig()
    wire = SMAWireBank(cfg, 1, ambient_c=20.0)
    duty = 0.1
    power = duty * cfg.voltage_v**2 / (cfg.resistance_austenite_ohm * 0.8)  # martensite R
    t_ss = 20.0 + power / cfg.conductance_w_k
    assert t_ss < cfg.austenite_start_c - (172 - 0) / 13.8  # stays cold even at zero stress
    temps = []
    for _ in range(3000):
        wire.step(duty, 20.0, 0.0)
        temps.append(float(wire.temperature_c[0]))
    k = np.arange(1, 3001)
    expected = t_ss - (t_ss - 20.0) * (1.0 - cfg.dt_s / cfg.time_constant_s) ** k
    np.testing.assert_allclose(temps, expected, rtol=0, atol=1e-9)
    assert float(wire.martensite_fraction[0]) == 1.0


def test_heat_balance_is_exact_with_latent_heat() -> None:
    # Joule energy in − convection out = sensible heat + latent heat, to rounding.
    cfg = WireConfig()
    rng = np.random.default_rng(0)
    wire = SMAWireBank(cfg, 5, ambient_c=20.0)
    t0, xi0 = wire.temperature_c.copy(), wire.martensite_fraction.copy()
    joule = np.zeros(5)
    convected = np.zeros(5)
    for _ in range(4000):
        duty = rng.uniform(0.0, 1.0, size=5)
        ambient = rng.uniform(15.0, 35.0)
        convected += cfg.conductance_w_k * (wire.temperature_c - ambient) * cfg.dt_s
        wire.step(duty, ambient, rng.uniform(50.0, 200.0, size=5))
        joule += wire.power_w * cfg.dt_s
    stored = cfg.heat_capacity_j_k * (wire.temperature_c - t0) - cfg.latent_heat_j * (
        wire.martensite_fraction - xi0
    )
    np.testing.assert_allclose(stored, joule - convected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(wire.energy_j, joule, rtol=1e-12)
    assert np.all(wire.martensite_fraction < 0.99)  # the phase did change


def _ramp(
    wire: SMAWireBank, start_c: float, stop_c: float, rate_c_s: float, stress_mpa: float = 172.0
) -> np.ndarray:
    """Drive the wire by a linear ambient ramp from start to stop (duty 0); (T, ξ) rows."""
    dt = wire.config.dt_s
    n = round(abs(stop_c - start_c) / rate_c_s / dt)
    rows = []
    for k in range(1, n + 1):
        wire.step(0.0, start_c + (stop_c - start_c) * k / n, stress_mpa)
        rows.append((float(wire.temperature_c[0]), float(wire.martensite_fraction[0])))
    return np.array(rows)


def _slow_wire() -> SMAWireBank:
    # 10 ms steps and a slow ambient ramp: the wire follows quasi-statically
    return SMAWireBank(with_overrides(WireConfig(), dt_s=0.01), 1, ambient_c=20.0)


def _lr_heating(
    temp_c: np.ndarray, xi_m: float, a_s: float = 88.0, a_f: float = 98.0
) -> np.ndarray:
    u = np.clip((temp_c - a_s) / (a_f - a_s), 0.0, 1.0)
    return xi_m / 2 * (1 + np.cos(np.pi * u))


def _lr_cooling(
    temp_c: np.ndarray, xi_a: float, m_f: float = 62.0, m_s: float = 72.0
) -> np.ndarray:
    u = np.clip((temp_c - m_f) / (m_s - m_f), 0.0, 1.0)
    return (1 - xi_a) / 2 * np.cos(np.pi * u) + (1 + xi_a) / 2


def test_major_loop_follows_liang_rogers_and_paths_differ() -> None:
    wire = _slow_wire()
    up = _ramp(wire, 20.0, 130.0, 2.0)
    down = _ramp(wire, 130.0, 20.0, 2.0)
    # at 172 MPa the datasheet temperatures hold unshifted: A_s 88, A_f 98, M_s 72, M_f 62
    np.testing.assert_allclose(up[:, 1], _lr_heating(up[:, 0], 1.0), atol=1e-3)
    np.testing.assert_allclose(down[:, 1], _lr_cooling(down[:, 0], 0.0), atol=1e-3)
    # hysteresis: the same temperature, different phase depending on direction
    for temp in (75.0, 80.0, 85.0):
        xi_up = np.interp(temp, up[:, 0], up[:, 1])
        xi_down = np.interp(temp, down[::-1, 0], down[::-1, 1])
        assert xi_up == pytest.approx(1.0) and xi_down == pytest.approx(0.0)
    assert wire.martensite_fraction[0] == 1.0
    assert wire.recovered_strain[0] == 0.0


def test_stress_shifts_the_transformation_temperatures_by_sigma_over_c() -> None:
    # At 172 − 138 MPa the heating band moves down by 138/13.8 = 10 C (C_A = 13.8 MPa/C).
    wire = _slow_wire()
    up = _ramp(wire, 20.0, 130.0, 2.0, stress_mpa=34.0)
    np.testing.assert_allclose(up[:, 1], _lr_heating(up[:, 0], 1.0, 78.0, 88.0), atol=1e-3)


def _thermostat_wire() -> SMAWireBank:
    # h = 2e4 W/(m^2 K): τ = 10 ms, so the wire temperature follows the ambient closely
    cfg = with_overrides(WireConfig(), heat_transfer_w_m2k=2e4)
    return SMAWireBank(cfg, 1, ambient_c=20.0)


def _go(wire: SMAWireBank, start_c: float, stop_c: float, hold_steps: int = 500) -> np.ndarray:
    """Ramp the ambient at 10 C/s from start to stop, then hold it; (T, ξ) rows."""
    rows = [_ramp(wire, start_c, stop_c, 10.0)]
    for _ in range(hold_steps):
        wire.step(0.0, stop_c)
        rows.append(np.array([[wire.temperature_c[0], wire.martensite_fraction[0]]]))
    return np.concatenate(rows)


def test_reversal_inside_the_band_is_continuous_and_scales_the_branch() -> None:
    wire = _thermostat_wire()
    up = _go(wire, 20.0, 93.0)
    xi_a = float(wire.martensite_fraction[0])
    assert xi_a == pytest.approx(float(_lr_heating(np.array(93.0), 1.0)), abs=1e-4)
    down = _go(wire, 93.0, 20.0)
    path = np.concatenate([up[:, 1], down[:, 1]])
    assert np.max(np.abs(np.diff(path))) < 0.01  # no jump at the reversal
    # cooling from ξ_A: Liang–Rogers' cooling branch with ξ_A, reaching full martensite
    np.testing.assert_allclose(down[:, 1], _lr_cooling(down[:, 0], xi_a), atol=1e-3)
    assert wire.martensite_fraction[0] == 1.0
    # and heating again from inside the cooling band (reversal at 67 C, ξ between)
    _go(wire, 20.0, 93.0)
    _go(wire, 93.0, 67.0)
    xi_m = float(wire.martensite_fraction[0])
    assert xi_a < xi_m < 1.0
    up2 = _go(wire, 67.0, 110.0)
    np.testing.assert_allclose(up2[:, 1], _lr_heating(up2[:, 0], xi_m), atol=1e-3)
    assert np.max(np.abs(np.diff(up2[:, 1]))) < 0.01


def test_return_point_memory_no_ratcheting() -> None:
    # Heat into the band, cool by 8 C (above M_s: nothing transforms), reheat to the same
    # temperature: ξ is back where it was, cycle after cycle. (A model that re-anchored the
    # heating branch at every reversal would lose ~35 % of ξ per cycle here.)
    wire = _thermostat_wire()
    _go(wire, 20.0, 92.0)
    xi_ref = float(wire.martensite_fraction[0])
    for _ in range(3):
        _go(wire, 92.0, 84.0)
        assert float(wire.martensite_fraction[0]) == pytest.approx(xi_ref, abs=1e-4)
        _go(wire, 84.0, 92.0)
        assert float(wire.martensite_fraction[0]) == pytest.approx(xi_ref, abs=1e-4)


def test_ambient_change_shifts_the_steady_state() -> None:
    cfg = WireConfig()
    wire = SMAWireBank(cfg, 2, ambient_c=15.0)
    duty = np.array([0.2, 0.42])  # cold wire / wire in its transformation band

    def settle(ambient: float) -> tuple[np.ndarray, np.ndarray]:
        for _ in range(15000):
            wire.step(duty, ambient, 100.0)
        return wire.temperature_c.copy(), wire.martensite_fraction.copy()

    t15, xi15 = settle(15.0)
    t35, xi35 = settle(35.0)  # the ambient changes mid-run
    # the cold wire: T_ss = T_amb + D V^2 / (R_M h A_s), shifted by exactly 20 C
    t_ss = 15.0 + 0.2 * cfg.voltage_v**2 / (0.8 * cfg.resistance_austenite_ohm) / (
        cfg.conductance_w_k
    )
    assert xi15[0] == xi35[0] == 1.0
    assert t15[0] == pytest.approx(t_ss, abs=0.01)  # 15 s = 8.6 time constants
    assert t35[0] - t15[0] == pytest.approx(20.0, abs=0.01)
    # the wire in its band: warmer ambient, more austenite, hotter
    assert xi35[1] < xi15[1] - 0.1
    assert t35[1] > t15[1]


def test_full_heating_recovers_the_full_four_percent() -> None:
    wire = SMAWireBank(WireConfig(), 1)
    for _ in range(3000):
        wire.step(1.0, 20.0)
    assert wire.martensite_fraction[0] == 0.0
    assert wire.recovered_strain[0] == pytest.approx(0.04)
    assert wire.resistance_ohm[0] == pytest.approx(11.0)
    assert wire.modulus_pa[0] == pytest.approx(75e9)


def test_vectorised_bank_equals_single_wires() -> None:
    rng = np.random.default_rng(1)
    duty = rng.uniform(0.0, 1.0, size=(3, 4))
    stress = rng.uniform(50.0, 200.0, size=(3, 4))
    bank = SMAWireBank(WireConfig(), (3, 4))
    singles = [SMAWireBank(WireConfig(), 1) for _ in range(12)]
    for _ in range(1500):
        bank.step(duty, 25.0, stress)
        for i, w in enumerate(singles):
            w.step(duty.flat[i], 25.0, stress.flat[i])
    got = np.array([w.temperature_c[0] for w in singles]).reshape(3, 4)
    np.testing.assert_array_equal(bank.temperature_c, got)


def test_state_round_trip_continues_identically() -> None:
    a = SMAWireBank(WireConfig(), 3)
    for _ in range(900):
        a.step(0.8, 20.0, 120.0)
    b = SMAWireBank(WireConfig(), 3)
    b.set_state(a.get_state())
    for _ in range(700):
        a.step(0.1, 30.0, 100.0)
        b.step(0.1, 30.0, 100.0)
    for key, value in a.get_state().items():
        np.testing.assert_array_equal(value, b.get_state()[key], err_msg=key)


@pytest.mark.parametrize("duty", [1.2, -0.1, float("nan")])
def test_duty_outside_zero_one_is_refused(duty: float) -> None:
    wire = SMAWireBank(WireConfig(), 2)
    with pytest.raises(UserError, match="duty"):
        wire.step(duty, 20.0)
    with pytest.raises(UserError, match="duty"):
        wire.step(np.array([0.5, duty]), 20.0)


def test_nan_temperature_and_bad_config_are_refused() -> None:
    wire = SMAWireBank(WireConfig(), 1)
    with pytest.raises(UserError, match="ambient_c"):
        wire.step(0.5, float("nan"))
    with pytest.raises(UserError, match="ambient_c"):
        wire.reset(ambient_c=np.array([float("nan")]))
    with pytest.raises(UserError, match="austenite_start_c"):
        WireConfig(austenite_start_c=99.0)
    with pytest.raises(UserError, match="martensite_finish_c"):
        WireConfig(martensite_finish_c=80.0)
    with pytest.raises(UserError, match="size"):
        flexinol("0.007in")  # type: ignore[arg-type]
    with pytest.raises(UserError, match="valid options"):
        flexinol("0.006in", "HT", colour="red")
