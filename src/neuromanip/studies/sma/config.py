"""The SMA study's configuration and its three scales. Imports nothing heavy (the CLI
reads it before parsing)."""

from __future__ import annotations

import dataclasses

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError
from neuromanip.studies.sma.claims import GOAL_BAND_DEG, PAPER_TRIALS

_TEMPERATURE_C = (-40.0, 60.0)
_TRIALS = (0, 10_000)
_HANDS = (1, 1000)


@dataclasses.dataclass(frozen=True)
class SMAStudyConfig(Knobs):
    """Scale and protocol of the SMA study.

    The named scales are ``smoke()`` (seconds, every code path, not a result),
    ``quick()`` (every phase in about a minute) and ``paper()`` (every ambient 15–35 C,
    longer runs); the field defaults are a medium run between quick and paper.
    """

    step_s: float = knob(4.0, "time each reference of a staircase is held (s)", range=(0.1, 600.0))
    rest_s: float = knob(8.0, "rest (wires off) before each staircase (s)", range=(0.0, 600.0))
    train_hands: int = knob(2, "hands trained side by side, sharing the networks", range=_HANDS)
    train_trials: int = knob(10, "staircases at 20 C to train from the prior", range=_TRIALS)
    fig11_trials: int = knob(
        PAPER_TRIALS,
        f"Fig. 11 trials per ambient, one after another, learning on (seed: {PAPER_TRIALS})",
        range=_HANDS,
    )
    fig11_hands: int = knob(1, "hands measured side by side in each Fig. 11 trial", range=_HANDS)
    fig11_ambients_c: tuple[float, ...] = knob(
        (15.0, 25.0, 35.0),
        "ambient temperatures of the Fig. 11 table (C), in this order",
        range=_TEMPERATURE_C,
    )
    retune_max_trials: int = knob(6, "most staircases of retuning at each ambient", range=_TRIALS)
    drift_trials: int = knob(12, "staircases of the 15 -> 35 C drift scenario", range=_TRIALS)
    drift_from_c: float = knob(15.0, "ambient at the start of the drift (C)", range=_TEMPERATURE_C)
    drift_to_c: float = knob(35.0, "ambient at the end of the drift (C)", range=_TEMPERATURE_C)
    step_from_c: float = knob(20.0, "ambient before the step (C)", range=_TEMPERATURE_C)
    step_to_c: float = knob(30.0, "ambient after the step (C): a 10 C step", range=_TEMPERATURE_C)
    step_max_trials: int = knob(8, "most staircases after the ambient step", range=_TRIALS)
    baselines: bool = knob(True, "run the PID and MLP baselines")
    ablations: bool = knob(
        True,
        "run the ablations (prior off, observer off, edge network off, multi-layer timing "
        "network, the timed scheme): each trained at 20 C, Fig. 11 at 20 C and the drift",
    )
    prior_off_max_trials: int = knob(
        20, "most staircases at 20 C of the prior-off ablation to reach the band", range=_TRIALS
    )
    ablation_timing_hidden: int = knob(
        8,
        "hidden generalised neurons of the multi-layer ablation (the seed's Figs. 7, 10)",
        range=(1, 256),
    )
    sensors: bool = knob(
        True,
        "Fig. 11 at 20 C through exact, noisy and noisy delayed angles with one setting "
        "(NOISY_SENSOR, the onset lag derived), and fixed onset lags beside the derived one",
    )
    sensor_noise_deg: float = knob(
        0.2,
        "noise of the noisy sensor (deg, Gaussian per reading): the camera's median error",
        range=(0.0, 10.0),
    )
    sensor_delay_s: float = knob(
        0.04,
        "measurement delay of the delayed sensor (s, whole control periods): two 50 Hz "
        "camera frames",
        range=(0.0, 1.0),
    )
    svd_thresholds: tuple[float, ...] = knob(
        (0.0, 0.005, 0.02, 0.05, 0.1, 0.2, 0.5),
        "error thresholds of the SVD reduction of the timing network (its output: pulse "
        "length x net drive, duty s; x ~1.4 for seconds of an up move at full duty)",
        range=(0.0, 10.0),
    )
    band_deg: float = knob(
        GOAL_BAND_DEG,
        "tolerance of 'within' and of settling (deg): the goal +-1 deg",
        range=(0.01, 90.0),
    )
    seed: int = knob(0, "seed of the networks")

    def __post_init__(self) -> None:
        for name in ("fig11_ambients_c", "svd_thresholds"):  # from JSON (--set) as lists
            value = getattr(self, name)
            if isinstance(value, list | tuple):
                object.__setattr__(self, name, tuple(float(v) for v in value))
            else:
                raise UserError(f"SMAStudyConfig: {name}={value!r} must be a list of numbers")
        super().__post_init__()

    def check(self) -> None:
        """At least one Fig. 11 ambient."""
        if not self.fig11_ambients_c:
            raise UserError("SMAStudyConfig: fig11_ambients_c must name at least one temperature")

    @classmethod
    def smoke(cls) -> SMAStudyConfig:
        """A seconds-long run through the main code paths (tests, smoke checks; the
        ablations and sensors phases off: tests/test_sma_ablations.py runs them); not a
        result."""
        return cls(
            step_s=2.0,
            rest_s=2.0,
            train_hands=1,
            train_trials=1,
            fig11_hands=2,
            fig11_ambients_c=(25.0,),
            retune_max_trials=1,
            drift_trials=1,
            step_max_trials=1,
            baselines=False,
            ablations=False,
            sensors=False,
            prior_off_max_trials=1,
            svd_thresholds=(0.0, 0.1),
        )

    @classmethod
    def quick(cls) -> SMAStudyConfig:
        """The fast scale (<= 60 s on 2 cores): every phase, figure and table, with short
        staircases (3 s steps), two ambients, few trials; its numbers are not results."""
        return cls(
            step_s=3.0,
            rest_s=4.0,
            train_trials=4,
            fig11_ambients_c=(20.0, 35.0),
            retune_max_trials=2,
            drift_trials=3,
            step_max_trials=2,
            prior_off_max_trials=6,
            svd_thresholds=(0.0, 0.02, 0.1, 0.5),
        )

    @classmethod
    def paper(cls) -> SMAStudyConfig:
        """The paper scale: every ambient 15–35 C in 5 C steps, longer runs (~10 min)."""
        return cls(
            train_trials=15,
            fig11_ambients_c=(15.0, 20.0, 25.0, 30.0, 35.0),
            retune_max_trials=12,
            drift_trials=30,
            step_max_trials=15,
            prior_off_max_trials=40,
            svd_thresholds=(0.0, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0),
        )
