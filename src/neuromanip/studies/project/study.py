"""Reaching study III (Feldotto et al. 2022, section 6): projections of neuron activation
between networks trained on arms of 2-4 joints (Eq. 5-9, Figures 6-7).

Procedure (``neuromanip reach project``):

1. Per arm n in ``joints``: train M networks and prune each in ``prune_steps`` reduction
   steps with retraining (:class:`neuromanip.studies.prune.study.PruneStudy` in
   ``DIR/prune/n{n}``, reused or resumed; layer removal off). The networks of a mapping
   are the validated networks after the last step. Random (Xavier) baselines of each arm
   have the average pruned widths of that arm (rounded), ``networks`` of them.
2. Every target network j of arm b rolls out ``fit_episodes`` greedy episodes (the
   inputs X that fit P, duplicates removed, as the seed says) and ``validation_episodes``
   fresh ones (X^V, paper: 300). For every source network i of arm a (mapping "a-b",
   source a, target b, as the paper) the source sees the target's inputs through the
   input transform (``analysis.transform_observations``; a = b: unchanged):
   * linear (Eq. 5, λ = ``lam``) with the balanced and (a ≠ b) the naive transform;
   * greedy (Eq. 2 nearest source, distances over the fit episodes);
   * the same linear / greedy map from the random baselines of arm a;
   * for 3-3-style a = b pairs also λ ∈ ``benchmark_lambdas`` (Figure 6A);
   * layer-wise: Eq. 9 𝒫 (6 × 6) of the all-to-all linear P and linear CKA of every layer
     pair (:mod:`neuromanip.analysis.cka`, beyond the paper); on the a-a cells and the
     reuse experiment's cell also the Ē of a projection fit from source layer i alone
     to target layer j alone (Figure 6C table; 36 fits per mapping, so not everywhere).
   Metrics Ē, S, C (Eq. 6-8) are evaluated on X^V. Mappings of a network onto itself
   (reflexive) are reported apart: the a-a cells average the M(M-1) other pairs (the
   paper's 25 per cell included its 5 reflexive ones, which would pull 3-3 towards 0).
3. The reuse experiment (:mod:`neuromanip.studies.project.reuse`, beyond the paper).

Each mapping's numbers are written to ``DIR/mappings/<key>.json`` atomically when done,
so a rerun (``resume``) recomputes nothing finished. ``DIR/results.json`` holds flat
named numbers (``linear_3_3_normalized_error_mean`` …), the per-cell summaries, the
mean 6 × 6 matrices and the paper's findings (1)-(5) checked against our numbers.

Choices the seed leaves open (documented once here):

* Width 48 before pruning (the seed's 3-3 baseline used 256; 48 is the width of its
  pruning study and ≈ 8× cheaper to train here); τ = 0.2, three steps (paper).
* The fit inputs come from other episodes than X^V (different seeds), both greedy
  episodes of the target network.
* Findings are judged on the means; the spreads are in results.json beside them.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, cast

import numpy as np

from neuromanip.analysis.cka import layer_cka
from neuromanip.analysis.projection import (
    INPUT_TRANSFORMS,
    InputTransform,
    cross_distance,
    layer_errors,
    layer_projection,
    project,
    projection_metrics,
    transform_observations,
)
from neuromanip.analysis.recording import record_activations
from neuromanip.analysis.sampling import sample_episode_observations
from neuromanip.config import check_choice, check_range, knob
from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.dqn import DQNConfig
from neuromanip.rl.policy import load_network
from neuromanip.runs import atomic_write_json, open_run_folder, to_jsonable
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.prune.study import PruneConfig, PruneStudy, derived_seed

METRICS = ("normalized_error", "saturation", "coverage")
# Purpose codes of derived seeds (distinct from the pruning study's 0-6).
_FIT, _VAL, _RANDOM_NET = 11, 12, 13

#: Paper values (seed 001, section 6 / Figure 6) reported next to ours.
PAPER_NETWORKS = 5
PAPER_LAMBDA = 50.0
PAPER_RANDOM_SHAPE = (46, 22, 16, 13, 8, 20)


@dataclasses.dataclass(frozen=True)
class ProjectConfig:
    """Projection study parameters (seed 001, section 6)."""

    joints: tuple[int, ...] = knob((2, 3, 4), "arms (joint counts) whose networks are mapped")
    networks: int = knob(5, "networks M trained and pruned per arm (paper: 5)")
    width: int = knob(48, "hidden width before pruning (paper's section 6 baseline: 256)")
    seed: int = knob(0, "base seed of training, pruning, sampling and random baselines")
    budget_episodes: int = knob(
        DQNConfig.budget_episodes, "training episodes per network before giving up"
    )
    prune_steps: int = knob(3, "reduction steps with retraining (paper: 3)")
    tau: float = knob(0.2, "pruning cluster threshold (paper: 0.2)")
    prune_sample_episodes: int = knob(300, "sample episodes per reduction (paper: 300)")
    prune_analysis_episodes: int = knob(
        50, "episodes of the pruning study's Figure 2 analysis (not used here)"
    )
    retrain_budget_episodes: int = knob(10_000, "episodes per retraining after a reduction")
    fit_episodes: int = knob(300, "greedy target episodes whose inputs fit P (deduplicated)")
    validation_episodes: int = knob(300, "greedy target episodes of X^V (paper: m = 300)")
    lam: float = knob(PAPER_LAMBDA, "Eq. 5 regularisation lambda (paper: 50)")
    benchmark_lambdas: tuple[float, ...] = knob(
        (5.0, 500.0), "extra lambdas of the Figure 6A benchmark on the a-a mappings"
    )
    transform: str = knob("balanced", "input transform of the main table: balanced or naive")
    layerwise_errors: bool = knob(True, "fit the 36 layer-to-layer projections (Fig. 6C)")
    reuse: bool = knob(True, "run the layer-reuse experiment (beyond the paper)")
    reuse_target_joints: int = knob(3, "arm trained with reused layers")
    reuse_source_joints: int = knob(4, "arm whose pruned network donates the layers")
    reuse_seeds: int = knob(6, "training seeds per reuse condition")
    reuse_budget_episodes: int = knob(100_000, "training episodes before a reuse run is censored")
    arm_networks: tuple[tuple[int, int], ...] = knob(
        (), "(joints, M) pairs: a different network count for single arms"
    )
    arm_budget_episodes: tuple[tuple[int, int], ...] = knob(
        (), "(joints, episodes) pairs: a different training budget for single arms"
    )
    only_revalidated: bool = knob(
        False,
        "map only the networks that passed validation again after the last reduction step "
        "(the paper averages over networks that passed; default: every pruned network)",
    )
    include_unvalidated: bool = knob(
        False, "also use networks that never passed validation (paper: validated only)"
    )
    max_steps: int = knob(60, "control steps per episode (paper: 60)")
    dqn_overrides: tuple[tuple[str, Any], ...] = knob(
        (), "extra DQNConfig fields as (name, value) pairs, e.g. for seconds-long smoke runs"
    )

    def __post_init__(self) -> None:
        joints = tuple(int(j) for j in self.joints) if isinstance(self.joints, tuple | list) else ()
        if not joints or len(set(joints)) != len(joints) or any(not 2 <= j <= 7 for j in joints):
            raise UserError(
                f"--joints: {self.joints!r} is not allowed; give distinct joint counts 2 to 7, "
                "e.g. 2,3,4"
            )
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "dqn_overrides", tuple((str(k), v) for k, v in self.dqn_overrides))
        for name in ("arm_networks", "arm_budget_episodes"):
            pairs = tuple((int(k), int(v)) for k, v in getattr(self, name))
            if any(k not in joints for k, _ in pairs):
                raise UserError(f"{name}: {pairs!r}; every joint count must be in --joints")
            object.__setattr__(self, name, pairs)
        object.__setattr__(self, "lam", float(self.lam))
        object.__setattr__(self, "tau", float(self.tau))
        object.__setattr__(
            self, "benchmark_lambdas", tuple(float(v) for v in self.benchmark_lambdas)
        )
        owner = "ProjectConfig"
        check_range(owner, "networks", self.networks, 1, 64)
        check_range(owner, "prune_steps", self.prune_steps, 1, 20)
        check_range(owner, "fit_episodes", self.fit_episodes, 1, 100_000)
        check_range(owner, "validation_episodes", self.validation_episodes, 1, 100_000)
        check_range(owner, "reuse_seeds", self.reuse_seeds, 1, 64)
        check_range(owner, "reuse_budget_episodes", self.reuse_budget_episodes, 1, 10**8)
        if not (math.isfinite(self.lam) and self.lam >= 0.0):
            raise UserError(f"--lam: {self.lam!r} is not allowed; use a finite lambda >= 0")
        if any(not (math.isfinite(v) and v >= 0.0) for v in self.benchmark_lambdas):
            raise UserError(f"benchmark_lambdas: {self.benchmark_lambdas!r}; each must be >= 0")
        check_choice(owner, "transform", self.transform, INPUT_TRANSFORMS)
        if self.reuse and not {self.reuse_target_joints, self.reuse_source_joints} <= set(joints):
            raise UserError(
                f"reuse_target_joints / reuse_source_joints: {self.reuse_target_joints} / "
                f"{self.reuse_source_joints} must both be among --joints {list(joints)} "
                "(or pass --no-reuse)"
            )
        # The configurations below validate the remaining fields.
        self.prune_config()
        for n in joints:
            self.dqn_config(n)

    def prune_config(self) -> PruneConfig:
        """The pruning study's configuration for every arm (layer removal off)."""
        return PruneConfig(
            tau=self.tau,
            steps=self.prune_steps,
            sample_episodes=self.prune_sample_episodes,
            analysis_episodes=self.prune_analysis_episodes,
            retrain_budget_episodes=self.retrain_budget_episodes,
            max_layer_removals=0,
            include_unvalidated=self.include_unvalidated,
        )

    def dqn_config(self, n_joints: int) -> DQNConfig:
        """The training configuration of one arm's networks."""
        return DQNConfig(
            width=self.width,
            networks=dict(self.arm_networks).get(n_joints, self.networks),
            seed=self.seed,
            budget_episodes=dict(self.arm_budget_episodes).get(n_joints, self.budget_episodes),
            **dict(self.dqn_overrides),
        )

    def arm_config(self, n_joints: int) -> ArmConfig:
        """The arm with ``n_joints`` joints (only the episode length is configurable)."""
        return ArmConfig(n_joints=n_joints, max_steps=self.max_steps)


#: Scales for ``neuromanip reproduce`` (the lead's part) and the CLI's ``--scale``.
SCALES: dict[str, dict[str, Any]] = {
    # Networks of the reach part's quick scale are adopted (same arm and DQN config), one
    # reduction step with a short retraining, 100-episode input sets; no reuse experiment.
    "quick": {
        "networks": 1,
        "prune_steps": 1,
        "retrain_budget_episodes": 1000,
        "prune_sample_episodes": 100,
        "prune_analysis_episodes": 20,
        "fit_episodes": 100,
        "validation_episodes": 100,
        "benchmark_lambdas": (),
        "reuse": False,
    },
    # M = 3 on the 3- and 4-joint arms, and on the 2-joint arm (43k episodes per network)
    # the one network of the reach part (seed 0, adopted): the README's reuse experiment
    # (its projections are reported at the paper scale, M = 5).
    "full": {
        "networks": 3,
        "budget_episodes": 70_000,
        "arm_networks": ((2, 1),),
        "arm_budget_episodes": ((2, DQNConfig.budget_episodes),),
    },
    "paper": {"networks": 5, "budget_episodes": 70_000},
}


def config_for_scale(scale: str, **overrides: Any) -> ProjectConfig:
    """The ``ProjectConfig`` of a named scale, with field overrides."""
    if scale not in SCALES:
        raise UserError(f"--scale: {scale!r} is not known; valid scales are {', '.join(SCALES)}")
    return ProjectConfig(**{**SCALES[scale], **overrides})


# --------------------------------------------------------------------------------------
# Networks: trained and pruned per arm, random baselines
# --------------------------------------------------------------------------------------


@dataclasses.dataclass
class ArmNetworks:
    """The pruned networks of one arm and its random baselines."""

    n_joints: int
    ids: list[int]
    nets: list[MLPEnsemble]
    random: list[MLPEnsemble]
    mean_widths: list[float]
    prune_results: dict[str, Any]


def revalidated_ids(prune_results: Mapping[str, Any]) -> set[int]:
    """The networks that passed validation again after the last reduction step of a
    pruning study's results (none when it has no steps)."""
    steps = prune_results.get("steps") or []
    if not steps:
        return set()
    return {int(r["network"]) for r in steps[-1]["networks"] if r["validated"]}


def prune_folder(out: Path, n_joints: int) -> Path:
    """Run folder of the pruning study of one arm."""
    return out / "prune" / f"n{n_joints}"


def arm_networks(
    out: Path,
    config: ProjectConfig,
    n_joints: int,
    *,
    trained: Path | None = None,
    log: Callable[[str], None] | None = None,
) -> ArmNetworks:
    """Train (or reuse) and prune the networks of one arm; build its random baselines."""
    arm = config.arm_config(n_joints)
    dqn = config.dqn_config(n_joints)
    folder = prune_folder(out, n_joints)
    study = PruneStudy(
        arm,
        dqn,
        config.prune_config(),
        folder,
        resume=True,
        trained=trained,
        log=log,
    )
    results = study.run(figures=False)
    ids = [int(m) for m in results["networks_pruned"]]
    if config.only_revalidated and results.get("steps"):
        ids = [m for m in ids if m in revalidated_ids(results)]
    last = config.prune_steps - 1
    nets = [load_network(folder / "steps" / f"net{m}_step{last}.safetensors")[0] for m in ids]
    widths = results.get("final_neurons_per_layer") or list(dqn.widths)
    mean_widths = [float(w) for w in widths]
    rounded = [max(1, round(w)) for w in mean_widths]
    random = [
        MLPEnsemble(
            arm.obs_dim,
            rounded,
            3 * n_joints,
            seeds=[derived_seed(config.seed, n_joints, _RANDOM_NET, r)],
        )
        for r in range(dqn.networks)
    ]
    return ArmNetworks(n_joints, ids, nets, random, mean_widths, results)


# --------------------------------------------------------------------------------------
# One mapping
# --------------------------------------------------------------------------------------


def _flat_activations(net: MLPEnsemble, obs: np.ndarray) -> np.ndarray:
    """All hidden activations of a one-member network, (episodes·steps) × Σ widths."""
    layers = record_activations(net, obs)
    rows = obs.shape[0] * obs.shape[1]
    return np.concatenate([a[0].reshape(rows, -1) for a in layers], axis=1).astype(np.float64)


@dataclasses.dataclass
class TargetInputs:
    """The fit and validation episodes of one target network, and its activations."""

    fit_obs: np.ndarray
    val_obs: np.ndarray
    unique_rows: np.ndarray
    A_fit: np.ndarray
    A_val: np.ndarray


def target_inputs(config: ProjectConfig, net: MLPEnsemble, n_joints: int, m: int) -> TargetInputs:
    """Greedy fit and validation episodes of target network m of an arm (own seeds)."""
    arm = config.arm_config(n_joints)
    fit = sample_episode_observations(
        net,
        episodes=config.fit_episodes,
        seed=derived_seed(config.seed, n_joints, _FIT, m),
        arm=arm,
        member=0,
    )
    val = sample_episode_observations(
        net,
        episodes=config.validation_episodes,
        seed=derived_seed(config.seed, n_joints, _VAL, m),
        arm=arm,
        member=0,
    )
    flat = fit.reshape(-1, fit.shape[-1])
    _, first = np.unique(flat, axis=0, return_index=True)
    return TargetInputs(
        fit, val, np.sort(first), _flat_activations(net, fit), _flat_activations(net, val)
    )


def _source_obs(obs: np.ndarray, a: int, b: int, transform: str) -> np.ndarray:
    if a == b:
        return obs
    method = cast(InputTransform, transform)
    return transform_observations(obs, source_joints=a, method=method).astype(np.float32)


def _metrics(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> dict[str, float]:
    return {k: float(v) for k, v in projection_metrics(P, A, B).items()}


def _greedy(inputs: TargetInputs, B_fit: np.ndarray, B_val: np.ndarray) -> dict[str, float]:
    episodes, steps = inputs.fit_obs.shape[:2]
    dist = cross_distance(inputs.A_fit, B_fit, episode_lengths=[steps] * episodes)
    P = project(inputs.A_fit, B_fit, method="greedy", distance=dist)
    return _metrics(P, inputs.A_val, B_val)


def map_pair(
    config: ProjectConfig,
    source: MLPEnsemble,
    target: MLPEnsemble,
    a: int,
    b: int,
    inputs: TargetInputs,
    *,
    random: bool = False,
) -> dict[str, Any]:
    """Every number of one mapping source (arm a) → target (arm b) on the target's inputs.

    Returns flat metrics per variant (``linear``, ``linear_naive``, ``greedy``,
    ``linear_lam{λ}``) and, for trained sources, the 6 × 6 matrices ``layer_projection``
    (Eq. 9), ``layer_error`` (Ē of layer-to-layer fits) and ``layer_cka``.
    """
    record: dict[str, Any] = {
        "source_widths": list(source.widths),
        "target_widths": list(target.widths),
    }
    rows = inputs.unique_rows
    transforms = [config.transform] + (
        [t for t in INPUT_TRANSFORMS if t != config.transform] if a != b else []
    )
    for transform in transforms:
        B_fit = _flat_activations(source, _source_obs(inputs.fit_obs, a, b, transform))
        B_val = _flat_activations(source, _source_obs(inputs.val_obs, a, b, transform))
        key = "linear" if transform == config.transform else f"linear_{transform}"
        P = project(inputs.A_fit[rows], B_fit[rows], method="linear", lam=config.lam)
        record[key] = _metrics(P, inputs.A_val, B_val)
        if transform != config.transform:
            continue
        record["nonzeros_per_target"] = float(np.count_nonzero(P) / P.shape[1])
        if a == b:  # Figure 6A compares the methods on networks of the same arm
            record["greedy"] = _greedy(inputs, B_fit, B_val)
            for lam in config.benchmark_lambdas:
                P_l = project(inputs.A_fit[rows], B_fit[rows], method="linear", lam=lam)
                record[f"linear_lam{lam:g}"] = _metrics(P_l, inputs.A_val, B_val)
        if random:
            continue
        src_l, tgt_l = list(source.widths), list(target.widths)
        record["layer_projection"] = layer_projection(
            P, source_layers=src_l, target_layers=tgt_l, B=B_val
        ).tolist()
        record["layer_cka"] = layer_cka(
            B_val, inputs.A_val, x_layers=src_l, y_layers=tgt_l
        ).tolist()
        reuse_cell = (a, b) == (config.reuse_source_joints, config.reuse_target_joints)
        if config.layerwise_errors and (a == b or reuse_cell):  # Fig. 6C; CKA comparison
            record["layer_error"] = layer_errors(
                inputs.A_fit[rows],
                B_fit[rows],
                inputs.A_val,
                B_val,
                source_layers=src_l,
                target_layers=tgt_l,
                lam=config.lam,
            ).tolist()
    return record


def mapping_key(a: int, i: int, b: int, j: int, *, random: bool = False) -> str:
    """File stem of one mapping: source arm a net i → target arm b net j."""
    return f"{'random' if random else 'net'}{a}_{i}-to-{b}_{j}"


def mapping_record(
    out: Path,
    config: ProjectConfig,
    arms: Mapping[int, ArmNetworks],
    a: int,
    i: int,
    b: int,
    j: int,
    inputs: TargetInputs,
    *,
    random: bool = False,
) -> dict[str, Any]:
    """``map_pair`` for source index i of arm a and target index j of arm b, cached in
    ``DIR/mappings``."""
    path = out / "mappings" / f"{mapping_key(a, i, b, j, random=random)}.json"
    if path.exists():
        return dict(json.loads(path.read_text()))
    source = arms[a].random[i] if random else arms[a].nets[i]
    start = time.perf_counter()
    record = map_pair(config, source, arms[b].nets[j], a, b, inputs, random=random)
    record.update(
        source_joints=a,
        target_joints=b,
        source_index=i,
        target_index=j,
        source_network=None if random else arms[a].ids[i],
        target_network=arms[b].ids[j],
        random_source=random,
        reflexive=(not random and a == b and i == j),
        seconds=time.perf_counter() - start,
    )
    atomic_write_json(path, record)
    return record


# --------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------


def _stats(values: list[float]) -> dict[str, float | int | None]:
    arr = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=np.float64)
    if arr.size == 0:
        return {"mean": None, "sd": None, "min": None, "max": None, "n": 0}
    return {
        "mean": float(arr.mean()),
        "sd": float(arr.std(ddof=1)) if arr.size > 1 else 0.0,
        "min": float(arr.min()),
        "max": float(arr.max()),
        "n": int(arr.size),
    }


def _mean_matrix(records: list[dict[str, Any]], key: str) -> list[list[float | None]] | None:
    mats = [np.asarray(r[key], dtype=np.float64) for r in records if key in r]
    if not mats or len({m.shape for m in mats}) != 1:
        return None
    with np.errstate(all="ignore"):
        mean = np.nanmean(np.stack(mats), axis=0)
    return [[None if not np.isfinite(v) else float(v) for v in row] for row in mean]


def summarise_cell(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean, sd, min, max and count of every variant's metrics over a cell's mappings,
    plus the mean layer-wise matrices."""
    cell: dict[str, Any] = {"mappings": len(records)}
    variants = sorted({k for r in records for k, v in r.items() if isinstance(v, dict)})
    for variant in variants:
        for metric in METRICS:
            cell[f"{variant}_{metric}"] = _stats(
                [r[variant][metric] for r in records if variant in r]
            )
    for key in ("layer_projection", "layer_error", "layer_cka"):
        cell[key] = _mean_matrix(records, key)
    return cell


def run_study(
    out: str | Path,
    config: ProjectConfig,
    *,
    trained: Mapping[int, Path] | None = None,
    figures: bool = True,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) the projection study in ``out``; write and return results.json.

    ``trained`` maps a joint count to a finished ``ReachTraining`` folder whose networks
    are adopted when its configuration equals this study's (e.g. ``reproduce``'s reach
    part); everything finished in ``out`` is reused.
    """
    from neuromanip.studies.project import figures as project_figures
    from neuromanip.studies.project.reuse import run_reuse

    folder = Path(out)
    say = log or (lambda _line: None)
    _claim(folder, config)
    start = time.perf_counter()
    arms: dict[int, ArmNetworks] = {}
    for n in config.joints:
        say(f"arm with {n} joints: training and pruning {config.dqn_config(n).networks} network(s)")
        arms[n] = arm_networks(folder, config, n, trained=(trained or {}).get(n), log=log)
    cells: dict[str, dict[str, Any]] = {}
    reflexive: list[dict[str, Any]] = []
    random_cells: dict[str, dict[str, Any]] = {}
    for b in config.joints:
        for j, net in enumerate(arms[b].nets):
            say(f"target {b} joints, network {arms[b].ids[j]}: sampling and mapping")
            inputs = target_inputs(config, net, b, arms[b].ids[j])
            for a in config.joints:
                for i in range(len(arms[a].nets)):
                    rec = mapping_record(folder, config, arms, a, i, b, j, inputs)
                    if rec["reflexive"]:
                        reflexive.append(rec)
                    else:
                        cells.setdefault(f"{a}-{b}", {"records": []})["records"].append(rec)
                for r in range(len(arms[a].random)):
                    rec = mapping_record(folder, config, arms, a, r, b, j, inputs, random=True)
                    random_cells.setdefault(f"{a}-{b}", {"records": []})["records"].append(rec)
    summary = {key: summarise_cell(c["records"]) for key, c in sorted(cells.items())}
    random_summary = {key: summarise_cell(c["records"]) for key, c in sorted(random_cells.items())}
    reflexive_summary = summarise_cell(reflexive) if reflexive else None
    results = _results(config, arms, summary, random_summary, reflexive_summary)
    results["wall_s"] = time.perf_counter() - start
    if config.reuse:  # the projections first, so they are on disk while reuse trains
        results["reuse_done"] = False
        atomic_write_json(folder / "results.json", results)
        say("reuse experiment")
        results["reuse"] = run_reuse(folder, config, arms, log=log)
        results.update({f"reuse_{k}": v for k, v in results["reuse"].items() if _is_scalar(v)})
        results["reuse_done"] = True
        results["wall_s"] = time.perf_counter() - start
    atomic_write_json(folder / "results.json", results)
    if figures:
        project_figures.draw_all(results, folder / "figures")
    return results


def _claim(folder: Path, config: ProjectConfig) -> None:
    """Claim ``folder`` (study.json); a folder holding only ``prune/`` runs is adopted."""
    if (
        not (folder / "study.json").exists()
        and folder.is_dir()
        and any(p.name not in {"prune", "mappings", "reuse"} for p in folder.iterdir())
    ):
        raise UserError(
            f"--out: {str(folder)!r} is not empty and holds no projection study; "
            "choose an empty or new folder"
        )
    # The reuse settings do not change the projections: a study may be resumed with the
    # reuse experiment switched on or resized (reuse/train guards its own configuration).
    # only_revalidated picks a subset of the same networks, whose mappings are cached by
    # network, so it may change on resume too.
    claimed = {
        k: v
        for k, v in to_jsonable(config).items()
        if not k.startswith("reuse") and k != "only_revalidated"
    }
    open_run_folder(
        folder,
        {"project": claimed},
        resume=True,
        config_name="study.json",
        what="projection study",
    )


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, bool | int | float | str)


def _mean_of(summary: Mapping[str, dict[str, Any]], key: str, field: str) -> float | None:
    stats = summary.get(key, {}).get(field)
    return None if not stats else stats.get("mean")


def _results(
    config: ProjectConfig,
    arms: Mapping[int, ArmNetworks],
    summary: dict[str, dict[str, Any]],
    random_summary: dict[str, dict[str, Any]],
    reflexive: dict[str, Any] | None,
) -> dict[str, Any]:
    results: dict[str, Any] = {
        "joints": list(config.joints),
        "networks": config.networks,
        "only_revalidated": config.only_revalidated,
        "width": config.width,
        "lam": config.lam,
        "transform": config.transform,
        "fit_episodes": config.fit_episodes,
        "validation_episodes": config.validation_episodes,
        "prune_steps": config.prune_steps,
        "paper_networks": PAPER_NETWORKS,
        "paper_lambda": PAPER_LAMBDA,
        "paper_random_shape_256": list(PAPER_RANDOM_SHAPE),
    }
    for n, arm in arms.items():
        results[f"n{n}_networks_used"] = len(arm.nets)
        results[f"n{n}_network_ids"] = arm.ids
        results[f"n{n}_pruned_neurons_per_layer"] = arm.mean_widths
        results[f"n{n}_pruned_total_neurons"] = float(sum(arm.mean_widths))
        results[f"n{n}_trained_validated"] = arm.prune_results.get("networks_validated")
    for prefix, table in (("", summary), ("random_", random_summary)):
        for key, cell in table.items():
            pair = key.replace("-", "_")
            results[f"{prefix}{pair}_mappings"] = cell["mappings"]
            for field, stats in cell.items():
                metric = next((m for m in METRICS if field.endswith("_" + m)), None)
                if metric is None or not isinstance(stats, dict):
                    continue
                variant = field[: -len(metric) - 1]
                name = f"{prefix}{variant}_{pair}_{metric}"
                results[f"{name}_mean"] = stats["mean"]
                results[f"{name}_sd"] = stats["sd"]
    if reflexive:
        for metric in METRICS:
            results[f"reflexive_linear_{metric}_mean"] = reflexive[f"linear_{metric}"]["mean"]
            results[f"reflexive_greedy_{metric}_mean"] = reflexive[f"greedy_{metric}"]["mean"]
    # Linear CKA against the projection over the layer pairs of every cell that has both.
    from neuromanip.studies.project.reuse import cka_agreement

    for key, cell in summary.items():
        agreement = cka_agreement(cell)
        for name in (
            "cka_vs_projection_all_pairs",
            "cka_vs_projection_diagonal",
            "cka_vs_layer_error_all_pairs",
        ):
            if name in agreement:
                results[f"{key.replace('-', '_')}_{name}_rho"] = agreement[name]["rho"]
    results["cells"] = summary
    results["random_cells"] = random_summary
    results["reflexive"] = reflexive
    results["findings"] = findings(config, summary, random_summary)
    results.update({f"finding_{k}": v["holds"] for k, v in results["findings"].items()})
    return results


def findings(
    config: ProjectConfig,
    summary: Mapping[str, dict[str, Any]],
    random_summary: Mapping[str, dict[str, Any]],
) -> dict[str, dict[str, Any]]:
    """The paper's findings (1)-(5) (section 6.2) checked against our cell means.

    Each entry has ``holds`` (True/False, None when the cells it needs are missing) and
    the numbers it was judged on.
    """
    E = "linear_normalized_error"
    C = "linear_coverage"
    cross = [(a, b) for a in config.joints for b in config.joints]

    def mean(key: str, field: str) -> float | None:
        return _mean_of(summary, key, field)

    out: dict[str, dict[str, Any]] = {}
    # (1) linear beats greedy (lower Ē and higher C) on the a-a mappings.
    same = [f"{a}-{a}" for a in config.joints if mean(f"{a}-{a}", E) is not None]
    lin = [mean(k, E) for k in same]
    gre = [mean(k, "greedy_normalized_error") for k in same]
    lin_c = [mean(k, C) for k in same]
    gre_c = [mean(k, "greedy_coverage") for k in same]
    out["1_linear_beats_greedy"] = {
        "holds": None
        if not same
        else bool(
            all(x < y for x, y in zip(lin, gre, strict=True) if x is not None and y is not None)
            and all(
                x > y for x, y in zip(lin_c, gre_c, strict=True) if x is not None and y is not None
            )
        ),
        "cells": same,
        "linear_error": lin,
        "greedy_error": gre,
        "linear_coverage": lin_c,
        "greedy_coverage": gre_c,
    }
    # (2) error grows and coverage falls with |a − b|.
    by_gap: dict[int, list[tuple[float, float]]] = {}
    for a, b in cross:
        e, c = mean(f"{a}-{b}", E), mean(f"{a}-{b}", C)
        if e is not None and c is not None:
            by_gap.setdefault(abs(a - b), []).append((e, c))
    gaps = sorted(by_gap)
    err_gap = [float(np.mean([v[0] for v in by_gap[g]])) for g in gaps]
    cov_gap = [float(np.mean([v[1] for v in by_gap[g]])) for g in gaps]
    out["2_worse_with_joint_difference"] = {
        "holds": None
        if len(gaps) < 2
        else bool(np.all(np.diff(err_gap) > 0) and np.all(np.diff(cov_gap) < 0)),
        "joint_difference": gaps,
        "error_mean": err_gap,
        "coverage_mean": cov_gap,
    }
    # (3) complex → simple (a > b) maps slightly better than the reverse.
    down = [mean(f"{a}-{b}", E) for a, b in cross if a > b]
    up = [mean(f"{a}-{b}", E) for a, b in cross if a < b]
    down_v = [v for v in down if v is not None]
    up_v = [v for v in up if v is not None]
    out["3_complex_into_simple_better"] = {
        "holds": None if not (down_v and up_v) else bool(np.mean(down_v) < np.mean(up_v)),
        "error_more_to_fewer_joints": float(np.mean(down_v)) if down_v else None,
        "error_fewer_to_more_joints": float(np.mean(up_v)) if up_v else None,
    }
    # (4) among cross-arm mappings 4-2 (balanced) is closest to 3-3, and 2-4 is worst.
    base = mean("3-3", E)
    others = {f"{a}-{b}": mean(f"{a}-{b}", E) for a, b in cross if a != b}
    others = {k: v for k, v in others.items() if v is not None}
    holds4: bool | None = None
    if base is not None and "4-2" in others and "2-4" in others:
        closest = min(others, key=lambda k: abs(cast(float, others[k]) - base))
        worst = max(others, key=lambda k: cast(float, others[k]))
        holds4 = closest == "4-2" and worst == "2-4"
    out["4_4to2_closest_2to4_worst"] = {
        "holds": holds4,
        "error_3_3": base,
        "error_cross": others,
        "error_4_2_naive": mean("4-2", "linear_naive_normalized_error")
        if config.transform == "balanced"
        else mean("4-2", E),
    }
    # (5) layer-wise: corresponding layers map best, first and last strongest (3-3 𝒫).
    out["5_layerwise_diagonal"] = _layer_finding(summary)
    return out


def _layer_finding(summary: Mapping[str, dict[str, Any]]) -> dict[str, Any]:
    cell = summary.get("3-3")
    if not cell or cell.get("layer_projection") is None:
        return {"holds": None}
    P = np.asarray(cell["layer_projection"], dtype=np.float64)
    if P.shape[0] != P.shape[1]:
        return {"holds": None}
    diag = np.diag(P)
    off = (P.sum(axis=0) - diag) / max(P.shape[0] - 1, 1)
    strongest = sorted(np.argsort(diag)[-2:].tolist())
    diagonal_best = bool(np.all(np.argmax(P, axis=0) == np.arange(P.shape[1])))
    first_last = strongest == [0, P.shape[0] - 1]
    record: dict[str, Any] = {
        "holds": bool(diagonal_best and first_last),
        "diagonal_is_column_max": diagonal_best,
        "first_and_last_strongest": first_last,
        "diagonal": diag.tolist(),
        "off_diagonal_mean": off.tolist(),
        "strongest_layers": [k + 1 for k in strongest],
    }
    if cell.get("layer_error") is not None:
        Ev = np.asarray(cell["layer_error"], dtype=np.float64)
        record["layer_error_diagonal"] = np.diag(Ev).tolist()
        record["layer_error_diagonal_is_column_min"] = bool(
            np.all(np.nanargmin(Ev, axis=0) == np.arange(Ev.shape[1]))
        )
    return record
