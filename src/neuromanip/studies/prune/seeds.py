"""Seeds of the pruning study: every random choice derives from the base seed, the
network id and a purpose code via ``numpy.random.SeedSequence``, so a rerun reproduces it."""

from __future__ import annotations

import numpy as np

# Purpose codes of derived seeds (one stream each); the projection study uses 11-23.
SAMPLE, RETRAIN, SWEEP_RETRAIN, FOLD_SAMPLE, FOLD_RETRAIN, RANDOM, ANALYSIS = range(7)
#: Goal stream of the paired accuracy measurements (streams 1 and 2 are training's).
EVAL_STREAM = 3


def derived_seed(base: int, *keys: int) -> int:
    """A 32-bit seed for ``keys`` (network, purpose, index) under base seed ``base``."""
    entropy = [int(base) % 2**63, *(int(k) for k in keys)]
    return int(np.random.SeedSequence(entropy).generate_state(1, np.uint32)[0])
