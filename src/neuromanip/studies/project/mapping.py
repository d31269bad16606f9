"""One mapping of reaching study III (Eq. 5-9): a source network of arm a read through
a target network of arm b on the target's inputs, every metric of every variant.

Every target network j of arm b rolls out ``fit_episodes`` greedy episodes (the inputs X
that fit P, duplicates removed, as the seed says) and ``validation_episodes`` fresh ones
(X^V, paper: 300). For every source network i of arm a (mapping "a-b", source a, target
b, as the paper) the source sees the target's inputs through the input transform
(``analysis.transform_observations``; a = b: unchanged):

* linear (Eq. 5, λ = ``lam``) with the balanced and (a ≠ b) the naive transform;
* greedy (Eq. 2 nearest source, distances over the fit episodes) on a = b;
* the same from the random baselines of arm a;
* for a = b pairs also λ ∈ ``benchmark_lambdas`` (Figure 6A);
* layer-wise: Eq. 9 𝒫 of the all-to-all linear P and linear CKA of every layer pair
  (:mod:`neuromanip.analysis.cka`, beyond the paper); on the a-a cells and the reuse
  experiment's cell also the Ē of a projection fit from source layer i alone to target
  layer j alone (Figure 6C; 36 fits per mapping, so not everywhere).

Metrics Ē, S, C (Eq. 6-8) are evaluated on X^V. The fit inputs come from other episodes
than X^V (different seeds), both greedy episodes of the target network. Each mapping is
cached in ``DIR/mappings/<key>.json``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Mapping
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
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.run_folder import finite
from neuromanip.runs import atomic_write_json
from neuromanip.studies.project.config import ProjectConfig
from neuromanip.studies.project.networks import FIT, VAL, ArmNetworks
from neuromanip.studies.prune.seeds import derived_seed


def flat_activations(net: MLPEnsemble, obs: np.ndarray) -> np.ndarray:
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
        seed=derived_seed(config.seed, n_joints, FIT, m),
        arm=arm,
        member=0,
    )
    val = sample_episode_observations(
        net,
        episodes=config.validation_episodes,
        seed=derived_seed(config.seed, n_joints, VAL, m),
        arm=arm,
        member=0,
    )
    flat = fit.reshape(-1, fit.shape[-1])
    _, first = np.unique(flat, axis=0, return_index=True)
    return TargetInputs(
        fit, val, np.sort(first), flat_activations(net, fit), flat_activations(net, val)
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
        B_fit = flat_activations(source, _source_obs(inputs.fit_obs, a, b, transform))
        B_val = flat_activations(source, _source_obs(inputs.val_obs, a, b, transform))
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
    atomic_write_json(path, finite(record))
    return record
