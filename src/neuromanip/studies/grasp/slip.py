"""Stage 3 of the grasp study: the slip detection network (section 2.2), one reading per
finger (the layout before the shear rows of ``shear_slip.py``; this network is the S(x)
the grasping loop replays, because its inputs come from the 36 taxels alone).

The 6–6–6–1 back-propagation network reads the three fingers' 2-level readings at
release and 2 samples (2/7 s) later, one example per grasp trial ("operation"),
labelled by the trial's slip. It is trained on the training objects' distinct patterns
(each with its majority label) to SSE 0.006 and tested on the test objects' trials;
Figure 4's sweep runs the learning rates 0.1, 1.01 and 3.0 over several hidden widths.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import torch

from neuromanip.nets.slip_mlp import (
    PAPER_LEARNING_RATES,
    SlipMLP,
    SlipNetConfig,
    train_backprop,
)
from neuromanip.runs import load_checkpoint, save_checkpoint
from neuromanip.sim.grasp.hand import GraspHandConfig, trial_slipped
from neuromanip.sim.grasp.tactile import SLIP_LAG_SAMPLES, TactileConfig, force_counts
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.data import (
    N_TRAIN,
    OBJECTS,
    GraspData,
    TraceBank,
    stream_rng,
    trial_inputs,
)

SLIP_KIND = "grasp-slip"
RAW_HIDDEN = (16, 8)
"""Hidden widths of the beyond-paper detector on the raw readings."""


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


def trial_examples(
    trials: TraceBank,
    objects: np.ndarray,
    hand: GraspHandConfig,
    tactile: TactileConfig,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's examples, one per grasp trial ("operation"): the three fingers'
    2-level readings at release and 2 samples later, labelled by the trial's slip."""
    release = trials.release
    xs, ys = [], []
    for i in np.flatnonzero(np.isin(trials.object_index, objects)):
        trace = trials.trace(int(i))
        rows = trace.touch_n[[release, release + SLIP_LAG_SAMPLES]]
        xs.append(trial_inputs(force_counts(rows, tactile, rng))[None])
        ys.append(float(trial_slipped(trace, hand)))
    return np.concatenate(xs), np.array(ys)


def learning_rate_sweep(
    px: torch.Tensor, pt: torch.Tensor, config: GraspStudyConfig, slip: SlipNetConfig
) -> tuple[dict[str, Any], dict[tuple[int, float], list[list[float]]]]:
    """Figure 4: every hidden width × the paper's learning rates × ``slip_seeds``; the
    cells' convergence and the SSE histories."""
    sweep: dict[str, Any] = {}
    histories: dict[tuple[int, float], list[list[float]]] = {}
    for hidden in config.slip_hidden_sweep:
        for eta in PAPER_LEARNING_RATES:
            cell = []
            for seed in range(config.slip_seeds):
                gen = torch.Generator().manual_seed(1000 * seed + hidden)
                net = SlipMLP(6, (hidden, hidden), generator=gen, init_range=slip.init_range)
                run_cfg = dataclasses.replace(
                    slip,
                    hidden=(hidden, hidden),
                    learning_rate=eta,
                    max_epochs=config.slip_max_epochs,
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
    return sweep, histories


def mean_where(values: np.ndarray, mask: np.ndarray) -> float | None:
    """The mean of ``values[mask]``, or None when the mask is empty."""
    return float(values[mask].mean()) if mask.any() else None


@dataclasses.dataclass
class SlipStage:
    """The trained slip network S(x), its results and Figure 4's SSE histories."""

    network: SlipMLP
    results: dict[str, Any]
    histories: dict[tuple[int, float], list[list[float]]]


def train_slip_network(
    data: GraspData,
    config: GraspStudyConfig,
    hand: GraspHandConfig,
    tactile: TactileConfig,
    slip: SlipNetConfig,
) -> SlipStage:
    """Sweep, train and test the paper's slip network on the grasp trials."""
    train_objects = np.arange(N_TRAIN)
    test_objects = np.arange(N_TRAIN, len(OBJECTS))
    tx, ty = trial_examples(
        data.trials, train_objects, hand, tactile, stream_rng(config.seed, 3, 0)
    )
    vx, vy = trial_examples(data.trials, test_objects, hand, tactile, stream_rng(config.seed, 3, 1))
    patterns, labels, _ = majority_patterns(tx, ty)
    px, pt = torch.as_tensor(patterns), torch.as_tensor(labels)
    sweep, histories = learning_rate_sweep(px, pt, config, slip)
    gen = torch.Generator().manual_seed(config.seed + 21)
    net = SlipMLP(6, slip.hidden, generator=gen, init_range=slip.init_range)
    paper_run = train_backprop(net, px, pt, slip)
    with torch.no_grad():
        out_test = net(torch.as_tensor(vx)).numpy()
        out_train = net(torch.as_tensor(tx)).numpy()
    slipped, train_slipped = vy > 0.5, ty > 0.5
    results: dict[str, Any] = {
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
        "slip_train_mean_output_with_slip": mean_where(out_train, train_slipped),
        "slip_train_mean_output_without_slip": mean_where(out_train, ~train_slipped),
        "slip_test_trials": len(vy),
        "slip_test_slip_fraction": float(vy.mean()),
        "slip_converged_epoch": paper_run.converged_epoch,
        "slip_final_sse": float(paper_run.sse[-1]),
        # The seed's layout before the shear rows (one reading per finger); the rows'
        # network (``shear_slip.py``) reports the unsuffixed keys.
        "slip_mean_output_with_slip_single_row": mean_where(out_test, slipped),
        "slip_mean_output_without_slip_single_row": mean_where(out_test, ~slipped),
        "slip_accuracy": float(np.mean((out_test > 0.5) == slipped)),
        "slip_train_accuracy": float(np.mean((out_train > 0.5) == (ty > 0.5))),
        "slip_sweep": sweep,
    }
    return SlipStage(net, results, histories)


def save_slip_networks(path: Path, networks: dict[str, SlipMLP], hidden: tuple[int, ...]) -> None:
    """Write the slip networks (``sdn``, ``window``, ``raw``, ``shear``) to one checkpoint."""
    tensors = {
        f"{prefix}.{k}": v.detach()
        for prefix, net in networks.items()
        for k, v in net.state_dict().items()
    }
    meta = {"hidden": list(hidden), "raw_hidden": list(RAW_HIDDEN)}
    save_checkpoint(path, tensors, meta, kind=SLIP_KIND)


def load_slip_network(path: Path, init_range: float) -> SlipMLP:
    """The paper's slip network S(x) saved by ``save_slip_networks``."""
    tensors, meta = load_checkpoint(path, kind=SLIP_KIND)
    net = SlipMLP(6, tuple(meta["hidden"]), generator=torch.Generator(), init_range=init_range)
    net.load_state_dict({k[4:]: v for k, v in tensors.items() if k.startswith("sdn.")})
    return net
