"""The numeric core of the SMA wire model: scalar kernels of one wire, compiled by numba
(``neuromanip.sim.jit``; without numba the same functions run as plain Python, with the
same results), looped over every wire of a bank or a hand.

Model (one lumped node per wire; the step is a scalar kernel, ``wire_step``, compiled by numba
and looped over every wire of a bank or a hand)
    Heat balance, with ξ the martensite fraction (1 = cold, stretched; 0 = hot, contracted):

        m c_p dT/dt = D V² / R(ξ) − h A_s (T − T_amb) + m Δh dξ/dt

    * Joule heating from the PWM duty D (0–1) at supply voltage V: the PWM period is far
      shorter than the thermal time constant (~1 s), so the mean power D V²/R is used.
      R(ξ) mixes the austenite and martensite resistivities (Dynalloy: 100 and 80 µΩ cm).
    * Convective cooling h A_s (T − T_amb) to an ambient that may change at every step.
    * Latent heat: the martensite → austenite change (ξ falls, on heating) absorbs Δh per
      kg, the reverse releases it.

    Phase kinetics: the Liang–Rogers cosine law with stress-shifted transformation
    temperatures, T_eff = T − (σ − σ_ref)/C (C_A on heating, C_M on cooling), where σ_ref is
    the stress at which the datasheet temperatures were measured (Dynalloy: 172 MPa):

        heating  ξ = ξ_M / 2 · [1 + cos(π (T_eff − A_s)/(A_f − A_s))],   A_s ≤ T_eff ≤ A_f
        cooling  ξ = (1 − ξ_A)/2 · cos(π (T_eff − M_f)/(M_s − M_f)) + (1 + ξ_A)/2

    Hysteresis on reversal (minor loops): each branch is scaled to pass through the point
    where the opposite transformation last moved ξ (its anchor), so ξ is continuous when the
    temperature turns back inside a transformation band, a temperature excursion that
    transforms nothing leaves the anchors alone (return-point memory, no ratcheting), and
    ξ only falls on the heating branch and only rises on the cooling branch. Starting from
    full martensite below A_s (or full austenite above M_s) the branches are exactly
    Liang–Rogers' with ξ_M (ξ_A) the fraction at the start of heating (cooling).

    Strain recovery: the wire recovers ε_L (1 − ξ) of its length (ε_L ≈ 4 % usable,
    Dynalloy); the stiffness mixes the two moduli linearly in ξ (Brinson 1993). The wire
    model takes the stress as an input: whatever the wire pulls on (``sim.sma.hand``) computes it.

Integration (explicit heat flows, implicit latent heat, exact energy), ``dt_s`` = 1 ms
    1. Q = D V²/R(ξ) − h A_s (T − T_amb) from the current state.
    2. Predictor with the apparent heat capacity of the branch being followed,
       C_eff = m c_p + m Δh |dξ/dT|: T* = T + Q dt / C_eff (the latent heat is ~29 K of
       sensible heat packed into a 10 K band, so an explicit latent term would oscillate).
    3. ξ* from the hysteresis rule at T*.
    4. One Newton step on the implicit balance m c_p (T' − T) − m Δh (ξ(T') − ξ) = Q dt along
       the branch that moved, and ξ_new on that branch's tangent.
    5. Corrector: T_new = T + (Q dt + m Δh (ξ_new − ξ)) / (m c_p): the energy balance holds
       exactly for the ξ reached (tests/test_sma_wire.py checks it to 1e-9).
    ξ then lies within ~5e-6 of the Liang–Rogers curve at T_new at 1 ms steps (4e-5 at
    10 ms). The thermal time constant m c_p/(h A_s) is 1.74 s for the default wire, so
    1 ms is far inside the explicit stability limit (dt < 2 τ).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.jit import njit
from neuromanip.sim.sma.datasheet import WireConfig

FloatArray = NDArray[np.float64]

TINY = 1e-300  # guards the branch scaling against an anchor on a flat end of a branch
EVENT = 1e-12  # smallest change of ξ that counts as a transformation (re-anchors a branch)


class WireConstants(NamedTuple):
    """The step's constants of one wire configuration (plain floats: the JIT kernels read
    them as a tuple)."""

    dt: float  # integration step (s)
    heat_cap: float  # m c_p (J/K)
    latent: float  # m Δh (J)
    conductance: float  # h A_s (W/K)
    v2: float  # supply voltage squared (V²)
    r_hot: float  # austenite resistance (Ω)
    r_hot_drop: float  # R_A (1 − R_M/R_A) (Ω)
    inv_ca: float  # 1/C_A (C/MPa)
    inv_cm: float  # 1/C_M (C/MPa)
    as_ref: float  # A_s − σ_ref/C_A (C): the band start with the reference-stress shift
    mf_ref: float  # M_f − σ_ref/C_M (C)
    inv_band_a: float  # 1/(A_f − A_s) (1/K)
    inv_band_m: float  # 1/(M_s − M_f) (1/K)
    dg_scale: float  # −π/(2 (A_f − A_s))
    dh_scale: float  # π/(2 (M_s − M_f))


def wire_constants(cfg: WireConfig) -> WireConstants:
    """The ``WireConstants`` of ``cfg``."""
    band_a = cfg.austenite_finish_c - cfg.austenite_start_c
    band_m = cfg.martensite_start_c - cfg.martensite_finish_c
    r_hot = cfg.resistance_austenite_ohm
    inv_ca = 1.0 / cfg.stress_coeff_austenite_mpa_per_c
    inv_cm = 1.0 / cfg.stress_coeff_martensite_mpa_per_c
    return WireConstants(
        dt=cfg.dt_s,
        heat_cap=cfg.heat_capacity_j_k,
        latent=cfg.latent_heat_j,
        conductance=cfg.conductance_w_k,
        v2=cfg.voltage_v**2,
        r_hot=r_hot,
        r_hot_drop=r_hot * (1.0 - cfg.martensite_resistance_ratio),
        inv_ca=inv_ca,
        inv_cm=inv_cm,
        as_ref=cfg.austenite_start_c
        - cfg.reference_stress_mpa / cfg.stress_coeff_austenite_mpa_per_c,
        mf_ref=cfg.martensite_finish_c
        - cfg.reference_stress_mpa / cfg.stress_coeff_martensite_mpa_per_c,
        inv_band_a=1.0 / band_a,
        inv_band_m=1.0 / band_m,
        dg_scale=-0.5 * math.pi / band_a,
        dh_scale=0.5 * math.pi / band_m,
    )


# ---------------------------------------------------------------------- the numeric core
# Scalar functions of one wire, compiled by numba (one code path for single wires, banks
# and the hand's fused 1 kHz loop); without numba they run as plain Python, same results.


@njit(cache=True, error_model="numpy")
def major_heating(temp_c: float, stress: float, k: WireConstants) -> tuple[float, float]:
    """g_A = (1 + cos πu)/2 and dg_A/dT on the stress-shifted heating band."""
    # u = (T_eff − A_s)/(A_f − A_s), T_eff = T − (σ − σ_ref)/C_A, clipped to [0, 1]
    u = (temp_c - stress * k.inv_ca - k.as_ref) * k.inv_band_a
    # the clipped ends give cos 0 = 1 and cos π = −1 exactly: skip the cosine there (the
    # slope keeps the sign the product with sqrt(0) had)
    if u <= 0.0:
        return 1.0, k.dg_scale * 0.0
    if u >= 1.0:
        return 0.0, k.dg_scale * 0.0
    c = math.cos(math.pi * u)
    return 0.5 + 0.5 * c, k.dg_scale * math.sqrt(max(1.0 - c * c, 0.0))


@njit(cache=True, error_model="numpy")
def major_cooling(temp_c: float, stress: float, k: WireConstants) -> tuple[float, float]:
    """h_M = (1 − cos πu)/2 (austenite fraction of the major cooling curve) and dh_M/dT."""
    # u = (T_eff − M_f)/(M_s − M_f), T_eff = T − (σ − σ_ref)/C_M, clipped to [0, 1]
    u = (temp_c - stress * k.inv_cm - k.mf_ref) * k.inv_band_m
    if u <= 0.0:
        return 0.0, k.dh_scale * 0.0
    if u >= 1.0:
        return 1.0, k.dh_scale * 0.0
    c = math.cos(math.pi * u)
    return 0.5 - 0.5 * c, k.dh_scale * math.sqrt(max(1.0 - c * c, 0.0))


@njit(cache=True, error_model="numpy")
def hysteresis_rule(
    temp_c: float,
    stress: float,
    xi: float,
    heat_scale: float,
    heat_xi: float,
    cool_scale: float,
    cool_xi: float,
    k: WireConstants,
) -> tuple[float, float, float, float, float]:
    """ξ reached at ``temp_c`` from ``xi`` on the branches through the anchors; returns
    (ξ_new, g_A, dg_A/dT, h_M, dh_M/dT) at ``temp_c``."""
    g, dg = major_heating(temp_c, stress, k)
    h, dh = major_cooling(temp_c, stress, k)
    # heating branch through its anchor, capped at the anchor's ξ; ξ only falls on it
    xi_heat = min(xi, min(heat_xi, heat_scale * g))
    # cooling branch through its anchor (austenite fraction capped at the anchor's,
    # 1 − ξ = min(1 − ξ_anchor, cool_scale · h_M)); ξ only rises on it
    xi_cool = max(xi, max(cool_xi, 1.0 - cool_scale * h))
    return (xi_heat if xi_heat < xi else xi_cool), g, dg, h, dh


@njit(cache=True, error_model="numpy")
def wire_step(
    duty: float,
    ambient_c: float,
    stress: float,
    temp: float,
    xi: float,
    heat_scale: float,
    heat_xi: float,
    cool_scale: float,
    cool_xi: float,
    slope_heat: float,
    slope_cool: float,
    k: WireConstants,
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """One ``dt`` of one wire (module notes, "Integration"). Returns the new (T, ξ,
    heat_scale, heat_xi, cool_scale, cool_xi, slope_heat, slope_cool) and the power (W)."""
    dt = k.dt
    # Joule heating from the PWM duty: P = D V² / R(ξ)
    power = duty * k.v2 / (k.r_hot - k.r_hot_drop * xi)
    # net heat flow: Joule heating minus convection to the (possibly changing) ambient
    q = power - k.conductance * (temp - ambient_c)
    # predictor: apparent heat capacity m c_p + m Δh |dξ/dT| of the branch being followed
    slope = slope_heat if q > 0.0 else slope_cool
    t_pred = temp + q * dt / (k.heat_cap - k.latent * slope)
    # hysteresis rule at the predicted temperature
    xi_rule, g, dg, h, dh = hysteresis_rule(
        t_pred, stress, xi, heat_scale, heat_xi, cool_scale, cool_xi, k
    )
    # (changes below 1e-12 are rounding, not a transformation: they leave the anchors)
    heated = xi_rule < xi - EVENT
    cooled = xi_rule > xi + EVENT
    # one Newton step on the implicit heat balance C (T' − T) − m Δh (ξ(T') − ξ) = Q dt,
    # along the branch that moved (slope dξ/dT ≤ 0 at T*), then ξ on that tangent
    moved_slope = heat_scale * dg if heated else (-cool_scale * dh if cooled else 0.0)
    residual = k.heat_cap * (t_pred - temp) - k.latent * (xi_rule - xi) - q * dt
    t_newton = t_pred - residual / (k.heat_cap - k.latent * moved_slope)
    xi_tangent = xi_rule + moved_slope * (t_newton - t_pred)
    xi_new = xi
    if heated:
        xi_new = min(max(xi_tangent, 0.0), xi)
    elif cooled:
        xi_new = min(max(xi_tangent, xi), 1.0)
    # corrector: the latent heat of the ξ actually reached (M → A absorbs it), so the
    # energy balance is exact
    temp_new = temp + (q * dt + k.latent * (xi_new - xi)) / k.heat_cap
    # anchors: a moving branch re-anchors the opposite one at the current point
    if heated:
        cool_scale = (1.0 - xi_new) / max(h, TINY)
        cool_xi = xi_new
    if cooled:
        heat_scale = xi_new / max(g, TINY)
        heat_xi = xi_new
    # branch slopes dξ/dT (≤ 0) for the next predictor; zero where off the branch
    slope_heat = heat_scale * dg if heat_scale * g >= xi_new - EVENT else 0.0
    slope_cool = -cool_scale * dh if 1.0 - cool_scale * h <= xi_new + EVENT else 0.0
    return (
        temp_new,
        xi_new,
        heat_scale,
        heat_xi,
        cool_scale,
        cool_xi,
        slope_heat,
        slope_cool,
        power,
    )


#: rows of the wire state matrix (n_rows, n_wires) that the kernels update in place
STATE_ROWS: tuple[str, ...] = (
    "temperature_c",
    "martensite_fraction",
    "heat_scale",
    "heat_xi",
    "cool_scale",
    "cool_xi",
    "slope_heat",
    "slope_cool",
    "energy_j",
    "power_w",
    "stress_mpa",
)


@njit(cache=True, error_model="numpy")
def wire_update(
    state: FloatArray, i: int, duty: float, ambient_c: float, stress: float, k: WireConstants
) -> None:
    """``wire_step`` of wire ``i`` of the state matrix (rows ``STATE_ROWS``), in place."""
    r = wire_step(
        duty,
        ambient_c,
        stress,
        state[0, i],
        state[1, i],
        state[2, i],
        state[3, i],
        state[4, i],
        state[5, i],
        state[6, i],
        state[7, i],
        k,
    )
    for j in range(8):
        state[j, i] = r[j]
    state[8, i] = state[8, i] + r[8] * k.dt  # energy drawn (J)
    state[9, i] = r[8]  # power of the step (W)
    state[10, i] = stress


@njit(cache=True, error_model="numpy")
def bank_step(
    duty: FloatArray, ambient_c: FloatArray, stress: FloatArray, state: FloatArray, k: WireConstants
) -> None:
    """``wire_update`` of every wire (flat inputs), in place."""
    for i in range(duty.size):
        wire_update(state, i, duty[i], ambient_c[i], stress[i], k)


@njit(cache=True, error_model="numpy")
def bank_rule(
    temp: FloatArray, stress: FloatArray, xi: FloatArray, anchors: FloatArray, k: WireConstants
) -> FloatArray:
    """``hysteresis_rule`` for every wire (flat inputs; ``anchors`` rows heat_scale,
    heat_xi, cool_scale, cool_xi); returns rows ξ_new, g, dg, h, dh."""
    n = temp.size
    out = np.empty((5, n))
    for i in range(n):
        r = hysteresis_rule(
            temp[i], stress[i], xi[i], anchors[0, i], anchors[1, i], anchors[2, i], anchors[3, i], k
        )
        for j in range(5):
            out[j, i] = r[j]
    return out
