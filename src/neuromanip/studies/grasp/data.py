"""Stage 1 of the grasp study: the recorded simulation data and the networks' inputs.

The data: curling experiments (section 2.1) of the 8 training and 4 test objects,
``new_object_experiments`` curls of the new object, and grasp trials of every training
and test object with each of the 8 actions (section 2.3), each a ``TraceBank`` of raw
traces; kept in ``checkpoints/data.safetensors`` so a resumed run does not simulate again.

The inputs made from them: the hardness features [Δt / 35, F_max / 127] of a curl
(section 2.1), and the slip network's inputs, the three fingers' 2-level readings at
sample k and k + 2 (section 2.2), beside the raw 7-bit readings of the beyond-paper
detector.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import torch

from neuromanip.nets.rpn import N_GRASP_ACTIONS
from neuromanip.run_folder import Progress
from neuromanip.runs import load_checkpoint, save_checkpoint
from neuromanip.sim.grasp.hand import (
    CURL_SAMPLES,
    HOLD_SAMPLES,
    GraspHand,
    RawTrace,
    Sensed,
    curl_features,
    sense,
)
from neuromanip.sim.grasp.objects import NEW_OBJECT, TEST_OBJECTS, TRAINING_OBJECTS, ObjectSpec
from neuromanip.sim.grasp.tactile import (
    COUNTS_MAX,
    SAMPLE_PERIOD_S,
    SENSORS_PER_FINGER,
    SLIP_LAG_SAMPLES,
    TactileConfig,
    finger_readings,
    six_levels,
    two_levels,
)
from neuromanip.studies.grasp.config import GraspStudyConfig

DT_SCALE = CURL_SAMPLES + HOLD_SAMPLES
"""Δt is scaled by the 35 samples of the curl and hold phases."""
FORCE_SCALE = float(COUNTS_MAX)
SLIP_FINGERS = 3
"""The slip network reads the three fingers (not the thumb)."""
OBJECTS: tuple[ObjectSpec, ...] = TRAINING_OBJECTS + TEST_OBJECTS
"""Training objects then test objects (their indices in the banks)."""
N_TRAIN = len(TRAINING_OBJECTS)
"""Number of training objects (the first indices)."""
DATA_KIND = "grasp-data"


def stream_rng(seed: int, *stream: int) -> np.random.Generator:
    """The study's generator of one named stream of draws."""
    return np.random.default_rng([seed, *stream])


@dataclasses.dataclass
class TraceBank:
    """Stacked raw traces of one protocol with their object and action indices."""

    object_index: np.ndarray
    action: np.ndarray
    repeat: np.ndarray
    touch_n: np.ndarray
    travel: np.ndarray
    object_m: np.ndarray
    compression_m: np.ndarray
    grip_n: np.ndarray
    release_sample: int | None

    FIELDS = ("touch_n", "travel", "object_m", "compression_m", "grip_n")

    @classmethod
    def stack(
        cls, records: list[tuple[int, int, int, RawTrace]], release_sample: int | None
    ) -> TraceBank:
        """Stack (object, action, repeat, trace) records of equal length."""
        return cls(
            object_index=np.array([r[0] for r in records], dtype=np.int64),
            action=np.array([r[1] for r in records], dtype=np.int64),
            repeat=np.array([r[2] for r in records], dtype=np.int64),
            release_sample=release_sample,
            **{f: np.stack([getattr(r[3], f) for r in records]) for f in cls.FIELDS},
        )

    def __len__(self) -> int:
        return int(self.object_index.shape[0])

    @property
    def release(self) -> int:
        """The release sample (0 for banks without a release)."""
        return int(self.release_sample or 0)

    def trace(self, i: int) -> RawTrace:
        """Record ``i`` as a ``RawTrace``."""
        return RawTrace(
            touch_n=self.touch_n[i],
            travel=self.travel[i],
            object_m=self.object_m[i],
            compression_m=self.compression_m[i],
            grip_n=self.grip_n[i],
            release_sample=self.release_sample,
        )

    def sensed(self, i: int, tactile: TactileConfig, rng: np.random.Generator | None) -> Sensed:
        """Record ``i`` as the sensors read it (noise from ``rng``)."""
        return sense(self.trace(i), tactile, rng)

    def tensors(self, prefix: str) -> dict[str, torch.Tensor]:
        """The bank as named tensors for a checkpoint."""
        out = {f"{prefix}.{f}": torch.as_tensor(getattr(self, f)) for f in self.FIELDS}
        for f in ("object_index", "action", "repeat"):
            out[f"{prefix}.{f}"] = torch.as_tensor(getattr(self, f))
        return out

    @classmethod
    def from_tensors(
        cls, tensors: dict[str, torch.Tensor], prefix: str, release_sample: int | None
    ) -> TraceBank:
        """Inverse of ``tensors``."""
        kw = {
            f: tensors[f"{prefix}.{f}"].numpy()
            for f in (*cls.FIELDS, "object_index", "action", "repeat")
        }
        return cls(release_sample=release_sample, **kw)


@dataclasses.dataclass
class GraspData:
    """The study's recorded data: the curls, the new object's curls, the grasp trials."""

    curls: TraceBank
    new_curls: TraceBank
    trials: TraceBank
    wall_s: float
    sim_s: float

    def summary(self) -> dict[str, float | int]:
        """The data stage's entries of results.json."""
        return {
            "data_wall_s": self.wall_s,
            "data_sim_s": self.sim_s,
            "data_realtime_factor": self.sim_s / max(self.wall_s, 1e-9),
            "n_curls": len(self.curls),
            "n_trials": len(self.trials),
        }

    def save(self, path: Path) -> None:
        """Write the banks and their timing to a checkpoint."""
        tensors = {
            **self.curls.tensors("curls"),
            **self.new_curls.tensors("new"),
            **self.trials.tensors("trials"),
        }
        meta = {
            "release_sample": self.trials.release_sample,
            "wall_s": self.wall_s,
            "sim_s": self.sim_s,
        }
        save_checkpoint(path, tensors, meta, kind=DATA_KIND)

    @classmethod
    def load(cls, path: Path) -> GraspData:
        """The data saved by ``save``."""
        tensors, meta = load_checkpoint(path, kind=DATA_KIND)
        return cls(
            curls=TraceBank.from_tensors(tensors, "curls", None),
            new_curls=TraceBank.from_tensors(tensors, "new", None),
            trials=TraceBank.from_tensors(tensors, "trials", meta["release_sample"]),
            wall_s=float(meta["wall_s"]),
            sim_s=float(meta["sim_s"]),
        )


def simulate(config: GraspStudyConfig, hand: GraspHand, progress: Progress) -> GraspData:
    """Simulate the curling experiments and the grasp trials (one seeded stream)."""
    start = time.perf_counter()
    rng = stream_rng(config.seed, 1)
    curls: list[tuple[int, int, int, RawTrace]] = []
    for i, spec in enumerate(OBJECTS):
        progress(f"curling {spec.name}")
        for rep in range(config.curl_repeats):
            curls.append((i, -1, rep, hand.curl(spec, offset_m=hand.draw_offset(rng))))
    new = [
        (len(OBJECTS), -1, rep, hand.curl(NEW_OBJECT, offset_m=hand.draw_offset(rng)))
        for rep in range(config.new_object_experiments)
    ]
    trials: list[tuple[int, int, int, RawTrace]] = []
    for i, spec in enumerate(OBJECTS):
        progress(f"grasp trials {spec.name}")
        for action in range(N_GRASP_ACTIONS):
            for rep in range(config.grasp_repeats):
                trace = hand.grasp(spec, action, offset_m=hand.draw_offset(rng))
                trials.append((i, action, rep, trace))
    wall_s = time.perf_counter() - start
    n_samples = len(curls) * curls[0][3].n_samples + len(new) * new[0][3].n_samples
    n_samples += len(trials) * trials[0][3].n_samples
    return GraspData(
        curls=TraceBank.stack(curls, None),
        new_curls=TraceBank.stack(new, None),
        trials=TraceBank.stack(trials, trials[0][3].release_sample),
        wall_s=wall_s,
        sim_s=n_samples * SAMPLE_PERIOD_S,
    )


# --- the networks' inputs ---------------------------------------------------------------


def features_of(sensed_pots: np.ndarray, sensed_counts: np.ndarray) -> np.ndarray:
    """Scaled hardness features [Δt / 35, F_max / 127] of one curl's readings."""
    f = curl_features(Sensed(counts=sensed_counts, pots=sensed_pots))
    return np.array([f.delta_t_units / DT_SCALE, f.max_force_counts / FORCE_SCALE])


def curl_feature_table(
    bank: TraceBank, tactile: TactileConfig, seed: int, stream: int
) -> np.ndarray:
    """Scaled (Δt, F_max) of every curl in ``bank``, sensed with seeded noise."""
    rng = stream_rng(seed, 2, stream)
    rows = []
    for i in range(len(bank)):
        s = bank.sensed(i, tactile, rng)
        rows.append(features_of(s.pots, s.counts))
    return np.array(rows)


def finger_levels(counts: np.ndarray) -> np.ndarray:
    """The three fingers' 2-level readings (..., 3): 128 levels → 6 → 2."""
    return two_levels(six_levels(finger_readings(counts)[..., :SLIP_FINGERS]))


def binary_windows(
    counts: np.ndarray, starts: np.ndarray, lag: int = SLIP_LAG_SAMPLES
) -> np.ndarray:
    """The slip network's 6 inputs per window: three fingers' 2-level readings at k, k + lag."""
    levels = finger_levels(counts)
    return np.concatenate([levels[starts], levels[starts + lag]], axis=1).astype(np.float64)


def trial_inputs(counts_pair: np.ndarray) -> np.ndarray:
    """6 inputs from counts at release and 2 samples later, shape (..., 2, 36) → (..., 6)."""
    levels = finger_levels(counts_pair)
    return levels.reshape(*levels.shape[:-2], 2 * SLIP_FINGERS).astype(np.float64)


def raw_windows(counts: np.ndarray, starts: np.ndarray, lag: int = SLIP_LAG_SAMPLES) -> np.ndarray:
    """The raw detector's 48 inputs: the three fingers' 24 taxels at k and k + lag, / 127."""
    taxels = counts[:, : SLIP_FINGERS * SENSORS_PER_FINGER].astype(np.float64) / COUNTS_MAX
    return np.concatenate([taxels[starts], taxels[starts + lag]], axis=1)


def window_starts(n_samples: int, release: int, lag: int = SLIP_LAG_SAMPLES) -> np.ndarray:
    """Window starts k from one sample before release to the last full window."""
    return np.arange(max(release - 1, 0), n_samples + 1 - lag)
