"""Grasp learning study (Matsuoka 1995): data collection on the simulated hand, the three
networks, the integrated grasping loop, and the comparisons beyond the paper.

Stages (``resume=True`` reuses the saved simulation data, the expensive stage; the
network stages are re-run from their seeds and give the same numbers)
    1. data      curling experiments (section 2.1) of the 8 training and 4 test objects,
                 ``new_object_experiments`` curls of the new object, and grasp trials of
                 every training and test object with each of the 8 actions.
    2. hardness  competitive layer (6 neurons) on the training objects' (Δt, F_max);
                 test objects' distance to their winners (Figure 3); the new object:
                 one neuron added and 500 epochs of retraining, timed.
    3. slip      the 6–6–6–1 back-propagation network on the 2-level readings of the three
                 fingers at release and 2 samples (2/7 s) later, one example per grasp
                 trial ("operation") labelled by the trial's slip, trained on the
                 training objects' distinct patterns (majority label) to SSE 0.006 and
                 tested on the test objects' trials; the sweep of learning rates (0.1,
                 1.01, 3.0) and hidden widths (Figure 4). Beyond the paper: detectors on
                 every 2-sample window after release, the 2-level network against one on
                 the raw 7-bit readings (48 inputs, Adam), accuracy and delay in ms.
    4. grasping  ground truth per class and action from the trials, the optimal action per
                 class; the classified RPN loop (15 iterations per class, many seeded
                 runs), its η/β sweep (Figure 7), the multiple-hidden-layer RPN against the
                 classified one on a class it has not seen, and two contextual bandits.

Ground-truth optimal action of a hardness class
    A grasp *succeeds* if the object does not slip (falls less than ``slip_threshold_m``
    after release) and is not crushed (compression ≤ its ``crush_strain`` × radius). The
    optimal action of a class is the one with the least mean grip force among the actions
    whose success rate over the class's trials is at least ``success_rate_required``
    (0.95); if none reaches it, the one with the highest success rate.

The RPN follows steps 1–8 of the seed (``nets/rpn.py``): RC = M + β r unclipped,
``epochs_per_iteration`` back-propagation epochs on it per grasp, one grasp per
iteration. Its stochastic action selector is proportional (P = M / Σ M) unless
``RPNConfig`` says otherwise; ``rpn_boltzmann_*`` repeats the loop with Lin's Boltzmann
selector, and ``rpn_epochs_sweep`` with one epoch per iteration.

The loops replay the recorded trials: each iteration presents an object of the class,
classifies one of its recorded curls (re-sensed with fresh noise) into H(x), lets the
learner choose an action, and replays one recorded trial of that object and action.

The reward is the paper's r = −2 S(x) + 1 with S(x) the trained slip network's output on
the trial's first post-release window. It does not see grip force or crushing, so it
cannot rank two actions that both hold; worse, a light grasp that holds often leaves a
finger reading 0 at two levels, which the slip network has seen with slip, so its mean r
is below a firmer grasp's (``mean_reward_per_class_action``,
``classes_where_reward_ranks_optimal_first``). What r can identify is the set of
non-slipping actions: ``no_slip_grasp_rate_after_15``; ``success_grasp_rate_after_15``
(no slip and no crush: a holding, non-crushing grasp) and the strict
``optimal_grasp_rate_after_15`` are reported beside it, and the two definitions are
written into results.json (``grasp_optimum_definition``, ``paper_reward_identifies``).
The ``grip_cost`` variant (beyond the paper) subtracts λ × the mean finger reading / 127
from r.

Run folder::

    config.json  metrics.jsonl  results.json  ours_vs_paper.md
    checkpoints/{data,hardness,slip}.safetensors
    figures/{fig3_hardness,fig4_slip_training,fig7_rpn_weights,curls,learners}.{png,svg}
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from neuromanip.config import check_range, knob
from neuromanip.errors import UserError
from neuromanip.figures import new_figure, save_figure
from neuromanip.nets.competitive import CompetitiveConfig, CompetitiveLayer
from neuromanip.nets.rpn import (
    N_GRASP_ACTIONS,
    ClassifiedRPN,
    GraspLearner,
    MultiLayerRPN,
    RPNConfig,
    SoftmaxPolicyGradient,
    ThompsonSampling,
    reward_from_slip,
)
from neuromanip.nets.slip_mlp import (
    PAPER_LEARNING_RATES,
    TARGET_SSE,
    SlipMLP,
    SlipNetConfig,
    train_adam,
    train_backprop,
)
from neuromanip.runs import (
    append_jsonl,
    atomic_write_bytes,
    atomic_write_json,
    load_checkpoint,
    open_run_folder,
    save_checkpoint,
    to_jsonable,
)
from neuromanip.sim.grasp.hand import (
    CURL_SAMPLES,
    HOLD_SAMPLES,
    GraspHand,
    GraspHandConfig,
    RawTrace,
    Sensed,
    curl_features,
    sense,
    trial_slipped,
    window_slip_labels,
)
from neuromanip.sim.grasp.objects import NEW_OBJECT, TEST_OBJECTS, TRAINING_OBJECTS, ObjectSpec
from neuromanip.sim.grasp.tactile import (
    COUNTS_MAX,
    SAMPLE_PERIOD_S,
    SENSORS_PER_FINGER,
    SLIP_LAG_SAMPLES,
    TactileConfig,
    finger_readings,
    force_counts,
    six_levels,
    two_levels,
)

PAPER = {
    "slip_mean_output_with_slip": 0.9863,
    "slip_mean_output_without_slip": 0.0003,
    "optimal_grasp_rate_after_15": 0.975,
    "new_object_experiments": 10,
    "new_object_epochs": 500,
    "new_object_retrain_s_at_most": 60.0,
    "slip_target_sse": TARGET_SSE,
    "slip_best_learning_rate": 1.01,
    "slip_best_hidden": 6,
    "hardness_neurons": 6,
    "rpn_iterations": 15,
}
"""The seed's numbers (section 2)."""

DT_SCALE = CURL_SAMPLES + HOLD_SAMPLES
"""Δt is scaled by the 35 samples of the curl and hold phases."""
FORCE_SCALE = float(COUNTS_MAX)
SLIP_FINGERS = 3
"""The slip network reads the three fingers (not the thumb)."""
FIG7_CLASS = 2
"""Figure 7 shows H(x) = 3, the third class (index 2) in our soft-to-hard order."""
FIG7_SETTINGS: tuple[tuple[float, float], ...] = ((0.1, 5.0), (5.0, 0.1), (5.0, 5.0))
"""(β, η) of Figure 7's panels: left β = 0.1, η = 5; middle β = 5, η = 0.1; right both 5
(the seed's caption is cut off after "right:"; "both β and η too large" is what its text
describes for the third case)."""
REPLAY_DRAWS = 16
"""Noise draws per recorded trial and curl replayed by the learning loops."""
OPTIMUM_DEFINITION = (
    "strict optimum (optimal_grasp_rate_after_15): per hardness class, the action of least "
    "mean grip force among those that hold without slip and without crushing in at least "
    "success_rate_required of the class's training trials (simulator ground truth)"
)
REWARD_IDENTIFIES = (
    "r = -2 S(x) + 1 sees only slip: it can single out the set of non-slipping actions "
    "(no_slip_grasp_rate_after_15), not the least-force one nor crushing "
    "(success_grasp_rate_after_15 = holding and not crushing); where several actions hold "
    "it cannot rank them, and S(x) is higher on light holding grasps, so r favours firmer ones"
)
CHECKPOINT_KINDS = {"data": "grasp-data", "hardness": "grasp-hardness", "slip": "grasp-slip"}


@dataclasses.dataclass(frozen=True)
class GraspStudyConfig:
    """Scale and constants of the grasp study; the defaults are the quick scale."""

    seed: int = knob(0, "master seed of the study (placements, noise, initial weights)")
    curl_repeats: int = knob(3, "curling experiments per training and test object")
    grasp_repeats: int = knob(3, "grasp trials per object and action (placements)")
    new_object_experiments: int = knob(10, "curls of the new object (seed: about 10)")
    slip_hidden_sweep: tuple[int, ...] = knob((3, 6, 9), "hidden widths of the Figure 4 sweep")
    slip_seeds: int = knob(3, "initialisations per slip-network sweep cell")
    slip_max_epochs: int = knob(4000, "back-propagation epochs at most per slip run")
    raw_epochs: int = knob(1500, "Adam epochs of the raw-reading slip detector")
    rpn_runs: int = knob(30, "independent seeded learning runs per hardness class")
    rpn_iterations: int = knob(15, "grasp iterations per class (seed: 15)")
    rpn_sweep_eta: tuple[float, ...] = knob((0.1, 1.0, 5.0), "learning rates of the RPN sweep")
    rpn_sweep_beta: tuple[float, ...] = knob((0.1, 1.0, 5.0), "damping constants of the sweep")
    learner_iterations: int = knob(40, "iterations per class when counting to 97.5%")
    success_rate_required: float = knob(
        0.95, "success rate an action needs over a class's trials to count as good"
    )
    grip_cost: float = knob(
        0.5, "beyond the paper: lambda of r = -2 S + 1 - lambda * mean finger reading / 127"
    )
    torch_threads: int = knob(1, "torch intra-op threads")

    def __post_init__(self) -> None:
        owner = "GraspStudyConfig"
        check_range(owner, "curl_repeats", self.curl_repeats, 1, 1000)
        check_range(owner, "grasp_repeats", self.grasp_repeats, 1, 1000)
        check_range(owner, "new_object_experiments", self.new_object_experiments, 1, 1000)
        check_range(owner, "slip_seeds", self.slip_seeds, 1, 100)
        check_range(owner, "slip_max_epochs", self.slip_max_epochs, 1, 10**7)
        check_range(owner, "raw_epochs", self.raw_epochs, 1, 10**6)
        check_range(owner, "rpn_runs", self.rpn_runs, 1, 10**5)
        check_range(owner, "rpn_iterations", self.rpn_iterations, 1, 10**5)
        check_range(owner, "learner_iterations", self.learner_iterations, 1, 10**5)
        check_range(owner, "success_rate_required", self.success_rate_required, 0.0, 1.0)
        check_range(owner, "grip_cost", self.grip_cost, 0.0, 10.0)
        check_range(owner, "torch_threads", self.torch_threads, 1, 256)
        if not self.slip_hidden_sweep or any(h < 1 for h in self.slip_hidden_sweep):
            raise UserError(
                f"{owner}: slip_hidden_sweep={self.slip_hidden_sweep!r} needs widths >= 1"
            )
        if not self.rpn_sweep_eta or not self.rpn_sweep_beta:
            raise UserError(f"{owner}: the RPN sweep needs at least one eta and one beta")

    @classmethod
    def full(cls, **overrides: Any) -> GraspStudyConfig:
        """The full scale: more repeats, runs and epochs (about 10–20 min on one core)."""
        base: dict[str, Any] = {
            "curl_repeats": 10,
            "grasp_repeats": 10,
            "slip_hidden_sweep": (2, 4, 6, 8, 10),
            "slip_seeds": 5,
            "slip_max_epochs": 20000,
            "raw_epochs": 3000,
            "rpn_runs": 200,
        }
        base.update(overrides)
        return cls(**base)


# --- data ------------------------------------------------------------------------------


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


def features_of(sensed_pots: np.ndarray, sensed_counts: np.ndarray) -> np.ndarray:
    """Scaled hardness features [Δt / 35, F_max / 127] of one curl's readings."""
    f = curl_features(Sensed(counts=sensed_counts, pots=sensed_pots))
    return np.array([f.delta_t_units / DT_SCALE, f.max_force_counts / FORCE_SCALE])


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


def majority_patterns(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distinct input rows, each labelled by the majority of its windows (ties → slip).

    Returns (patterns, labels, counts). The paper's 6 binary inputs admit at most 64
    patterns; training on the distinct ones makes the SSE target reachable.
    """
    patterns, inverse, counts = np.unique(x, axis=0, return_inverse=True, return_counts=True)
    slip_votes = np.bincount(inverse.reshape(-1), weights=y, minlength=len(patterns))
    labels = (slip_votes * 2 >= counts).astype(np.float64)
    return patterns, labels, counts


def best_pattern_accuracy(x: np.ndarray, y: np.ndarray) -> float:
    """The highest accuracy any detector of these inputs can reach on (x, y): each distinct
    input row is given its majority label, so trials sharing a row with the other label
    are the irreducible errors."""
    _, inverse, counts = np.unique(x, axis=0, return_inverse=True, return_counts=True)
    slips = np.bincount(inverse.reshape(-1), weights=(y > 0.5).astype(np.float64))
    return float(np.maximum(slips, counts - slips).sum() / len(y))


def classified_maker(n_classes: int, config: RPNConfig) -> Callable[[int], GraspLearner]:
    """A factory of fresh classified RPNs (one per learning run)."""

    def make(_run: int) -> GraspLearner:
        return ClassifiedRPN(n_classes, config)

    return make


# --- the study -------------------------------------------------------------------------


class GraspStudy:
    """Runs the grasp study into a run folder; ``run()`` returns the results."""

    def __init__(
        self,
        config: GraspStudyConfig | None = None,
        out_dir: str | Path = "runs/grasp",
        *,
        hand: GraspHandConfig | None = None,
        tactile: TactileConfig | None = None,
        rpn: RPNConfig | None = None,
        slip: SlipNetConfig | None = None,
        hardness: CompetitiveConfig | None = None,
        mjcf_path: str | Path | None = None,
        resume: bool = False,
        progress: Callable[[str], None] | None = None,
    ) -> None:
        self.config = config or GraspStudyConfig()
        self.mjcf_path = mjcf_path
        self.hand_config = hand or GraspHandConfig()
        self.tactile = tactile or TactileConfig()
        self.rpn = rpn or RPNConfig()
        self.slip = slip or SlipNetConfig()
        self.hardness = hardness or CompetitiveConfig()
        self.out = Path(out_dir)
        self.progress = progress or (lambda _: None)
        self.results: dict[str, Any] = {}
        self._prepare(resume)

    # -- run folder -----------------------------------------------------------------------
    @property
    def config_json(self) -> dict[str, Any]:
        """The resolved configuration written to config.json."""
        return {
            "study": to_jsonable(self.config),
            "hand": to_jsonable(self.hand_config),
            "tactile": to_jsonable(self.tactile),
            "rpn": to_jsonable(self.rpn),
            "slip": to_jsonable(self.slip),
            "hardness": to_jsonable(self.hardness),
            "mjcf": None if self.mjcf_path is None else str(self.mjcf_path),
            "objects": {
                "training": to_jsonable(TRAINING_OBJECTS),
                "test": to_jsonable(TEST_OBJECTS),
                "new": to_jsonable(NEW_OBJECT),
            },
        }

    def _prepare(self, resume: bool) -> None:
        open_run_folder(self.out, self.config_json, resume=resume)

    def _checkpoint(self, stage: str) -> Path:
        return self.out / "checkpoints" / f"{stage}.safetensors"

    def _metric(self, record: dict[str, Any]) -> None:
        append_jsonl(self.out / "metrics.jsonl", record)

    def _rng(self, *stream: int) -> np.random.Generator:
        return np.random.default_rng([self.config.seed, *stream])

    # -- stage 1: data --------------------------------------------------------------------
    def collect(self) -> None:
        """Simulate (or load) the curling experiments and grasp trials."""
        path = self._checkpoint("data")
        self.hand = GraspHand(self.hand_config, self.tactile, mjcf_path=self.mjcf_path)
        if path.exists():
            tensors, meta = load_checkpoint(path, kind=CHECKPOINT_KINDS["data"])
            self.curls = TraceBank.from_tensors(tensors, "curls", None)
            self.new_curls = TraceBank.from_tensors(tensors, "new", None)
            self.trials = TraceBank.from_tensors(tensors, "trials", meta["release_sample"])
            self.data_wall_s = float(meta["wall_s"])
            self.sim_s = float(meta["sim_s"])
            return
        start = time.perf_counter()
        cfg = self.config
        rng = self._rng(1)
        hand = self.hand
        specs = self.objects
        curls: list[tuple[int, int, int, RawTrace]] = []
        for i, spec in enumerate(specs):
            self.progress(f"curling {spec.name}")
            for rep in range(cfg.curl_repeats):
                curls.append((i, -1, rep, hand.curl(spec, offset_m=hand.draw_offset(rng))))
        new = [
            (len(specs), -1, rep, hand.curl(NEW_OBJECT, offset_m=hand.draw_offset(rng)))
            for rep in range(cfg.new_object_experiments)
        ]
        trials: list[tuple[int, int, int, RawTrace]] = []
        for i, spec in enumerate(specs):
            self.progress(f"grasp trials {spec.name}")
            for action in range(N_GRASP_ACTIONS):
                for rep in range(cfg.grasp_repeats):
                    trace = hand.grasp(spec, action, offset_m=hand.draw_offset(rng))
                    trials.append((i, action, rep, trace))
        release = trials[0][3].release_sample
        self.curls = TraceBank.stack(curls, None)
        self.new_curls = TraceBank.stack(new, None)
        self.trials = TraceBank.stack(trials, release)
        self.data_wall_s = time.perf_counter() - start
        n_samples = len(curls) * curls[0][3].n_samples + len(new) * new[0][3].n_samples
        n_samples += len(trials) * trials[0][3].n_samples
        self.sim_s = n_samples * SAMPLE_PERIOD_S
        tensors = {
            **self.curls.tensors("curls"),
            **self.new_curls.tensors("new"),
            **self.trials.tensors("trials"),
        }
        meta = {"release_sample": release, "wall_s": self.data_wall_s, "sim_s": self.sim_s}
        save_checkpoint(path, tensors, meta, kind=CHECKPOINT_KINDS["data"])
        self._metric({"stage": "data", "wall_s": self.data_wall_s, "sim_s": self.sim_s})

    @property
    def objects(self) -> tuple[ObjectSpec, ...]:
        """Training objects then test objects (their indices in the banks)."""
        return TRAINING_OBJECTS + TEST_OBJECTS

    @property
    def n_train(self) -> int:
        """Number of training objects (the first indices)."""
        return len(TRAINING_OBJECTS)

    def _sensed(self, bank: TraceBank, i: int, rng: np.random.Generator | None) -> Any:
        return sense(bank.trace(i), self.tactile, rng)

    def curl_feature_table(self, bank: TraceBank, stream: int) -> np.ndarray:
        """Scaled (Δt, F_max) of every curl in ``bank``, sensed with seeded noise."""
        rng = self._rng(2, stream)
        rows = []
        for i in range(len(bank)):
            s = self._sensed(bank, i, rng)
            rows.append(features_of(s.pots, s.counts))
        return np.array(rows)

    # -- stage 2: hardness ----------------------------------------------------------------
    def hardness_network(self) -> dict[str, Any]:
        """Train the competitive layer, test it, and retrain for the new object."""
        cfg = self.hardness
        x_all = self.curl_feature_table(self.curls, 0)
        train = self.curls.object_index < self.n_train
        x_train, x_test = x_all[train], x_all[~train]
        x_new = self.curl_feature_table(self.new_curls, 1)
        gen = torch.Generator().manual_seed(self.config.seed + 11)
        layer = CompetitiveLayer(n_inputs=2, n_neurons=cfg.n_neurons)
        layer.init_from_samples(torch.as_tensor(x_train), gen)
        start = time.perf_counter()
        errors = layer.fit(
            torch.as_tensor(x_train),
            epochs=cfg.epochs,
            learning_rate=cfg.learning_rate,
            generator=gen,
        )
        train_s = time.perf_counter() - start
        # Order the classes from soft to hard (by the force feature) so indices are stable.
        order = torch.argsort(layer.weight[:, 1])
        layer = CompetitiveLayer.from_weight(layer.weight[order])
        self.hrn = layer
        d_train = layer.distances(torch.as_tensor(x_train)).min(dim=1).values.numpy()
        d_test = layer.distances(torch.as_tensor(x_test)).min(dim=1).values.numpy()
        w = layer.weight.numpy()
        gaps = np.linalg.norm(w[:, None] - w[None], axis=2)
        spacing = float(np.min(gaps + np.eye(len(w)) * 1e9, axis=1).mean())
        # The training objects' classes, by majority over their curls.
        winners = layer(torch.as_tensor(x_all)).numpy()
        self.object_class = np.array(
            [
                int(
                    np.bincount(
                        winners[self.curls.object_index == i], minlength=layer.n_neurons
                    ).argmax()
                )
                for i in range(len(self.objects))
            ]
        )
        self.curl_features = x_all
        # New object: ten experiments, one new neuron, 500 epochs over old and new inputs.
        retrained = CompetitiveLayer.from_weight(layer.weight.clone())
        before = retrained(torch.as_tensor(x_train)).numpy()
        new_class = retrained.add_neuron(torch.as_tensor(x_new[0]))
        union = torch.as_tensor(np.vstack([x_train, x_new]))
        start = time.perf_counter()
        retrained.fit(union, epochs=cfg.epochs, learning_rate=cfg.learning_rate, generator=gen)
        retrain_s = time.perf_counter() - start
        after = retrained(torch.as_tensor(x_train)).numpy()
        new_winners = retrained(torch.as_tensor(x_new)).numpy()
        d_new_before = layer.distances(torch.as_tensor(x_new)).min(dim=1).values.numpy()
        sim_new_s = self.new_curls.touch_n.shape[1] * SAMPLE_PERIOD_S * len(self.new_curls)
        self.retrained = retrained
        self.hardness_data: dict[str, Any] = {
            "x_train": x_train,
            "x_test": x_test,
            "x_new": x_new,
            "weights": w,
            "retrained": retrained.weight.numpy(),
            "errors": errors,
        }
        save_checkpoint(
            self._checkpoint("hardness"),
            {"weight": layer.weight, "retrained": retrained.weight},
            {"object_class": self.object_class.tolist()},
            kind=CHECKPOINT_KINDS["hardness"],
        )
        per_sim_s = self.data_wall_s / max(self.sim_s, 1e-9)
        out = {
            "hardness_neurons": layer.n_neurons,
            "hardness_train_s": train_s,
            "hardness_train_assignment_distance": float(d_train.mean()),
            "hardness_test_assignment_distance": float(d_test.mean()),
            "hardness_test_assignment_distance_max": float(d_test.max()),
            "hardness_neuron_spacing": spacing,
            "hardness_test_distance_over_spacing": float(d_test.mean() / spacing),
            "hardness_classes_used": len(set(self.object_class[: self.n_train].tolist())),
            "hardness_object_class": {
                s.name: int(c) for s, c in zip(self.objects, self.object_class, strict=True)
            },
            "new_object_experiments": len(x_new),
            "new_object_epochs": cfg.epochs,
            "new_object_retrain_s": retrain_s,
            "new_object_sim_s": sim_new_s,
            "new_object_data_wall_s": sim_new_s * per_sim_s,
            "new_object_total_wall_s": retrain_s + sim_new_s * per_sim_s,
            "new_object_distance_before": float(d_new_before.mean()),
            "new_object_assigned_to_new_neuron": float(np.mean(new_winners == new_class)),
            "old_assignments_kept": float(np.mean(before == after)),
        }
        self._metric(
            {"stage": "hardness", **{k: v for k, v in out.items() if not isinstance(v, dict)}}
        )
        return out

    def classify(self, counts: np.ndarray, pots: np.ndarray) -> int:
        """H(x) of one sensed curl."""
        x = features_of(pots, counts)
        return int(self.hrn(torch.as_tensor(x[None]))[0])

    # -- stage 3: slip --------------------------------------------------------------------
    def slip_windows(
        self, objects: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(binary inputs, raw inputs, labels, trial index, window end) of the trials of
        the given objects, sensed with noise from ``rng``."""
        bank = self.trials
        release = int(bank.release_sample or 0)
        xb, xr, ys, idx, ends = [], [], [], [], []
        for i in np.flatnonzero(np.isin(bank.object_index, objects)):
            trace = bank.trace(int(i))
            s = sense(trace, self.tactile, rng)
            starts = window_starts(trace.n_samples, release)
            labels = window_slip_labels(trace, self.hand_config, SLIP_LAG_SAMPLES)[starts]
            xb.append(binary_windows(s.counts, starts))
            xr.append(raw_windows(s.counts, starts))
            ys.append(labels)
            idx.append(np.full(len(starts), i))
            ends.append(starts + SLIP_LAG_SAMPLES)
        return (
            np.concatenate(xb),
            np.concatenate(xr),
            np.concatenate(ys).astype(np.float64),
            np.concatenate(idx),
            np.concatenate(ends),
        )

    def trial_examples(
        self, objects: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """The paper's examples, one per grasp trial ("operation"): the three fingers'
        2-level readings at release and 2 samples later, labelled by the trial's slip."""
        bank = self.trials
        release = int(bank.release_sample or 0)
        xs, ys = [], []
        for i in np.flatnonzero(np.isin(bank.object_index, objects)):
            trace = bank.trace(int(i))
            rows = trace.touch_n[[release, release + SLIP_LAG_SAMPLES]]
            xs.append(trial_inputs(force_counts(rows, self.tactile, rng))[None])
            ys.append(float(trial_slipped(trace, self.hand_config)))
        return np.concatenate(xs), np.array(ys)

    def slip_network(self) -> dict[str, Any]:
        """Train, sweep and test the slip network; compare window detectors (beyond)."""
        cfg = self.config
        train_objects = np.arange(self.n_train)
        test_objects = np.arange(self.n_train, len(self.objects))
        # The paper's network on the training objects' grasp trials.
        tx, ty = self.trial_examples(train_objects, self._rng(3, 0))
        vx, vy = self.trial_examples(test_objects, self._rng(3, 1))
        patterns, labels, _ = majority_patterns(tx, ty)
        px, pt = torch.as_tensor(patterns), torch.as_tensor(labels)
        sweep: dict[str, Any] = {}
        histories: dict[tuple[int, float], list[list[float]]] = {}
        for hidden in cfg.slip_hidden_sweep:
            for eta in PAPER_LEARNING_RATES:
                cell = []
                for seed in range(cfg.slip_seeds):
                    gen = torch.Generator().manual_seed(1000 * seed + hidden)
                    net = SlipMLP(
                        6, (hidden, hidden), generator=gen, init_range=self.slip.init_range
                    )
                    run_cfg = dataclasses.replace(
                        self.slip,
                        hidden=(hidden, hidden),
                        learning_rate=eta,
                        max_epochs=cfg.slip_max_epochs,
                    )
                    cell.append(train_backprop(net, px, pt, run_cfg))
                    histories.setdefault((hidden, eta), []).append(cell[-1].sse)
                done = [r.converged_epoch for r in cell if r.converged_epoch is not None]
                sweep[f"h{hidden}_eta{eta:g}"] = {
                    "converged": len(done),
                    "runs": len(cell),
                    "median_epochs": float(np.median(done)) if done else None,
                    "final_sse_median": float(np.median([r.sse[-1] for r in cell])),
                }
        self.slip_histories = histories
        gen = torch.Generator().manual_seed(cfg.seed + 21)
        net = SlipMLP(6, self.slip.hidden, generator=gen, init_range=self.slip.init_range)
        paper_run = train_backprop(net, px, pt, self.slip)
        self.sdn = net
        with torch.no_grad():
            out_test = net(torch.as_tensor(vx)).numpy()
            out_train = net(torch.as_tensor(tx)).numpy()
        slip = vy > 0.5
        train_slip = ty > 0.5
        out: dict[str, Any] = {
            "slip_train_trials": len(ty),
            "slip_train_patterns": len(patterns),
            # SSE 0.006 is met on the distinct majority-labelled patterns; on the trials
            # themselves the SSE cannot fall below the trials whose pattern also occurs
            # with the other label (the information limit of the 6 binary inputs).
            "slip_train_sse_on_trials": float(((out_train - ty) ** 2).sum()),
            "slip_train_best_possible_accuracy": best_pattern_accuracy(tx, ty),
            "slip_test_best_possible_accuracy": best_pattern_accuracy(vx, vy),
            "slip_test_patterns_unseen_in_training": float(
                np.mean([not (patterns == row).all(axis=1).any() for row in vx])
            ),
            "slip_train_mean_output_with_slip": float(out_train[train_slip].mean())
            if train_slip.any()
            else None,
            "slip_train_mean_output_without_slip": float(out_train[~train_slip].mean())
            if (~train_slip).any()
            else None,
            "slip_test_trials": len(vy),
            "slip_test_slip_fraction": float(vy.mean()),
            "slip_converged_epoch": paper_run.converged_epoch,
            "slip_final_sse": float(paper_run.sse[-1]),
            "slip_mean_output_with_slip": float(out_test[slip].mean()) if slip.any() else None,
            "slip_mean_output_without_slip": float(out_test[~slip].mean())
            if (~slip).any()
            else None,
            "slip_accuracy": float(np.mean((out_test > 0.5) == slip)),
            "slip_train_accuracy": float(np.mean((out_train > 0.5) == (ty > 0.5))),
            "slip_sweep": sweep,
        }
        # Beyond the paper: window detectors, 2-level (6–6–6–1) against raw readings.
        xb, xr, y, _, _ = self.slip_windows(train_objects, self._rng(3, 2))
        wxb, wxr, wy, widx, wend = self.slip_windows(test_objects, self._rng(3, 3))
        wpat, wlab, _ = majority_patterns(xb, y)
        gen = torch.Generator().manual_seed(cfg.seed + 22)
        binary = SlipMLP(6, self.slip.hidden, generator=gen, init_range=self.slip.init_range)
        binary_run = train_backprop(binary, torch.as_tensor(wpat), torch.as_tensor(wlab), self.slip)
        gen = torch.Generator().manual_seed(cfg.seed + 31)
        raw = SlipMLP(xr.shape[1], (16, 8), generator=gen, init_range=0.3)
        train_adam(raw, torch.as_tensor(xr), torch.as_tensor(y), epochs=cfg.raw_epochs)
        with torch.no_grad():
            b_test = binary(torch.as_tensor(wxb)).numpy()
            r_test = raw(torch.as_tensor(wxr)).numpy()
        self.raw_detector = raw
        w_slip = wy > 0.5
        d_bin = self._delays(b_test, widx, wend)
        d_raw = self._delays(r_test, widx, wend)
        out.update(
            {
                "window_train_windows": len(y),
                "window_test_windows": len(wy),
                "window_test_slip_fraction": float(wy.mean()),
                "binary_window_converged_epoch": binary_run.converged_epoch,
                "binary_window_slip_accuracy": float(np.mean((b_test > 0.5) == w_slip)),
                "raw_slip_accuracy": float(np.mean((r_test > 0.5) == w_slip)),
                "raw_slip_mean_output_with_slip": float(r_test[w_slip].mean())
                if w_slip.any()
                else None,
                "raw_slip_mean_output_without_slip": float(r_test[~w_slip].mean())
                if (~w_slip).any()
                else None,
                "slip_detection_delay_ms": d_bin["median_ms"],
                "slip_detected_fraction": d_bin["detected"],
                "raw_slip_detection_delay_ms": d_raw["median_ms"],
                "raw_slip_detected_fraction": d_raw["detected"],
                "slip_test_trials_slipping": d_bin["trials"],
            }
        )
        save_checkpoint(
            self._checkpoint("slip"),
            {
                **{f"sdn.{k}": v.detach() for k, v in net.state_dict().items()},
                **{f"window.{k}": v.detach() for k, v in binary.state_dict().items()},
                **{f"raw.{k}": v.detach() for k, v in raw.state_dict().items()},
            },
            {"hidden": list(self.slip.hidden), "raw_hidden": [16, 8]},
            kind=CHECKPOINT_KINDS["slip"],
        )
        self._metric({"stage": "slip", **{k: v for k, v in out.items() if not isinstance(v, dict)}})
        return out

    def _delays(self, output: np.ndarray, trial: np.ndarray, end: np.ndarray) -> dict[str, Any]:
        """Detection delay (ms) on slipping test trials: from the slip onset (the first
        instant the object has fallen ``window_slip_threshold_m`` since release,
        interpolated between samples) to the end of the first window the detector
        flags (output > 0.5)."""
        bank = self.trials
        release = int(bank.release_sample or 0)
        delays = []
        trials = 0
        for i in np.unique(trial):
            trace = bank.trace(int(i))
            if not trial_slipped(trace, self.hand_config):
                continue
            trials += 1
            fall = trace.object_m[release, 2] - trace.object_m[:, 2]
            k = int(np.argmax(fall > self.hand_config.window_slip_threshold_m))
            if k == 0:
                continue
            f0, f1 = fall[k - 1], fall[k]
            onset = (
                k - 1 + (self.hand_config.window_slip_threshold_m - f0) / (f1 - f0)
            ) * SAMPLE_PERIOD_S
            mine = (trial == i) & (output > 0.5) & (end >= release)
            if mine.any():
                delays.append((end[mine].min() * SAMPLE_PERIOD_S - onset) * 1000.0)
        return {
            "median_ms": float(np.median(delays)) if delays else None,
            "detected": float(len(delays) / trials) if trials else None,
            "trials": trials,
        }

    # -- stage 4: grasping ----------------------------------------------------------------
    def ground_truth(self) -> dict[str, Any]:
        """Success rates per class and action, mean grip forces, and the optimal actions."""
        bank = self.trials
        cfg = self.hand_config
        n_classes = self.hrn.n_neurons
        release = int(bank.release_sample or 0)
        slipped = np.array([trial_slipped(bank.trace(i), cfg) for i in range(len(bank))])
        crush_limit = np.array(
            [self.objects[o].crush_strain * cfg.object_radius_m for o in bank.object_index]
        )
        crushed = bank.compression_m.max(axis=1) > crush_limit
        success = ~slipped & ~crushed
        grip = bank.grip_n[:, release - 1]
        rate = np.full((n_classes, N_GRASP_ACTIONS), np.nan)
        hold = np.full((n_classes, N_GRASP_ACTIONS), np.nan)
        force = np.full((n_classes, N_GRASP_ACTIONS), np.nan)
        optimal = np.full(n_classes, -1)
        train_trial = bank.object_index < self.n_train
        trial_class = self.object_class[bank.object_index]
        need = self.config.success_rate_required
        for c in range(n_classes):
            for a in range(N_GRASP_ACTIONS):
                mask = train_trial & (trial_class == c) & (bank.action == a)
                if mask.any():
                    rate[c, a] = success[mask].mean()
                    hold[c, a] = (~slipped[mask]).mean()
                    force[c, a] = grip[mask].mean()
            if np.isnan(rate[c]).all():
                continue
            ok = rate[c] >= need
            if ok.any():
                optimal[c] = int(np.flatnonzero(ok)[np.argmin(force[c][ok])])
            else:
                optimal[c] = int(np.nanargmax(rate[c]))
        self.success_rate = rate
        self.optimal = optimal
        self.success_ok = np.nan_to_num(rate, nan=0.0) >= need
        self.no_slip_ok = np.nan_to_num(hold, nan=0.0) >= need
        per_object = {}
        for o, spec in enumerate(self.objects):
            mine = [(bank.object_index == o) & (bank.action == a) for a in range(N_GRASP_ACTIONS)]
            per_object[spec.name] = {
                "success_rate": [float(success[m].mean()) for m in mine],
                "slip_rate": [float(slipped[m].mean()) for m in mine],
                "grip_n": [float(grip[m].mean()) for m in mine],
                "max_compression_mm": [float(1000 * bank.compression_m[m].max()) for m in mine],
            }
        return {
            "optimal_action_per_class": [int(a) for a in optimal],
            "success_rate_per_class": np.where(np.isnan(rate), -1.0, rate).round(4).tolist(),
            "grip_force_n_per_class": np.where(np.isnan(force), -1.0, force).round(3).tolist(),
            "trial_slip_fraction": float(slipped.mean()),
            "trial_crush_fraction": float(crushed.mean()),
            "ground_truth_per_object": per_object,
            "successful_actions_per_class": [int(h.sum()) for h in self.success_ok],
            "no_slip_actions_per_class": [int(h.sum()) for h in self.no_slip_ok],
        }

    def prepare_replay(self) -> None:
        """Sense every recorded trial and curl ``REPLAY_DRAWS`` times with fresh noise.

        A learning iteration replays one recorded trial of the chosen (object, action)
        with one of these noise draws: S(x) from the slip network, the grip reading, and
        H(x) from a recorded curl of the object.
        """
        rng = self._rng(45)
        bank = self.trials
        release = int(bank.release_sample or 0)
        rows = bank.touch_n[:, [release, release + SLIP_LAG_SAMPLES]]
        slip = np.zeros((len(bank), REPLAY_DRAWS))
        grip = np.zeros((len(bank), REPLAY_DRAWS))
        for d in range(REPLAY_DRAWS):
            counts = force_counts(rows, self.tactile, rng)
            with torch.no_grad():
                slip[:, d] = self.sdn(torch.as_tensor(trial_inputs(counts))).numpy()
            grip[:, d] = finger_readings(counts[:, 0]).mean(axis=1) / COUNTS_MAX
        self.replay_slip, self.replay_grip = slip, grip
        curls = self.curls
        seen = np.zeros((len(curls), REPLAY_DRAWS), dtype=np.int64)
        for i in range(len(curls)):
            for d in range(REPLAY_DRAWS):
                s = self._sensed(curls, i, rng)
                seen[i, d] = self.classify(s.counts, s.pots)
        self.replay_class = seen
        self._trial_index = {
            (o, a): np.flatnonzero((bank.object_index == o) & (bank.action == a))
            for o in range(len(self.objects))
            for a in range(N_GRASP_ACTIONS)
        }
        self._curl_index = {
            o: np.flatnonzero(curls.object_index == o) for o in range(len(self.objects))
        }

    def reward_table(self) -> dict[str, Any]:
        """The paper's reward as the learners see it: the mean r = −2 S(x) + 1 of each class
        and action over the replayed training trials, beside the strict optimum's."""
        pool = self._class_pool()
        n_classes = self.hrn.n_neurons
        table = np.full((n_classes, N_GRASP_ACTIONS), np.nan)
        for c, objs in pool.items():
            for a in range(N_GRASP_ACTIONS):
                rows = np.concatenate([self._trial_index[(int(o), a)] for o in objs])
                table[c, a] = float(np.mean(1.0 - 2.0 * self.replay_slip[rows]))
        classes = sorted(pool)
        strict = [float(table[c, self.optimal[c]]) for c in classes]
        best = [float(np.nanmax(table[c])) for c in classes]
        return {
            "mean_reward_per_class_action": np.where(np.isnan(table), -9.0, table)
            .round(4)
            .tolist(),
            "least_force_holding_mean_reward_per_class": [round(v, 4) for v in strict],
            "best_mean_reward_per_class": [round(v, 4) for v in best],
            "classes_where_reward_ranks_optimal_first": int(
                sum(v >= b - 1e-9 for v, b in zip(strict, best, strict=True))
            ),
        }

    def _class_pool(self) -> dict[int, np.ndarray]:
        """Training objects per class (classes without objects are absent)."""
        pool: dict[int, np.ndarray] = {}
        for c in range(self.hrn.n_neurons):
            objs = np.flatnonzero(self.object_class[: self.n_train] == c)
            if len(objs) and self.optimal[c] >= 0:
                pool[c] = objs
        return pool

    def _grasp_once(
        self, obj: int, action: int, rng: np.random.Generator, grip_cost: float
    ) -> float:
        """Steps 3–5: replay a recorded trial of (object, action); r = −2 S(x) + 1
        (minus ``grip_cost`` × the mean finger reading / 127 in the beyond-paper variant)."""
        trials = self._trial_index[(obj, action)]
        i = int(trials[rng.integers(len(trials))])
        d = int(rng.integers(REPLAY_DRAWS))
        return reward_from_slip(self.replay_slip[i, d]) - grip_cost * self.replay_grip[i, d]

    def _observe_class(self, obj: int, rng: np.random.Generator) -> int:
        """Step 1's H(x): a recorded curl of the object, sensed afresh, classified."""
        curls = self._curl_index[obj]
        i = int(curls[rng.integers(len(curls))])
        return int(self.replay_class[i, int(rng.integers(REPLAY_DRAWS))])

    def _rates(self, learner: GraspLearner, c: int) -> tuple[float, float, float]:
        p = learner.probabilities(c)
        return (
            float(p[self.optimal[c]]),
            float(p[self.success_ok[c]].sum()),
            float(p[self.no_slip_ok[c]].sum()),
        )

    def run_learner(
        self,
        make: Callable[[int], GraspLearner],
        *,
        iterations: int,
        runs: int,
        stream: int,
        grip_cost: float = 0.0,
    ) -> dict[str, np.ndarray]:
        """Present each class's objects ``iterations`` times per run (steps 1–8); returns
        P(optimal), P(a successful action), P(a non-slipping action) after every
        iteration, each of shape (runs, classes, iterations + 1)."""
        pool = self._class_pool()
        classes = sorted(pool)
        curves = np.zeros((3, runs, len(classes), iterations + 1))
        for run in range(runs):
            learner = make(run)
            rng = self._rng(40, stream, run)
            for ci, c in enumerate(classes):
                curves[:, run, ci, 0] = self._rates(learner, c)
                for it in range(iterations):
                    obj = int(pool[c][rng.integers(len(pool[c]))])
                    seen = self._observe_class(obj, rng)
                    action = learner.select(seen, rng)
                    learner.update(seen, action, self._grasp_once(obj, action, rng, grip_cost))
                    curves[:, run, ci, it + 1] = self._rates(learner, c)
        return {
            "optimal": curves[0],
            "success": curves[1],
            "no_slip": curves[2],
            "classes": np.array(classes),
        }

    @staticmethod
    def iterations_to(curve: np.ndarray, level: float = 0.975) -> tuple[float | None, float]:
        """Median first iteration with P ≥ ``level`` over runs × classes (None when fewer
        than half reach it), and the fraction that reach it."""
        flat = curve.reshape(-1, curve.shape[-1])
        reached = flat >= level
        hit = reached.any(axis=1)
        first = np.where(hit, reached.argmax(axis=1), np.inf)
        median = float(np.median(first))
        return (median if math.isfinite(median) else None), float(hit.mean())

    def grasping(self) -> dict[str, Any]:
        """The integrated loop: classified RPN, its sweep, the ML-RPN and the bandits."""
        cfg = self.config
        n_classes = self.hrn.n_neurons
        k = cfg.rpn_iterations
        self.prepare_replay()
        out: dict[str, Any] = {
            "grasp_optimum_definition": OPTIMUM_DEFINITION,
            "paper_reward_identifies": REWARD_IDENTIFIES,
        }
        out.update(self.reward_table())
        # (η, β) sweep on tuning runs (stream 1), scored by what the paper's reward can see
        # (choosing a non-slipping action); the best cell is evaluated on fresh runs.
        sweep = {}
        best: tuple[float, float, float] | None = None
        for eta in cfg.rpn_sweep_eta:
            for beta in cfg.rpn_sweep_beta:
                rpn_cfg = dataclasses.replace(self.rpn, learning_rate=eta, damping=beta)
                res = self.run_learner(
                    classified_maker(n_classes, rpn_cfg),
                    iterations=k,
                    runs=cfg.rpn_runs,
                    stream=1,
                )
                cell = {
                    name: float(res[name][..., -1].mean())
                    for name in ("optimal", "success", "no_slip")
                }
                sweep[f"eta{eta:g}_beta{beta:g}"] = cell
                self._metric({"stage": "rpn_sweep", "eta": eta, "beta": beta, **cell})
                if best is None or cell["no_slip"] > best[0]:
                    best = (cell["no_slip"], eta, beta)
        assert best is not None
        _, eta, beta = best
        chosen = dataclasses.replace(self.rpn, learning_rate=eta, damping=beta)
        self.chosen_rpn = chosen
        boltzmann = dataclasses.replace(chosen, selector="boltzmann")
        learners: dict[str, tuple[Callable[[int], GraspLearner], float]] = {
            "rpn": (lambda _r: ClassifiedRPN(n_classes, chosen), 0.0),
            "rpn_boltzmann": (lambda _r: ClassifiedRPN(n_classes, boltzmann), 0.0),
            "thompson": (lambda r: ThompsonSampling(n_classes), 0.0),
            "softmax_pg": (lambda _r: SoftmaxPolicyGradient(n_classes, step=0.5), 0.0),
        }
        if cfg.grip_cost > 0:
            learners["rpn_grip_cost"] = (lambda _r: ClassifiedRPN(n_classes, chosen), cfg.grip_cost)
            learners["thompson_grip_cost"] = (
                lambda r: ThompsonSampling(n_classes),
                cfg.grip_cost,
            )
        self.curves = {}
        for stream, (name, (make, cost)) in enumerate(learners.items()):
            res = self.run_learner(
                make,
                iterations=cfg.learner_iterations,
                runs=cfg.rpn_runs,
                stream=2 + stream,
                grip_cost=cost,
            )
            self.curves[name] = res
            for what in ("optimal", "success", "no_slip"):
                med, frac = self.iterations_to(res[what])
                out[f"{name}_{what}_rate_after_15"] = float(res[what][..., k].mean())
                out[f"{name}_iterations_to_975_{what}"] = med
                out[f"{name}_reached_975_{what}_fraction"] = frac
            self._metric(
                {
                    "stage": "learner",
                    "learner": name,
                    "optimal": out[f"{name}_optimal_rate_after_15"],
                }
            )
        # Sensitivity to the open number of back-propagation epochs per iteration.
        epochs_sweep = {}
        for epochs in sorted({1, chosen.epochs_per_iteration}):
            res = self.run_learner(
                classified_maker(
                    n_classes, dataclasses.replace(chosen, epochs_per_iteration=epochs)
                ),
                iterations=k,
                runs=cfg.rpn_runs,
                stream=2,
            )
            epochs_sweep[f"epochs{epochs}"] = {
                name: float(res[name][..., k].mean()) for name in ("optimal", "success", "no_slip")
            }
        out["rpn_epochs_sweep"] = epochs_sweep
        main = self.curves["rpn"]
        classes = list(main["classes"])
        out.update(
            {
                "rpn_learning_rate": eta,
                "rpn_damping": beta,
                "rpn_epochs_per_iteration": chosen.epochs_per_iteration,
                "rpn_selector": chosen.selector,
                "rpn_sweep": sweep,
                "rpn_runs": cfg.rpn_runs,
                "optimal_grasp_rate_after_15": out["rpn_optimal_rate_after_15"],
                "success_grasp_rate_after_15": out["rpn_success_rate_after_15"],
                "no_slip_grasp_rate_after_15": out["rpn_no_slip_rate_after_15"],
                "optimal_grasp_rate_after_15_per_class": main["optimal"][..., k]
                .mean(axis=0)
                .round(4)
                .tolist(),
                "optimal_grasp_rate_after_15_fig7_class": float(
                    main["optimal"][:, classes.index(FIG7_CLASS), k].mean()
                )
                if FIG7_CLASS in classes
                else None,
            }
        )
        # Figure 7: class 3's weights over a short period, for the paper's (β, η) settings.
        self.fig7: dict[tuple[float, float], np.ndarray] = {}
        pool = self._class_pool()
        if FIG7_CLASS in pool:
            for b, e in FIG7_SETTINGS:
                rpn = ClassifiedRPN(
                    n_classes, dataclasses.replace(self.rpn, learning_rate=e, damping=b)
                )
                rng = self._rng(50, int(b * 10), int(e * 10))
                history = [rpn.weight[FIG7_CLASS].copy()]
                for _ in range(2 * k):
                    obj = int(pool[FIG7_CLASS][rng.integers(len(pool[FIG7_CLASS]))])
                    action = rpn.select(FIG7_CLASS, rng)
                    rpn.update(FIG7_CLASS, action, self._grasp_once(obj, action, rng, 0.0))
                    history.append(rpn.weight[FIG7_CLASS].copy())
                self.fig7[(b, e)] = np.array(history)
        out.update(self.new_class_comparison(chosen))
        return out

    def new_class_comparison(self, rpn_cfg: RPNConfig) -> dict[str, Any]:
        """Classified vs multiple-hidden-layer RPN when a hardness class appears late.

        Each class c is held out in turn: both learners first learn the other classes
        (``rpn_iterations`` grasps each), then meet c. The classified RPN starts c from a
        fresh set; the ML-RPN keeps all its weights and only sees c's new prototype.
        Reported: P(a non-slipping action) and P(optimal) on c before its first grasp and
        after 15.
        """
        cfg = self.config
        pool = self._class_pool()
        classes = sorted(pool)
        if len(classes) < 2:
            return {}
        prototypes = self.hrn.weight.numpy()
        runs = max(1, cfg.rpn_runs // 4)
        k = cfg.rpn_iterations
        res = {
            name: np.zeros((runs, len(classes), k + 1, 2)) for name in ("classified", "multilayer")
        }
        for run in range(runs):
            for hi, held in enumerate(classes):
                others = [c for c in classes if c != held]
                for ni, name in enumerate(res):
                    rng = self._rng(60, run, hi, ni)
                    learner: GraspLearner
                    if name == "classified":
                        learner = ClassifiedRPN(self.hrn.n_neurons, rpn_cfg)
                    else:
                        gen = torch.Generator().manual_seed(7000 + 31 * run + hi)
                        learner = MultiLayerRPN(prototypes, rpn_cfg, generator=gen)
                    for _ in range(k):
                        for c in others:
                            obj = int(pool[c][rng.integers(len(pool[c]))])
                            a = learner.select(c, rng)
                            learner.update(c, a, self._grasp_once(obj, a, rng, 0.0))
                    for it in range(k + 1):
                        p = learner.probabilities(held)
                        res[name][run, hi, it] = (
                            p[self.no_slip_ok[held]].sum(),
                            p[self.optimal[held]],
                        )
                        if it == k:
                            break
                        obj = int(pool[held][rng.integers(len(pool[held]))])
                        a = learner.select(held, rng)
                        learner.update(held, a, self._grasp_once(obj, a, rng, 0.0))
        self.new_class_curves = res
        out = {}
        for name, arr in res.items():
            out[f"new_class_{name}_no_slip_at_start"] = float(arr[:, :, 0, 0].mean())
            out[f"new_class_{name}_no_slip_after_15"] = float(arr[:, :, k, 0].mean())
            out[f"new_class_{name}_optimal_after_15"] = float(arr[:, :, k, 1].mean())
        return out

    # -- figures and tables -----------------------------------------------------------------
    def figures(self) -> None:
        """Figures 3, 4 and 7, the curling traces and the learners' curves."""
        figs = self.out / "figures"
        h = self.hardness_data
        fig, ax = new_figure(6.0, 4.5)
        scale = np.array([DT_SCALE, FORCE_SCALE])
        ax.scatter(*(h["x_train"] * scale).T, marker="+", s=60, color="C0", label="training inputs")
        ax.scatter(
            *(h["weights"] * scale).T,
            marker="o",
            s=80,
            facecolors="none",
            edgecolors="C3",
            label="trained neurons",
        )
        ax.scatter(
            *(h["x_test"] * scale).T,
            marker="*",
            s=70,
            color="C2",
            label="test inputs (not trained)",
        )
        ax.scatter(*(h["x_new"] * scale).T, marker="x", s=40, color="C4", label="new object")
        new_w = h["retrained"][-1] * scale
        ax.scatter(
            [new_w[0]],
            [new_w[1]],
            marker="o",
            s=120,
            facecolors="none",
            edgecolors="C4",
            label="added neuron (retrained)",
        )
        ax.set_xlabel("Δt (units of 1/7 s)")
        ax.set_ylabel("maximum force reading (7-bit)")
        ax.set_title("Figure 3: competitive hardness network")
        ax.legend(fontsize=7, loc="lower right")
        save_figure(fig, figs / "fig3_hardness")

        fig, axes = new_figure(11.0, 3.6)
        fig.clf()
        axes = fig.subplots(1, 3, sharey=True)
        for ax, eta in zip(axes, PAPER_LEARNING_RATES, strict=True):
            for hi, hidden in enumerate(self.config.slip_hidden_sweep):
                for s, hist in enumerate(self.slip_histories.get((hidden, eta), [])):
                    ax.plot(
                        np.maximum(hist, 1e-6),
                        color=f"C{hi}",
                        lw=1.6 if hidden == 6 else 0.8,
                        alpha=0.9 if hidden == 6 else 0.5,
                        label=f"hidden {hidden}" if s == 0 else None,
                    )
            ax.axhline(TARGET_SSE, color="k", ls="--", lw=0.8)
            ax.set_yscale("log")
            ax.set_title(f"η = {eta:g}")
            ax.set_xlabel("epoch")
        axes[0].set_ylabel("sum-squared error")
        axes[0].legend(fontsize=7)
        fig.suptitle("Figure 4: slip network training (target SSE 0.006)")
        save_figure(fig, figs / "fig4_slip_training")

        if self.fig7:
            fig, _ = new_figure(11.0, 3.6)
            fig.clf()
            axes = fig.subplots(1, 3, sharey=True)
            for ax, ((b, e), weights) in zip(axes, self.fig7.items(), strict=False):
                for a in range(N_GRASP_ACTIONS):
                    lw = 2.2 if a == self.optimal[FIG7_CLASS] else 1.0
                    ax.plot(weights[:, a], lw=lw, label=f"a{a + 1}")
                ax.set_title(f"β = {b:g}, η = {e:g}")
                ax.set_xlabel("iteration")
            axes[0].set_ylabel(f"synaptic weight (class {FIG7_CLASS + 1})")
            axes[0].legend(fontsize=6, ncol=2)
            best = self.optimal[FIG7_CLASS] + 1
            fig.suptitle(f"Figure 7: classified RPN weights (thick: optimal action a{best})")
            save_figure(fig, figs / "fig7_rpn_weights")

        fig, axes = new_figure(10.0, 3.6)
        fig.clf()
        axes = fig.subplots(1, 2)
        t = np.arange(self.curls.travel.shape[1]) * SAMPLE_PERIOD_S
        rng = self._rng(70)
        for o in range(self.n_train):
            i = int(np.flatnonzero(self.curls.object_index == o)[0])
            s = self._sensed(self.curls, i, rng)
            axes[0].plot(t, s.pots[:, 1], lw=1, label=self.objects[o].name)
            axes[1].plot(t, finger_readings(s.counts)[:, 1], lw=1)
        axes[0].set_xlabel("time (s)")
        axes[0].set_ylabel("potentiometer p(t) (8-bit)")
        axes[1].set_xlabel("time (s)")
        axes[1].set_ylabel("finger2 force reading (7-bit)")
        axes[0].legend(fontsize=6)
        fig.suptitle("Curling experiments: 3 s curl, 2 s hold, 3 s straighten")
        save_figure(fig, figs / "curls")

        fig, axes = new_figure(10.0, 3.6)
        fig.clf()
        axes = fig.subplots(1, 2, sharey=True)
        for name, res in self.curves.items():
            axes[0].plot(res["optimal"].mean(axis=(0, 1)), label=name)
            axes[1].plot(res["no_slip"].mean(axis=(0, 1)), label=name)
        for ax, what in zip(axes, ("the optimal action", "a non-slipping action"), strict=True):
            ax.axhline(0.975, color="k", ls="--", lw=0.8)
            ax.axvline(self.config.rpn_iterations, color="k", ls=":", lw=0.8)
            ax.set_xlabel("iterations per class")
            ax.set_title(f"P(choose {what})")
        axes[0].legend(fontsize=6)
        save_figure(fig, figs / "learners")

    def table(self, results: dict[str, Any]) -> str:
        """The ours-vs-paper table (Markdown)."""
        rows = [
            (
                "slip network mean output with slip",
                "0.9863",
                results.get("slip_mean_output_with_slip"),
            ),
            (
                "slip network mean output without slip",
                "0.0003",
                results.get("slip_mean_output_without_slip"),
            ),
            (
                "slip network reaches SSE 0.006 (6–6–6–1, η = 1.01)",
                "yes",
                results.get("slip_converged_epoch"),
            ),
            (
                "optimal grasp chosen after 15 iterations (ours: strict, least-force holding)",
                "0.975",
                results.get("optimal_grasp_rate_after_15"),
            ),
            (
                "classes where r ranks the least-force holding grasp first",
                "—",
                results.get("classes_where_reward_ranks_optimal_first"),
            ),
            (
                "a successful grasp (no slip, no crush) chosen after 15",
                "—",
                results.get("success_grasp_rate_after_15"),
            ),
            (
                "a non-slipping grasp chosen after 15 (what r rewards)",
                "—",
                results.get("no_slip_grasp_rate_after_15"),
            ),
            (
                "a non-slipping grasp chosen after 15, Boltzmann selector (beyond)",
                "—",
                results.get("rpn_boltzmann_no_slip_rate_after_15"),
            ),
            ("new object: experiments", "≈ 10", results.get("new_object_experiments")),
            ("new object: retraining epochs", "500", results.get("new_object_epochs")),
            (
                "new object: retraining time (s)",
                "< 60 (incl. data)",
                results.get("new_object_retrain_s"),
            ),
            (
                "test objects fall close to trained neurons (distance / neuron spacing)",
                "qualitative",
                results.get("hardness_test_distance_over_spacing"),
            ),
        ]

        def fmt(v: Any) -> str:
            if isinstance(v, float):
                return f"{v:.4g}"
            return "—" if v is None else str(v)

        lines = ["| quantity | paper | ours |", "|---|---|---|"]
        lines += [f"| {q} | {p} | {fmt(o)} |" for q, p, o in rows]
        return "\n".join(lines) + "\n"

    # -- driver -----------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Run every stage; write results.json, the table and the figures."""
        torch.set_num_threads(self.config.torch_threads)
        start = time.perf_counter()
        self.progress("data")
        self.collect()
        results: dict[str, Any] = {
            "data_wall_s": self.data_wall_s,
            "data_sim_s": self.sim_s,
            "data_realtime_factor": self.sim_s / max(self.data_wall_s, 1e-9),
            "n_curls": len(self.curls),
            "n_trials": len(self.trials),
        }
        self.progress("hardness network")
        results.update(self.hardness_network())
        self.progress("slip network")
        results.update(self.slip_network())
        self.progress("ground truth")
        results.update(self.ground_truth())
        self.progress("grasping action network")
        results.update(self.grasping())
        for key, value in PAPER.items():
            results[f"paper_{key}"] = value
        results["wall_s"] = time.perf_counter() - start
        self.results = results
        atomic_write_json(self.out / "results.json", results)
        atomic_write_bytes(self.out / "ours_vs_paper.md", self.table(results).encode())
        self.progress("figures")
        self.figures()
        return results
