"""Reaching study II's pruning parameters (seed 001, §5) and their three scales. Imports
nothing heavy (the CLI reads it before parsing).

``PruneConfig`` holds how the networks are pruned; the networks themselves (arm and
DQN configuration) are the reaching study's: ``reproduce`` prunes the 3-joint networks of
its reach part at the same scale (``networks_at_scale``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

from neuromanip.config import Knobs, at_scale, knob
from neuromanip.errors import UserError
from neuromanip.rl.config import DQNConfig
from neuromanip.studies.prune.claims import (
    PAPER_ANALYSIS_EPISODES,
    PAPER_SAMPLE_EPISODES,
    PAPER_STEPS,
    PAPER_TAU,
)
from neuromanip.studies.reach.config import ReachStudyConfig

#: τ values of the Figure 4A sweep (the seed's range 0 … 0.4 in steps of 0.05).
SWEEP_TAUS: tuple[float, ...] = tuple(round(0.05 * k, 2) for k in range(9))
#: A retraining's budget: a fresh training's (``DQNConfig.budget_episodes``). The seed
#: counts a retraining like a training, in "episodes executed until the validation set is
#: passed"; measured (``benchmarks/prune_retraining.py``, design refit_training_budget):
#: with it every one of three reduced 48-wide networks passes again (27,520, 9,152 and
#: 3,520 episodes), with 10,000 one of them does not.
RETRAIN_BUDGET_EPISODES = DQNConfig.budget_episodes
#: The arm ``reproduce`` prunes (its reach part's 3-joint networks).
N_JOINTS = 3
#: Networks of the ``reach prune`` command (and ``run``) when no scale is named.
DEFAULT_NETWORKS = 2
_EPISODES = (1, 100_000)
_INTEGERS = ("steps", "sample_episodes", "analysis_episodes", "retrain_budget_episodes")


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclasses.dataclass(frozen=True)
class PruneConfig(Knobs):
    """Pruning study parameters (seed 001, §5).

    Scales: ``smoke()`` (seconds, every code path; the smoke networks never pass, so they
    are pruned anyway), ``quick()`` (three steps, a three-τ sweep) and ``paper()`` (the
    paper's sample sizes and the whole τ sweep).
    """

    tau: float = knob(
        PAPER_TAU,
        "cluster threshold: fraction of each layer's maximum cluster distance",
        range=(0.0, 1.0),
    )
    steps: int = knob(
        PAPER_STEPS,
        f"reduction steps, each followed by retraining to validation (paper: {PAPER_STEPS})",
        range=(1, 20),
    )
    sample_episodes: int = knob(
        PAPER_SAMPLE_EPISODES,
        f"greedy sample episodes per reduction (paper: m = {PAPER_SAMPLE_EPISODES})",
        range=_EPISODES,
    )
    analysis_episodes: int = knob(
        PAPER_ANALYSIS_EPISODES,
        f"sample episodes of the Figure 2/3 analysis (paper: {PAPER_ANALYSIS_EPISODES})",
        range=_EPISODES,
    )
    retrain_budget_episodes: int = knob(
        RETRAIN_BUDGET_EPISODES,
        "training episodes per retraining before it counts as not revalidated (default: a "
        "fresh training's budget; the seed retrains until the validation set is passed)",
        range=(1, 100_000_000),
    )
    refit: bool = knob(
        True,
        "refit the reduced network's later layers by least squares on the sample episodes "
        "after Eq. 4, before retraining (False: Eq. 4 weights alone, as the seed)",
    )
    retrain_learning_rate: float = knob(
        1e-3, "Adam step size of a retraining (training's default: 1e-3)", range=(1e-7, 1.0)
    )
    retrain_temperature: float = knob(
        0.02,
        "softmax temperature a retraining explores at, constant (training's end value: 0.02)",
        range=(1e-6, 10.0),
    )
    retrain_warmup_rounds: int = knob(
        1,
        "rounds of the reduced network's own episodes in the replay before the first update",
        range=(1, 1000),
    )
    sweep_tau: bool = knob(False, "also run one reduction step per tau in sweep_taus (Fig. 4A)")
    sweep_taus: tuple[float, ...] = knob(
        SWEEP_TAUS, "tau values of the sweep (paper: 0-0.4)", range=(0.0, 1.0)
    )
    max_layer_removals: int = knob(
        2,
        "hidden layers the layer-removal step tries to fold away, one at a time (0: skip)",
        range=(0, 31),
    )
    include_unvalidated: bool = knob(
        False, "also prune networks that never passed validation (paper: validated only)"
    )
    criterion: Literal["eq3", "linkage"] = knob(
        "eq3", "cluster distance compared with d_tau: 'eq3' (the seed's Eq. 3) or 'linkage'"
    )
    max_distance: Literal["layer", "network", "layer_pairwise", "network_pairwise"] = knob(
        "layer",
        "the 'maximum cluster distance' of d_tau = tau * max: of each layer's own tree, of "
        "the whole network's trees, or the largest pairwise Eq. 2 distance of the layer or "
        "of the network",
    )

    def __post_init__(self) -> None:
        # Types first (a text from --set does not compare with a range), then one
        # canonical form (floats, a tuple), so that resume compares like with like.
        if not _is_number(self.tau):
            raise UserError(f"PruneConfig: tau={self.tau!r} is not a number in [0, 1]")
        if not isinstance(self.sweep_taus, tuple | list) or not all(
            _is_number(t) for t in self.sweep_taus
        ):
            raise UserError(f"sweep_taus: {self.sweep_taus!r}; give a list of numbers in [0, 1]")
        object.__setattr__(self, "tau", float(self.tau))
        object.__setattr__(self, "sweep_taus", tuple(float(t) for t in self.sweep_taus))
        for name in (*_INTEGERS, "max_layer_removals"):
            if not _is_int(getattr(self, name)):
                raise UserError(f"PruneConfig: {name}={getattr(self, name)!r} is not an integer")
        super().__post_init__()

    def check(self) -> None:
        """The sweep has at least one τ."""
        if not self.sweep_taus:
            raise UserError("sweep_taus: (); give at least one tau in [0, 1]")

    # -- the scales of ``reproduce`` -------------------------------------------------
    @classmethod
    def smoke(cls) -> PruneConfig:
        """Seconds-long run through every code path; the smoke networks never pass
        validation, so they are pruned anyway."""
        return cls(
            steps=1,
            sample_episodes=4,
            analysis_episodes=4,
            retrain_budget_episodes=8,
            sweep_tau=True,
            sweep_taus=(0.0, 0.2),
            max_layer_removals=1,
            include_unvalidated=True,
        )

    @classmethod
    def quick(cls) -> PruneConfig:
        """Three steps, a sweep over τ ∈ {0, 0.2, 0.4}, one layer removal (minutes)."""
        return cls(
            steps=3,
            sample_episodes=300,
            analysis_episodes=100,
            retrain_budget_episodes=4000,
            sweep_tau=True,
            sweep_taus=(0.0, 0.2, 0.4),
            max_layer_removals=1,
        )

    @classmethod
    def paper(cls) -> PruneConfig:
        """The paper's settings with the whole τ sweep of Figure 4A."""
        return cls(sweep_tau=True)


def networks_at_scale(scale: str) -> ReachStudyConfig:
    """The networks ``reproduce`` prunes at ``scale``: the reach study's 3-joint arm."""
    return dataclasses.replace(at_scale(ReachStudyConfig, scale), joints=(N_JOINTS,))
