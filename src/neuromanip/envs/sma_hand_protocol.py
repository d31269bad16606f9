"""The episodes of ``neuromanip/SMAHand-v0``: the reference in force at every control step and
the ambient temperature read at its start, drawn from the config and the episode's
generator (``Episode``, ``draw_episode``).

References come from ``control.pwm.loop.staircase`` (Fig. 11's protocol) or, in ``random``
mode, from the generator; the ambient follows the SMA study's drift law
(``studies.sma.drift``): T(t) = T0 + (T1 − T0) · min(max(t / t_drift, 0), 1), t the scenario
time accumulated step by step as ``control.pwm.loop.run_control`` does, so the same
controller sees the same numbers through the env and through ``run_control``.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
from numpy.typing import NDArray

from neuromanip.control.pwm.loop import Segment, staircase
from neuromanip.envs.sma_hand_config import SMAHandEnvConfig
from neuromanip.errors import UserError

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Episode:
    """One episode's tables, indexed by control step k (0 … ticks − 1)."""

    reference_rad: FloatArray  # (ticks, n_actuators): the reference during step k (rad)
    ambient_c: FloatArray  # (ticks,): the ambient during step k, read at its start (C)
    time_s: FloatArray  # (ticks,): scenario time at the start of step k (s)
    segment_of_step: NDArray[np.int64]  # (ticks,): the protocol segment step k belongs to
    segment_reference_rad: FloatArray  # (segments, n_actuators): each segment's reference
    segments: tuple[Segment, ...]  # the protocol behind the tables
    end_time_s: float  # scenario time at the end of the last step (s)

    @property
    def ticks(self) -> int:
        """Control steps in the episode."""
        return int(self.ambient_c.size)

    def segment_start(self, k: int) -> bool:
        """Step k is the first of a protocol segment (a new reference)."""
        seg = self.segment_of_step
        return 0 <= k < seg.size and (k == 0 or bool(seg[k] != seg[k - 1]))


def protocol_segments(
    config: SMAHandEnvConfig, n_actuators: int, rng: np.random.Generator
) -> list[Segment]:
    """The episode's segments: ``repeats`` passes of the staircase (Fig. 11; ``staircase``)
    or of a rest and ``random_steps`` references uniform in [0, ``random_max_deg``] per
    joint (drawn from ``rng``, pass by pass)."""
    out: list[Segment] = []
    for _ in range(config.repeats):
        if config.protocol == "staircase":
            if config.desired_deg is None:
                out.extend(staircase(step_s=config.step_s, rest_s=config.rest_s))
            else:
                out.extend(
                    staircase(config.desired_deg, step_s=config.step_s, rest_s=config.rest_s)
                )
            continue
        if config.rest_s > 0:
            out.append(Segment(config.rest_s, 0.0))
        for _ in range(config.random_steps):
            deg = rng.uniform(0.0, config.random_max_deg, size=n_actuators)
            out.append(Segment(config.step_s, np.radians(deg)))
    return out


def draw_episode(
    config: SMAHandEnvConfig, limits_rad: FloatArray, rng: np.random.Generator
) -> Episode:
    """The tables of one episode for a hand whose pulled joints have ``limits_rad``
    (n_actuators, 2); draws from ``rng``: the ambient offset (if ``ambient_jitter_c``),
    then the random references (if ``protocol='random'``)."""
    n_act = limits_rad.shape[0]
    jitter = 0.0
    if config.ambient_jitter_c > 0:
        jitter = rng.uniform(-config.ambient_jitter_c, config.ambient_jitter_c)
    segments = protocol_segments(config, n_act, rng)
    period = config.control_period_s
    refs = np.empty((len(segments), n_act))
    counts = np.empty(len(segments), dtype=np.int64)
    for i, seg in enumerate(segments):
        refs[i] = np.broadcast_to(np.asarray(seg.reference_rad, dtype=np.float64), (n_act,))
        if not bool(np.all((refs[i] >= limits_rad[:, 0]) & (refs[i] <= limits_rad[:, 1]))):
            raise UserError(
                f"SMAHandEnv: reference {np.degrees(refs[i]).round(3).tolist()} deg is outside "
                "the pulled joints' limits"
            )
        counts[i] = round(seg.duration_s / period)
    of_step = np.repeat(np.arange(len(segments), dtype=np.int64), counts)
    # the clock accumulated step by step, as run_control's: t_k = (…(0 + Δt) + Δt …)
    clock = list(itertools.accumulate(itertools.repeat(period, of_step.size), initial=0.0))
    times, t = np.array(clock[:-1]), clock[-1]
    lo = config.ambient_c + jitter
    if config.ambient_end_c is None:
        ambient = np.full(times.size, lo)
    else:
        hi = config.ambient_end_c + jitter
        duration = config.drift_s if config.drift_s is not None else t
        # elementwise IEEE arithmetic: the same numbers as the scalar law, step by step
        ambient = lo + (hi - lo) * np.minimum(np.maximum(times / duration, 0.0), 1.0)
    return Episode(
        reference_rad=np.ascontiguousarray(refs[of_step]),
        ambient_c=ambient,
        time_s=times,
        segment_of_step=of_step,
        segment_reference_rad=refs,
        segments=tuple(segments),
        end_time_s=t,
    )
