"""One control step of ``neuromanip/SMAHand-v0`` for a batch of hands as one compiled call
(``control_step``): the action clipped to duties, ``sim.sma.hand_kernels.advance_kernel`` for
the control period, the tracking error, the reward and the observation.

The physics is the hand's own kernel on the hand's own state arrays (in place), so an env
step is bit for bit ``SMAHand.advance`` with the same duty and ambient. Fusing the rest into
the same call spares the per-step Python and numpy work, and the hand's constants travel as
one float array (``pack_constants``), rebuilt into the kernel's named tuples inside the
compiled code: numba's dispatcher types a named-tuple argument in Python, which cost about
a quarter of a whole step (5.4 of 22 us measured; ``benchmarks/sma_env_speed.py`` keeps
the step's breakdown).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.jit import njit
from neuromanip.sim.sma.hand_kernels import TendonConstants, advance_kernel, valid_drive
from neuromanip.sim.sma.wire_kernels import WireConstants

if TYPE_CHECKING:
    from neuromanip.envs.sma_hand_config import SMAHandEnvConfig
    from neuromanip.sim.sma.hand import SMAHand

FloatArray = NDArray[np.float64]

N_TENDON = len(TendonConstants._fields)


def pack_constants(tendon: TendonConstants, wire: WireConstants) -> FloatArray:
    """The tendon and wire constants as one float64 array (the two integer fields of
    ``TendonConstants`` are small and exact as floats); ``unpack_constants`` inverts it."""
    return np.array([*tendon, *wire], dtype=np.float64)


@njit(cache=True, error_model="numpy")
def unpack_constants(c: FloatArray) -> tuple[TendonConstants, WireConstants]:
    """``pack_constants`` inverted, inside compiled code (field order of the two tuples)."""
    tendon = TendonConstants(
        int(c[0]), int(c[1]), c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12]
    )
    w = 13
    wire = WireConstants(
        c[w],
        c[w + 1],
        c[w + 2],
        c[w + 3],
        c[w + 4],
        c[w + 5],
        c[w + 6],
        c[w + 7],
        c[w + 8],
        c[w + 9],
        c[w + 10],
        c[w + 11],
        c[w + 12],
        c[w + 13],
        c[w + 14],
    )
    return tendon, wire


@njit(cache=True, error_model="numpy")
def control_step(
    action: NDArray[np.floating[Any]],
    drive: FloatArray,
    step: NDArray[np.int64],
    ambient_c: FloatArray,
    segment_of_step: NDArray[np.int64],
    segment_reference_rad: FloatArray,
    n_sub: int,
    wire: FloatArray,
    theta: FloatArray,
    omega: FloatArray,
    tension: FloatArray,
    time_s: FloatArray,
    joints: FloatArray,
    pair_pulled: NDArray[np.int64],
    constants: FloatArray,
    energy_weight: float,
    period_s: float,
    observe_duty: bool,
    out: FloatArray,
    obs: NDArray[np.float32],
) -> bool:
    """Advance every hand one control period and fill the outputs; False (nothing done) if
    an action is NaN or a drive out of range.

    Hand b is at step k = ``step[b]`` of its episode (clamped to the last: an ended hand
    steps on until its reset): its ambient is ``ambient_c[b, k]`` (C, (batch, ticks)) and its
    reference ``segment_reference_rad[b, segment_of_step[k]]`` (rad, (batch, segments,
    n_act)). ``action``: flat (batch · n_act) requested duties, clipped to [0, 1] into the
    duty ``drive[0]`` (batch, n_act); the ambient is spread over ``drive[1]``; then
    ``advance_kernel`` for ``n_sub`` physics steps on the state arrays (in place) with the
    ``pack_constants`` array ``constants``, and ``step[b]`` += 1. Outputs per hand:
    ``out[0, b]`` the reward −error − ``energy_weight`` · drive, ``out[1, b]`` the error
    mean_i |θ_i − θ*_i| (rad), ``out[2, b]`` the drive Σ_i D_i · ``period_s`` (duty s);
    ``obs`` (flat, float32) = [θ (rad), the next step's reference (rad), D if
    ``observe_duty``] per hand.
    """
    duty, field = drive[0], drive[1]
    batch, n_act = duty.shape
    last = segment_of_step.size - 1
    for i in range(action.size):
        if action[i] != action[i]:
            return False
    for b in range(batch):
        k = min(step[b], last)
        for a in range(n_act):
            duty[b, a] = min(max(action[b * n_act + a], 0.0), 1.0)
            field[b, a] = ambient_c[b, k]
    if not valid_drive(duty, field):
        return False
    tendon, wire_k = unpack_constants(constants)
    dim = obs.size // batch
    # Hand by hand, all the period's steps at once, on a contiguous copy of the hand's wire
    # columns: its state stays in the L1 cache (the state matrix's rows lie batch · n_act
    # floats apart: 4 KiB at 64 hands, the same cache set for all 11 rows). The same numbers
    # as stepping every hand each step: hands never interact.
    own = np.empty((wire.shape[0], n_act))
    for b in range(batch):
        cols = wire[:, b * n_act : (b + 1) * n_act]
        own[:, :] = cols
        advance_kernel(
            n_sub,
            duty[b : b + 1],
            field[b : b + 1],
            own,
            theta[b : b + 1],
            omega[b : b + 1],
            tension[b : b + 1],
            time_s[b : b + 1],
            joints,
            pair_pulled,
            tendon,
            wire_k,
        )
        cols[:, :] = own
        k = min(step[b], last)
        ref = segment_reference_rad[b, segment_of_step[k]]
        nxt = segment_reference_rad[b, segment_of_step[min(step[b] + 1, last)]]
        step[b] += 1
        err = 0.0
        pulse = 0.0
        row = b * dim
        for a in range(n_act):
            err += abs(theta[b, a] - ref[a])
            pulse += duty[b, a]
            obs[row + a] = theta[b, a]
            obs[row + n_act + a] = nxt[a]
            if observe_duty:
                obs[row + 2 * n_act + a] = duty[b, a]
        out[1, b] = err / n_act
        out[2, b] = pulse * period_s
        out[0, b] = -out[1, b] - energy_weight * out[2, b]
    return True


class FusedHand:
    """What ``control_step`` needs besides the episode's tables, for ``hand`` (its batch
    of hands) under ``config``: the packed constants, the drive and output buffers, and
    the one call that both SMAHand envs make (single and vector)."""

    def __init__(self, hand: SMAHand, config: SMAHandEnvConfig) -> None:
        self.hand, self.config = hand, config
        self.n_sub = config.physics_steps
        self.joints, self.pairs, tendon = hand.kernel_constants()
        self.constants = pack_constants(tendon, hand.wires.constants)
        self.drive = np.zeros((2, hand.batch, hand.n_actuators))  # duty, ambient per wire
        self.out = np.zeros((3, hand.batch))  # reward, error (rad), drive (duty s) per hand

    def step(
        self,
        action: NDArray[np.floating[Any]],
        step: NDArray[np.int64],
        ambient_c: FloatArray,
        segment_of_step: NDArray[np.int64],
        segment_reference_rad: FloatArray,
        obs: NDArray[np.float32],
    ) -> bool:
        """One control period of every hand (``control_step``); False for a NaN action."""
        hand, cfg = self.hand, self.config
        return bool(
            control_step(
                action,
                self.drive,
                step,
                ambient_c,
                segment_of_step,
                segment_reference_rad,
                self.n_sub,
                hand.wires.state,
                hand.angle_rad,
                hand.velocity_rad_s,
                hand.tension_n,
                hand.time_s,
                self.joints,
                self.pairs,
                self.constants,
                cfg.energy_weight,
                cfg.control_period_s,
                cfg.observe_duty,
                self.out,
                obs,
            )
        )
