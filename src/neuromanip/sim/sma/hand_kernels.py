"""The SMA hand's 1 kHz loop as scalar kernels compiled by numba (``neuromanip.sim.jit``):
each thermal step advances every wire (``wire_kernels.wire_update``), then, ``mech_substeps``
times, the tendon tensions, the torques and a semi-implicit Euler step of every joint (the
mechanics of ``neuromanip.sim.sma.hand_config``). Without numba they run as plain Python,
with the same results.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.jit import njit
from neuromanip.sim.sma.wire_kernels import WireConstants, wire_update

FloatArray = NDArray[np.float64]


class TendonConstants(NamedTuple):
    """Constants of the hand's tendons and joints read by the kernel (plain numbers)."""

    n_act: int  # actuators (the first n_act dynamic joints are the pulled ones)
    substeps: int  # mechanical sub-steps per thermal step
    dt_mech: float  # mechanical step (s)
    length_m: float  # cold wire length L_M (m)
    eps: float  # usable recovery strain ε_L (-)
    e_m: float  # martensite modulus (Pa)
    e_a: float  # austenite modulus (Pa)
    area: float  # wire cross-section (m²)
    stress_per_n: float  # 1e-6 / area: tension (N) to stress (MPa)
    tendon_compliance: float  # 1/k_t (m/N)
    rest_extension: float  # spring extension at rest (m)
    arm: float  # moment arm r (m)
    coupling: float  # distal-middle rubber k_c (N m/rad)


@njit(cache=True, error_model="numpy")
def tendon_tension(xi: float, pulled_rad: float, c: TendonConstants) -> float:
    """Tendon tension (N) from a wire's martensite fraction and its pulled angle (module
    notes: F = max(0, e)/c(ξ))."""
    natural = c.length_m * (1.0 - c.eps * (1.0 - xi))
    modulus = c.e_a + (c.e_m - c.e_a) * xi
    compliance = natural / (modulus * c.area) + c.tendon_compliance
    extension = c.rest_extension + (c.length_m - natural) - c.arm * pulled_rad
    return max(extension, 0.0) / compliance


@njit(cache=True, error_model="numpy")
def valid_drive(duty: FloatArray, ambient_c: FloatArray) -> bool:
    """Every duty in [0, 1] and every ambient in [-100, 1000] C (NaN fails), as
    ``neuromanip.sim.sma.wire.check_duty`` / ``check_temperature`` demand."""
    for b in range(duty.shape[0]):
        for a in range(duty.shape[1]):
            if not (0.0 <= duty[b, a] <= 1.0 and -100.0 <= ambient_c[b, a] <= 1000.0):
                return False
    return True


@njit(cache=True, error_model="numpy")
def advance_kernel(
    n_steps: int,
    duty: FloatArray,
    ambient_c: FloatArray,
    wire: FloatArray,
    theta: FloatArray,
    omega: FloatArray,
    tension: FloatArray,
    time_s: FloatArray,
    joints: FloatArray,
    pair_pulled: NDArray[np.int64],
    c: TendonConstants,
    k: WireConstants,
) -> bool:
    """``n_steps`` thermal steps of every hand, in place. ``duty``, ``ambient_c``,
    ``tension``: (batch, n_act); ``wire``: the wire state matrix (rows
    ``wire_kernels.STATE_ROWS``, batch·n_act columns); ``theta``, ``omega``: (batch,
    n_dyn); ``joints`` rows: stiffness diagonal, preload, inertia, damping divisor, lower
    and upper limit (6, n_dyn). Returns False, changing nothing, if a duty or an ambient is
    out of range (``valid_drive``)."""
    if not valid_drive(duty, ambient_c):
        return False
    batch, n_dyn = theta.shape
    n_act = c.n_act
    torque = np.empty(n_dyn)
    for _ in range(n_steps):
        for b in range(batch):
            # 1. wires: heat balance and phase change under last step's tendon stress
            for a in range(n_act):
                i = b * n_act + a
                wire_update(wire, i, duty[b, a], ambient_c[b, a], tension[b, a] * c.stress_per_n, k)
            for _sub in range(c.substeps):
                # 2. tendon tension from the wire's natural length and the joint angle
                for a in range(n_act):
                    tension[b, a] = tendon_tension(wire[1, b * n_act + a], theta[b, a], c)
                # 3. torques: tendon, preloaded return rubber, distal-middle coupling rubber
                for j in range(n_dyn):
                    torque[j] = -theta[b, j] * joints[0, j] - joints[1, j]
                for a in range(n_act):
                    torque[a] += c.arm * tension[b, a]
                for f in range(pair_pulled.size):
                    dip = pair_pulled[f]
                    pulled_dip = theta[b, dip]
                    torque[dip] += c.coupling * theta[b, n_act + f]
                    torque[n_act + f] += c.coupling * pulled_dip
                # 4. semi-implicit Euler, damping implicit; hard inelastic stops at the limits
                for j in range(n_dyn):
                    w = (omega[b, j] + c.dt_mech * torque[j] / joints[2, j]) / joints[3, j]
                    t_new = theta[b, j] + c.dt_mech * w
                    clipped = min(max(t_new, joints[4, j]), joints[5, j])
                    omega[b, j] = w * (1.0 if clipped == t_new else 0.0)
                    theta[b, j] = clipped
            time_s[b] = time_s[b] + k.dt
    return True
