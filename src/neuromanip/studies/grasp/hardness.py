"""Stage 2 of the grasp study: the hardness recognition network (section 2.1).

A competitive layer of 6 neurons learns the training objects' curl features (Δt, F_max);
its classes are ordered soft to hard (by the force feature) so their indices are stable.
The test objects' distance to their winners says how well it generalises (Figure 3).
The new object: ``new_object_experiments`` recorded curls (Figure 3), one neuron added
at the first of them, and the layer's epochs (500) over the old and new inputs, timed
(section 2.1.1); ``new_object.py`` counts the curls until that neuron settles.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from neuromanip.nets.competitive import CompetitiveConfig, CompetitiveLayer
from neuromanip.nets.rpn import ClassifiedRPN, MultiLayerRPN
from neuromanip.rl.grasp_policy import save_grasp_policy
from neuromanip.runs import load_checkpoint, save_checkpoint
from neuromanip.sim.grasp.tactile import SAMPLE_PERIOD_S, TactileConfig
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.data import (
    N_TRAIN,
    OBJECTS,
    GraspData,
    curl_feature_table,
    features_of,
)

HARDNESS_KIND = "grasp-hardness"


@dataclasses.dataclass
class HardnessNetwork:
    """The trained layer H(x) and the class of every object (majority over its curls)."""

    layer: CompetitiveLayer
    object_class: np.ndarray

    @property
    def n_classes(self) -> int:
        """Hardness classes (neurons) of the layer."""
        return int(self.layer.n_neurons)

    def classify(self, counts: np.ndarray, pots: np.ndarray) -> int:
        """H(x) of one sensed curl."""
        x = features_of(pots, counts)
        return int(self.layer(torch.as_tensor(x[None]))[0])

    def save(self, path: Path, retrained: CompetitiveLayer) -> None:
        """Write the layer, the retrained layer and the object classes to a checkpoint."""
        save_checkpoint(
            path,
            {"weight": self.layer.weight, "retrained": retrained.weight},
            {"object_class": self.object_class.tolist()},
            kind=HARDNESS_KIND,
        )

    def save_policy(self, path: Path, rpn: ClassifiedRPN | MultiLayerRPN) -> None:
        """Write the layer with a grasping action network as a ``grasp-policy`` checkpoint
        (``rl.policy.load_policy`` makes it a Grasp-v0 policy)."""
        save_grasp_policy(path, self.layer, rpn)

    @classmethod
    def load(cls, path: Path) -> HardnessNetwork:
        """The network saved by ``save``."""
        tensors, meta = load_checkpoint(path, kind=HARDNESS_KIND)
        layer = CompetitiveLayer.from_weight(tensors["weight"])
        return cls(layer, np.array(meta["object_class"], dtype=np.int64))


@dataclasses.dataclass
class HardnessStage:
    """What the hardness stage hands on: the network, its results and Figure 3's data."""

    network: HardnessNetwork
    retrained: CompetitiveLayer
    results: dict[str, Any]
    figure: dict[str, np.ndarray]


def _fit_ordered(
    x_train: np.ndarray, cfg: CompetitiveConfig, gen: torch.Generator
) -> tuple[CompetitiveLayer, float]:
    """The layer trained on ``x_train``, its neurons ordered soft to hard; its train time."""
    layer = CompetitiveLayer(n_inputs=2, n_neurons=cfg.n_neurons)
    layer.init_from_samples(torch.as_tensor(x_train), gen)
    start = time.perf_counter()
    layer.fit(
        torch.as_tensor(x_train), epochs=cfg.epochs, learning_rate=cfg.learning_rate, generator=gen
    )
    train_s = time.perf_counter() - start
    order = torch.argsort(layer.weight[:, 1])
    return CompetitiveLayer.from_weight(layer.weight[order]), train_s


def _object_classes(
    layer: CompetitiveLayer, x_all: np.ndarray, object_index: np.ndarray
) -> np.ndarray:
    """Each object's class: the majority winner over its curls."""
    winners = layer(torch.as_tensor(x_all)).numpy()
    return np.array(
        [
            int(np.bincount(winners[object_index == i], minlength=layer.n_neurons).argmax())
            for i in range(len(OBJECTS))
        ]
    )


def retrain_with_new_object(
    layer: CompetitiveLayer,
    x_train: np.ndarray,
    x_new: np.ndarray,
    cfg: CompetitiveConfig,
    gen: torch.Generator,
) -> tuple[CompetitiveLayer, dict[str, float]]:
    """Section 2.1.1's retraining: one new neuron at the new object's first curl, then the
    layer's epochs over old and new inputs (``retrain_s``: the epochs alone, timed)."""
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
    return retrained, {
        "retrain_s": retrain_s,
        "distance_before": float(d_new_before.mean()),
        "assigned_to_new_neuron": float(np.mean(new_winners == new_class)),
        "old_assignments_kept": float(np.mean(before == after)),
    }


def all_curl_features(data: GraspData, tactile: TactileConfig, seed: int) -> np.ndarray:
    """The scaled (Δt, F_max) of every recorded curl, training and test objects (seeded)."""
    return curl_feature_table(data.curls, tactile, seed, 0)


def neuron_spacing(weight: np.ndarray) -> float:
    """The mean distance from each neuron (rows of ``weight``) to its nearest neighbour."""
    gaps = np.linalg.norm(weight[:, None] - weight[None], axis=2)
    return float(np.min(gaps + np.eye(len(weight)) * 1e9, axis=1).mean())


def train_hardness(
    data: GraspData, config: GraspStudyConfig, tactile: TactileConfig, cfg: CompetitiveConfig
) -> HardnessStage:
    """Train the competitive layer, test it, and retrain it for the new object."""
    x_all = all_curl_features(data, tactile, config.seed)
    train = data.curls.object_index < N_TRAIN
    x_train, x_test = x_all[train], x_all[~train]
    x_new = curl_feature_table(data.new_curls, tactile, config.seed, 1)
    gen = torch.Generator().manual_seed(config.seed + 11)
    layer, train_s = _fit_ordered(x_train, cfg, gen)
    d_train = layer.distances(torch.as_tensor(x_train)).min(dim=1).values.numpy()
    d_test = layer.distances(torch.as_tensor(x_test)).min(dim=1).values.numpy()
    w = layer.weight.numpy()
    spacing = neuron_spacing(w)
    object_class = _object_classes(layer, x_all, data.curls.object_index)
    retrained, new = retrain_with_new_object(layer, x_train, x_new, cfg, gen)
    sim_new_s = data.new_curls.touch_n.shape[1] * SAMPLE_PERIOD_S * len(data.new_curls)
    per_sim_s = data.wall_s / max(data.sim_s, 1e-9)
    results = {
        "hardness_neurons": layer.n_neurons,
        "hardness_train_s": train_s,
        "hardness_train_assignment_distance": float(d_train.mean()),
        "hardness_test_assignment_distance": float(d_test.mean()),
        "hardness_test_assignment_distance_max": float(d_test.max()),
        "hardness_neuron_spacing": spacing,
        "hardness_test_distance_over_spacing": float(d_test.mean() / spacing),
        "hardness_classes_used": len(set(object_class[:N_TRAIN].tolist())),
        "hardness_object_class": {
            s.name: int(c) for s, c in zip(OBJECTS, object_class, strict=True)
        },
        "new_object_curls_recorded": len(x_new),
        "new_object_epochs": cfg.epochs,
        "new_object_retrain_s": new["retrain_s"],
        "new_object_sim_s": sim_new_s,
        "new_object_data_wall_s": sim_new_s * per_sim_s,
        "new_object_total_wall_s": new["retrain_s"] + sim_new_s * per_sim_s,
        "new_object_distance_before": new["distance_before"],
        "new_object_assigned_to_new_neuron": new["assigned_to_new_neuron"],
        "old_assignments_kept": new["old_assignments_kept"],
    }
    figure = {
        "x_train": x_train,
        "x_test": x_test,
        "x_new": x_new,
        "weights": w,
        "retrained": retrained.weight.numpy(),
    }
    return HardnessStage(HardnessNetwork(layer, object_class), retrained, results, figure)
