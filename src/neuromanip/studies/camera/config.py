"""What the camera study runs (seed 002, section 7): the study's and the closed loop's
configurations, their scales and the names of the conditions, protocols and sources.

Light on purpose (no torch, mujoco, cv2 or matplotlib): the ``neuromanip camera``
command reads it before it parses anything.

Scales (``CameraStudyConfig.smoke()``, ``.quick()``, ``.paper()``) are exactly what
``neuromanip reproduce --scale smoke|quick|paper`` runs; ``CameraStudyConfig()`` is the
study's defaults (100 poses per condition, the seed's 10 closed-loop hands).
"""

from __future__ import annotations

import dataclasses

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError

#: The conditions of the accuracy measurement (see ``studies.camera.conditions``).
CONDITIONS: tuple[str, ...] = (
    "box",
    "alike",
    "no_box",
    "red_objects",
    "copper",
    "normal_settings",
    "noise",
    "one_finger",
)
#: Where the closed loop's controller gets its angles (see ``studies.camera.loop``).
SOURCES: tuple[str, ...] = (
    "truth",
    "noisy_truth",
    "camera",
    "truth_tolerant",
    "noisy_truth_tolerant",
    "camera_tolerant",
    "camera_single",
    "truth_where_seen",
)
#: The added camera views the study may fuse with the seed's (``sim.sma.mjcf.VIEWS``).
VIEW_NAMES: tuple[str, ...] = ("side_cam",)
#: The fusion rules (``vision.angles.fusion.FUSION_RULES``; light copy, checked by a test).
FUSION_RULES: tuple[str, ...] = ("any", "agree", "checked")
#: The closed loop's staircases: every actuator, or one finger per hand.
PROTOCOLS: tuple[str, ...] = ("all_fingers", "one_finger")


def _check_views(owner: str, views: tuple[str, ...]) -> None:
    """Every view is a known added one, none twice."""
    for name in views:
        if name not in VIEW_NAMES:
            raise UserError(
                f"{owner}: unknown camera view {name!r} in views; valid: {', '.join(VIEW_NAMES)}"
            )
    if len(set(views)) != len(views):
        raise UserError(f"{owner}: views {views} names a view twice")


@dataclasses.dataclass(frozen=True)
class ClosedLoopConfig(Knobs):
    """Scale of the closed-loop experiment (``studies.camera.loop``)."""

    hands: int = knob(
        10, "hands measured side by side per source: the seed's 10 trials", range=(1, 1000)
    )
    train_hands: int = knob(2, "hands trained side by side (simulator angles)", range=(1, 1000))
    train_trials: int = knob(10, "training staircases before the measurement", range=(0, 1000))
    ambient_c: float = knob(20.0, "ambient temperature (C)", range=(-40.0, 60.0))
    step_s: float = knob(
        4.0, "time each desired angle is held (s), as studies.sma", range=(0.1, 600.0)
    )
    rest_s: float = knob(
        8.0, "rest (wires off) before the staircase (s), as studies.sma", range=(0.0, 600.0)
    )
    camera_rate_hz: float = knob(
        50.0,
        "camera frames per second: PAL video, 50 fields/s (a 160 x 120 picture fits in one "
        "field), the controller's 50 Hz period",
        range=(0.1, 1000.0),
    )
    band_deg: float = knob(1.0, "the goal band (deg): within +-1 deg", range=(0.0, 90.0))
    noise_deg: float = knob(
        0.2,
        "noisy_truth source: the simulator's angles plus Gaussian noise of this standard "
        "deviation (deg) at every tick; 0.2 ~ the camera's median angle error (0.19 deg)",
        range=(0.0, 45.0),
    )
    views: tuple[str, ...] = knob(
        VIEW_NAMES,
        "camera views fused with the seed's hand_cam for the camera sources (() = the seed's "
        f"single view), any of {', '.join(VIEW_NAMES)}",
    )
    fusion: str = knob("agree", "how the views' readings are fused", choices=FUSION_RULES)
    watch_truth: bool = knob(
        True,
        "the cameras (fused and the seed's view alone) also watch the truth's staircase, "
        "not fed back: their missing readings on the same poses",
    )
    protocols: tuple[str, ...] = knob(
        PROTOCOLS,
        "staircases measured: all_fingers (every actuator, as studies.sma), one_finger "
        "(hand b moves finger b mod 4 only)",
    )
    sources: tuple[str, ...] = knob(
        SOURCES,
        f"where the controller's angles come from, any of {', '.join(SOURCES)} (camera*: "
        "through the fused views; camera_single: the seed's view alone; truth_where_seen: "
        "the true angles where the fused views read one, held elsewhere)",
    )
    seed: int = knob(0, "seed of the controller's networks and of the camera noise")

    def check(self) -> None:
        """Every source and protocol is a known one."""
        owner = "ClosedLoopConfig"
        _check_views(owner, self.views)
        for name in self.sources:
            if name not in SOURCES:
                raise UserError(f"{owner}: unknown source {name!r}; valid: {', '.join(SOURCES)}")
        for name in self.protocols:
            if name not in PROTOCOLS:
                raise UserError(
                    f"{owner}: unknown protocol {name!r}; valid: {', '.join(PROTOCOLS)}"
                )


@dataclasses.dataclass(frozen=True)
class CameraStudyConfig(Knobs):
    """What the camera study runs."""

    poses: int = knob(100, "random hand poses per condition", range=(1, 100_000))
    seed: int = knob(0, "seed of the poses, the red objects and the sensor noise")
    red_objects: int = knob(8, "red objects in the laboratory for 'red_objects'", range=(1, 64))
    noise_std: float = knob(
        4.0, "sensor noise (8-bit levels) for the 'noise' condition", range=(0.0, 100.0)
    )
    speed_frames: int = knob(200, "frames timed for segment_fps and render_fps", range=(1, 100_000))
    conditions: tuple[str, ...] = knob(
        CONDITIONS, f"conditions to run (must include 'box'): {', '.join(CONDITIONS)}"
    )
    views: tuple[str, ...] = knob(
        VIEW_NAMES,
        "camera views fused with the seed's hand_cam (() = the seed's single view), any of "
        f"{', '.join(VIEW_NAMES)}",
    )
    fusion: str = knob("agree", "how the views' readings are fused", choices=FUSION_RULES)
    closed_loop: bool = knob(True, "run the Fig. 11 closed loop through the camera")
    loop_hands: int = knob(
        10, "hands per source in the closed loop: the seed's 10 trials", range=(1, 1000)
    )
    loop_train_trials: int = knob(
        10, "training staircases of the closed loop's controller", range=(0, 1000)
    )
    loop_step_s: float = knob(
        4.0, "closed loop: time each desired angle is held (s)", range=(0.1, 600.0)
    )
    loop_rest_s: float = knob(8.0, "closed loop: rest before the staircase (s)", range=(0.0, 600.0))

    def check(self) -> None:
        """Every condition is a known one, and the headline condition 'box' is among them."""
        owner = "CameraStudyConfig"
        _check_views(owner, self.views)
        for name in self.conditions:
            if name not in CONDITIONS:
                raise UserError(
                    f"{owner}: unknown condition {name!r}; valid: {', '.join(CONDITIONS)}"
                )
        if "box" not in self.conditions:
            raise UserError(f"{owner}: conditions must include 'box' (the headline numbers)")

    def loop_config(self) -> ClosedLoopConfig:
        """The closed loop this study runs (its ``loop_*`` fields and seed)."""
        return ClosedLoopConfig(
            hands=self.loop_hands,
            train_trials=self.loop_train_trials,
            step_s=self.loop_step_s,
            rest_s=self.loop_rest_s,
            seed=self.seed,
            views=self.views,
            fusion=self.fusion,
        )

    @classmethod
    def smoke(cls) -> CameraStudyConfig:
        """Seconds through every code path (tests, smoke checks); not a result."""
        return cls(
            poses=2,
            speed_frames=5,
            loop_hands=1,
            loop_train_trials=0,
            loop_step_s=0.5,
            loop_rest_s=0.2,
        )

    @classmethod
    def quick(cls) -> CameraStudyConfig:
        """Every condition, figure and table on 20 poses per condition, 100 timed frames,
        and the closed loop with one hand per source after 3 training staircases (under a
        minute on two cores)."""
        return cls(poses=20, speed_frames=100, loop_hands=1, loop_train_trials=3)

    @classmethod
    def paper(cls) -> CameraStudyConfig:
        """500 poses per condition, 300 timed frames, the seed's 10 closed-loop hands."""
        return cls(poses=500, speed_frames=300)
