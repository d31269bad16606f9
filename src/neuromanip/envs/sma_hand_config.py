"""The options of ``neuromanip/SMAHand-v0`` (``SMAHandEnvConfig``; light: no numba, no
Gymnasium). Every field is also a keyword of ``gymnasium.make("neuromanip/SMAHand-v0", ...)``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand_config import HandConfig

_AMBIENT_C = (-40.0, 60.0)  # the SMA study's range of ambient temperatures (C)


@dataclasses.dataclass(frozen=True)
class SMAHandEnvConfig(Knobs):
    """The SMA hand env: the hand, the reference protocol, the ambient and the reward.

    The defaults are Fig. 11's staircase at a constant 20 C; ``ambient_c=15,
    ambient_end_c=35`` is the SMA study's drift (there over 12 staircases, here over one
    episode unless ``drift_s`` says otherwise).
    """

    hand: HandConfig = knob(  # noqa: RUF009 (a frozen dataclass is an immutable default)
        HandConfig(), "the SMA hand (sim.sma.hand_config.HandConfig): wires, tendons, joints"
    )
    observation: Literal["true", "camera"] = knob(
        "true", "angles the policy sees: 'true' (the simulator's) or 'camera' (measured)"
    )
    camera_rate_hz: float = knob(
        25.0, "camera frames per second in 'camera' mode (seed: PAL video, 25)", range=(1, 50)
    )
    control_period_s: float = knob(
        0.02, "control period (s): one env step; the seed's 50 Hz", range=(1e-3, 1.0)
    )
    protocol: Literal["staircase", "random"] = knob(
        "staircase",
        "references: 'staircase' (Fig. 11: rest, then desired_deg in turn, every driven "
        "joint alike) or 'random' (rest, then random_steps references drawn per joint)",
    )
    desired_deg: tuple[float, ...] | None = knob(
        None,
        "staircase references (deg), in order; None: Fig. 11's 10, 20, ..., 90 (the "
        "default of control.pwm.loop.staircase)",
        range=(0.0, 100.0),
    )
    step_s: float = knob(4.0, "time each reference is held (s)", range=(0.02, 600.0))
    rest_s: float = knob(8.0, "rest (reference 0: wires off) at the start (s)", range=(0.0, 600.0))
    random_steps: int = knob(9, "references per episode in 'random' mode", range=(1, 10_000))
    random_max_deg: float = knob(
        90.0, "'random' references are uniform in [0, this] (deg)", range=(0.0, 100.0)
    )
    repeats: int = knob(1, "passes of the protocol per episode (no reset between)", range=(1, 1000))
    ambient_c: float = knob(20.0, "ambient temperature at the start (C)", range=_AMBIENT_C)
    ambient_end_c: float | None = knob(
        None,
        "drift: the ambient reached at drift_s, linearly (C); None: constant",
        range=_AMBIENT_C,
    )
    drift_s: float | None = knob(
        None, "duration of the drift (s), then held; None: the episode's", range=(0.02, 1e7)
    )
    ambient_jitter_c: float = knob(
        0.0, "per-episode offset of the ambient, uniform in +-this (C)", range=(0.0, 20.0)
    )
    energy_weight: float = knob(
        0.0, "reward cost of the drive (reward units per duty s, summed over wires)", range=(0, 1e3)
    )
    observe_duty: bool = knob(False, "append the last duties (0-1) to the observation")
    render_width_px: int = knob(320, "width of rgb_array frames (px)", range=(16, 4096))
    render_height_px: int = knob(240, "height of rgb_array frames (px)", range=(16, 4096))

    def __post_init__(self) -> None:
        if isinstance(self.desired_deg, list | tuple):  # from JSON as a list
            object.__setattr__(self, "desired_deg", tuple(float(d) for d in self.desired_deg))
        elif self.desired_deg is not None:
            raise UserError(f"SMAHandEnv: desired_deg={self.desired_deg!r} must be a list of deg")
        super().__post_init__()

    def check(self) -> None:
        """A non-empty staircase, a control period of whole physics steps, references
        inside the pulled joints' limits."""
        if self.desired_deg is not None and not self.desired_deg:
            raise UserError("SMAHandEnv: desired_deg must name at least one angle")
        dt = self.hand.wire.dt_s
        n_sub = round(self.control_period_s / dt)
        if n_sub < 1 or abs(n_sub * dt - self.control_period_s) > 1e-9:
            raise UserError(
                f"SMAHandEnv: control_period_s={self.control_period_s!r} is not a whole "
                f"number of the hand's {dt!r} s steps"
            )
        if round(self.step_s / self.control_period_s) < 1:
            raise UserError("SMAHandEnv: step_s must last at least one control period")
        top = min(self.hand.mcp_limit_rad, self.hand.dip_limit_rad)
        wanted = max(self.desired_deg or (0.0,)) if self.protocol == "staircase" else 0.0
        wanted = max(wanted, self.random_max_deg if self.protocol == "random" else 0.0)
        if math.radians(wanted) > top:
            raise UserError(
                f"SMAHandEnv: a reference of {wanted:g} deg is beyond the pulled joints' "
                f"limit of {math.degrees(top):g} deg"
            )

    @property
    def physics_steps(self) -> int:
        """Physics steps (of ``hand.wire.dt_s``) per env step."""
        return round(self.control_period_s / self.hand.wire.dt_s)


def env_config(options: dict[str, Any]) -> SMAHandEnvConfig:
    """``SMAHandEnvConfig`` from keyword options; an unknown name raises ``UserError``
    listing the valid ones."""
    names = {f.name for f in dataclasses.fields(SMAHandEnvConfig)}
    unknown = sorted(set(options) - names)
    if unknown:
        raise UserError(
            f"SMAHandEnv: unknown option(s) {', '.join(unknown)}; valid options are "
            f"render_mode, {', '.join(sorted(names))}"
        )
    return SMAHandEnvConfig(**options)
