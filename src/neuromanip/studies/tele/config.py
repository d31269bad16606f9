"""The telemanipulation study's configuration and its three scales. Imports nothing heavy
(the ``neuromanip tele`` command reads it before it parses anything).

A study replays one glove recording (a CSV file, or the scripted demo session) once per
session; a session is named ``<controller>_<feedback>`` (``pwm_truth``: the seed's PWM
controller on the simulator's angles, ``pwm_camera``: on the camera's, ``pi_truth``: the PI
baseline), and each gets its own server, slave and run folder.
"""

from __future__ import annotations

import dataclasses

from neuromanip.config import SCALES, Knobs, at_scale, knob
from neuromanip.errors import UserError
from neuromanip.tele.config import CONTROLLER_KINDS, FEEDBACK_KINDS, PWMAdapterConfig

#: Every session a study can run: each controller on each feedback.
SESSION_NAMES: tuple[str, ...] = tuple(f"{c}_{f}" for c in CONTROLLER_KINDS for f in FEEDBACK_KINDS)
#: The sessions of ``neuromanip reproduce`` (quick and paper; smoke runs the first).
REPRODUCE_SESSIONS: tuple[str, ...] = ("pwm_truth", "pwm_camera", "pi_truth")


def session_kinds(name: str) -> tuple[str, str]:
    """The (controller, feedback) of session ``name``, e.g. ``pwm_camera`` → (pwm, camera)."""
    controller, _, feedback = name.partition("_")
    return controller, feedback


@dataclasses.dataclass(frozen=True)
class TeleStudyConfig(Knobs):
    """The replayed sessions, their scenario and the server and timing they share.

    The named scales are those of ``neuromanip reproduce``: ``smoke()`` (the PWM
    controller on true angles, a 1.5 s demo session), ``quick()`` (the three sessions of
    ``REPRODUCE_SESSIONS``, 6 s; the field defaults) and ``paper()`` (the same, 30 s).
    """

    sessions: tuple[str, ...] = knob(
        REPRODUCE_SESSIONS,
        "sessions replayed one after another, each <controller>_<feedback> (one of "
        + ", ".join(SESSION_NAMES)
        + ")",
    )
    scenario: str | None = knob(
        None,
        "glove CSV replayed (docs/telemanipulation.md); none: the scripted demo session "
        "(fingers closing and opening) of demo_s, written to the run folder",
    )
    demo_s: float = knob(6.0, "length of the scripted demo session (s)", range=(0.1, 3600.0))
    demo_rate_hz: float = knob(
        50.0, "glove samples per second of the demo session (Hz)", range=(1.0, 1000.0)
    )
    publish_hz: float = knob(200.0, "state messages per second (Hz)", range=(1.0, 1000.0))
    control_hz: float = knob(50.0, "controller rate (Hz)", range=(1.0, 1000.0))
    ambient_c: float = knob(20.0, "ambient temperature (deg C)", range=(-40.0, 80.0))
    settle_s: float = knob(1.0, "time recorded after the last glove sample (s)", range=(0.0, 600.0))
    speed: float = knob(
        1.0,
        "replay speed (1 = real time; the hand always runs in real time)",
        range=(0.01, 100.0),
    )
    controller_state: str | None = knob(
        None, "SMA-study controller checkpoint for the PWM networks (none: the prior)"
    )
    min_move_interval_s: float = knob(
        PWMAdapterConfig.min_interval_s,
        "shortest time between two PWM moves of a joint (s)",
        range=(0.0, 60.0),
    )

    def __post_init__(self) -> None:
        if isinstance(self.sessions, list):  # from JSON
            object.__setattr__(self, "sessions", tuple(self.sessions))
        super().__post_init__()

    def check(self) -> None:
        """Known, distinct sessions; a controller checkpoint only for PWM sessions."""
        if not self.sessions:
            raise UserError("TeleStudyConfig: sessions must name at least one session")
        for name in self.sessions:
            if name not in SESSION_NAMES:
                raise UserError(
                    f"TeleStudyConfig: session {name!r} is not allowed; choose from "
                    + ", ".join(SESSION_NAMES)
                )
        if len(set(self.sessions)) != len(self.sessions):
            raise UserError("TeleStudyConfig: sessions must not repeat a session")
        pi = any(session_kinds(n)[0] != "pwm" for n in self.sessions)
        if self.controller_state is not None and pi:
            raise UserError("--controller-state is only used with --controller pwm")

    @classmethod
    def smoke(cls) -> TeleStudyConfig:
        """Seconds: the PWM controller on true angles over a 1.5 s demo session."""
        return cls(sessions=REPRODUCE_SESSIONS[:1], demo_s=1.5)

    @classmethod
    def quick(cls) -> TeleStudyConfig:
        """The three sessions over a 6 s demo session (~25 s on 2 cores)."""
        return cls(sessions=REPRODUCE_SESSIONS, demo_s=6.0)

    @classmethod
    def paper(cls) -> TeleStudyConfig:
        """The three sessions over a 30 s demo session (six closing waves at 0.2 Hz)."""
        return cls(sessions=REPRODUCE_SESSIONS, demo_s=30.0)


def scale_of(config: TeleStudyConfig) -> str:
    """The name of the scale ``config`` equals (smoke, quick, paper), else ``custom``."""
    return next((s for s in SCALES if at_scale(TeleStudyConfig, s) == config), "custom")
