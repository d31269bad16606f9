"""Section 2.1.1's new object, as the paper counts it: "it only takes roughly 10
experiments to take data and 500 epochs to retrain, all of which takes less than one
minute to do."

The new object is curled one experiment at a time (section 2.1's curl: 3 s curl, 2 s
hold, 3 s straighten; placements and sensor noise from their own seeded streams). After
curl k the trained layer gets a neuron at the first curl's features and is retrained for
its 500 epochs on the training inputs and the k curls (``hardness.retrain_with_new_object``);
w_k is the new neuron's weights after it. The neuron has settled at curl k* when each of
the next ``new_object_settle_patience`` curls moves it by less than
``new_object_settle_fraction`` × the trained neurons' mean spacing:
|w_j − w_{j−1}| < tol for j = k* + 1 … k* + patience.

Reported: k* (``new_object_experiments``) and the time of the paper's procedure with k*
curls, ``new_object_total_s`` = k* × 8 s of curling (simulated time) + the wall time of
the 500 epochs on those k* curls. Curls beyond k* only confirm the settling
(``new_object_curls_to_confirm``). If the neuron has not settled within
``new_object_max_experiments`` curls, k* is that cap and ``new_object_settled`` is false.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from neuromanip.nets.competitive import CompetitiveConfig, CompetitiveLayer
from neuromanip.sim.grasp.hand import (
    CURL_SAMPLES,
    HOLD_SAMPLES,
    STRAIGHTEN_SAMPLES,
    GraspHand,
    sense,
)
from neuromanip.sim.grasp.objects import NEW_OBJECT
from neuromanip.sim.grasp.tactile import SAMPLE_PERIOD_S, TactileConfig
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.data import features_of, stream_rng
from neuromanip.studies.grasp.hardness import neuron_spacing, retrain_with_new_object

NEW_OBJECT_STREAM = 81
"""The seeded stream of the settling curls' placements (their sensor noise: sub-stream 1)."""
CURL_S = (CURL_SAMPLES + HOLD_SAMPLES + STRAIGHTEN_SAMPLES) * SAMPLE_PERIOD_S
"""One curling experiment: 21 + 14 + 21 samples at 7 Hz = 8 s."""


def settled_at(moves: list[float], tol: float, patience: int) -> int | None:
    """The first k* ≥ 1 with ``moves`` after it all below ``tol`` for ``patience`` curls
    (``moves[j - 2]`` = |w_j − w_{j−1}|, j ≥ 2), or None while there is none yet."""
    for k in range(1, len(moves) - patience + 2):
        if all(m < tol for m in moves[k - 1 : k - 1 + patience]):
            return k
    return None


def _generator(seed: int, k: int) -> torch.Generator:
    """The retraining order's generator after curl ``k``."""
    state = np.random.SeedSequence([seed, NEW_OBJECT_STREAM, k]).generate_state(1)[0]
    return torch.Generator().manual_seed(int(state))


def settle_new_object(
    layer: CompetitiveLayer,
    x_train: np.ndarray,
    hand: GraspHand,
    tactile: TactileConfig,
    config: GraspStudyConfig,
    cfg: CompetitiveConfig,
) -> dict[str, Any]:
    """Curl the new object and retrain after every curl until its neuron settles."""
    place = stream_rng(config.seed, NEW_OBJECT_STREAM)
    noise = stream_rng(config.seed, NEW_OBJECT_STREAM, 1)
    tol = config.new_object_settle_fraction * neuron_spacing(layer.weight.numpy())
    patience = config.new_object_settle_patience
    x_new: list[np.ndarray] = []
    weights: list[np.ndarray] = []
    retrain_s: list[float] = []
    moves: list[float] = []
    found: int | None = None
    for _ in range(config.new_object_max_experiments):
        # One more curling experiment (section 2.1), sensed, as (Δt, F_max) features.
        s = sense(hand.curl(NEW_OBJECT, offset_m=hand.draw_offset(place)), tactile, noise)
        x_new.append(features_of(s.pots, s.counts))
        # The paper's retraining with the curls so far: a neuron at the first, 500 epochs.
        retrained, timing = retrain_with_new_object(
            layer, x_train, np.array(x_new), cfg, _generator(config.seed, len(x_new))
        )
        weights.append(retrained.weight[-1].numpy().copy())
        retrain_s.append(timing["retrain_s"])
        if len(weights) > 1:
            moves.append(float(np.linalg.norm(weights[-1] - weights[-2])))
        found = settled_at(moves, tol, patience)
        if found is not None:
            break
    k = found if found is not None else len(x_new)
    return {
        "new_object_experiments": k,
        "new_object_settled": found is not None,
        "new_object_curls_to_confirm": len(x_new),
        "new_object_settle_tolerance": tol,
        "new_object_neuron_moves": [round(m, 5) for m in moves],
        "new_object_neuron_settled": [round(float(v), 5) for v in weights[k - 1]],
        "new_object_curl_s": CURL_S,
        "new_object_settled_retrain_s": retrain_s[k - 1],
        "new_object_total_s": k * CURL_S + retrain_s[k - 1],
    }
