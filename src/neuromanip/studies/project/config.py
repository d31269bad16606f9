"""Reaching study III's configuration (seed 001, section 6) and its scales. Imports
nothing heavy (the CLI reads it before parsing).

The scales are those of ``reproduce``: ``smoke()`` (seconds, on the reach study's smoke
networks), ``quick()`` (one network per arm, adopted from the reach part's quick run, one
pruning step, no reuse experiment) and ``paper()`` (M = 5 per arm as in the paper, with
the reuse experiment). ``full()`` is the README's M = 3 reuse run (not a reproduce scale).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from neuromanip.config import SCALES, Knobs, knob
from neuromanip.errors import UserError
from neuromanip.rl.config import ALLOWED_WIDTHS, DQNConfig
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.project.claims import (
    PAPER_EPISODES,
    PAPER_LAMBDA,
    PAPER_NETWORKS,
    PAPER_PRUNE_STEPS,
    PAPER_TAU,
)
from neuromanip.studies.prune.config import RETRAIN_BUDGET_EPISODES, PruneConfig
from neuromanip.studies.reach.config import ReachStudyConfig

#: The conditions of the reuse experiment: which hidden layers start from the donor's.
REUSE_CONDITIONS = ("scratch", "best", "worst", "all")
_EPISODES = (1, 100_000)
_LAMBDA = (0.0, 1e9)  # finite and >= 0
_JOINTS = (2, 7)


def _pairs(value: Any, cast: type = str) -> tuple[tuple[Any, Any], ...]:
    items = value.items() if isinstance(value, dict) else value
    return tuple((cast(k), v) for k, v in items)


@dataclasses.dataclass(frozen=True)
class ProjectConfig(Knobs):
    """Projection study parameters (seed 001, section 6)."""

    joints: tuple[int, ...] = knob(
        (2, 3, 4), "arms (joint counts) whose networks are mapped", range=_JOINTS
    )
    networks: int = knob(
        PAPER_NETWORKS,
        f"networks M trained and pruned per arm (paper: {PAPER_NETWORKS})",
        range=(1, 64),
    )
    width: int = knob(
        48, "hidden width before pruning (paper's section 6 baseline: 256)", choices=ALLOWED_WIDTHS
    )
    seed: int = knob(0, "base seed of training, pruning, sampling and random baselines")
    budget_episodes: int = knob(
        DQNConfig.budget_episodes,
        "training episodes per network before giving up",
        range=(1, 100_000_000),
    )
    prune_steps: int = knob(
        PAPER_PRUNE_STEPS,
        f"reduction steps with retraining (paper: {PAPER_PRUNE_STEPS})",
        range=(1, 20),
    )
    tau: float = knob(
        PAPER_TAU, f"pruning cluster threshold (paper: {PAPER_TAU})", range=(0.0, 1.0)
    )
    prune_sample_episodes: int = knob(
        PAPER_EPISODES, f"sample episodes per reduction (paper: {PAPER_EPISODES})", range=_EPISODES
    )
    prune_analysis_episodes: int = knob(
        50, "episodes of the pruning study's Figure 2 analysis (not used here)", range=_EPISODES
    )
    retrain_budget_episodes: int = knob(
        RETRAIN_BUDGET_EPISODES,
        "episodes per retraining after a reduction (default: a fresh training's budget)",
        range=(1, 100_000_000),
    )
    fit_episodes: int = knob(
        300, "greedy target episodes whose inputs fit P (deduplicated)", range=_EPISODES
    )
    validation_episodes: int = knob(
        PAPER_EPISODES,
        f"greedy target episodes of X^V (paper: m = {PAPER_EPISODES})",
        range=_EPISODES,
    )
    lam: float = knob(
        PAPER_LAMBDA,
        f"Eq. 5 regularisation lambda, finite (paper: {PAPER_LAMBDA:g})",
        range=_LAMBDA,
    )
    benchmark_lambdas: tuple[float, ...] = knob(
        (5.0, 500.0), "extra lambdas of the Figure 6A benchmark on the a-a mappings", range=_LAMBDA
    )
    transform: Literal["naive", "balanced"] = knob(
        "balanced", "input transform of the main table: balanced or naive"
    )
    layerwise_errors: bool = knob(True, "fit the 36 layer-to-layer projections (Fig. 6C)")
    reuse: bool = knob(True, "run the layer-reuse experiment (beyond the paper)")
    reuse_target_joints: int = knob(3, "arm trained with reused layers", range=_JOINTS)
    reuse_source_joints: int = knob(4, "arm whose pruned network donates the layers", range=_JOINTS)
    reuse_seeds: int = knob(6, "training seeds per reuse condition", range=(1, 64))
    reuse_budget_episodes: int = knob(
        100_000, "training episodes before a reuse run is censored", range=(1, 100_000_000)
    )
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
    max_steps: int = knob(60, "control steps per episode (paper: 60)", range=(1, 100_000))
    dqn_overrides: tuple[tuple[str, Any], ...] = knob(
        (), "extra DQNConfig fields as (name, value) pairs, e.g. for seconds-long smoke runs"
    )

    def __post_init__(self) -> None:
        # One canonical form (ints, floats, tuples), so that resume compares like with like.
        if not isinstance(self.joints, tuple | list) or not self.joints:
            raise UserError(f"--joints: {self.joints!r} is not allowed; give joint counts 2 to 7")
        object.__setattr__(self, "joints", tuple(int(j) for j in self.joints))
        object.__setattr__(self, "dqn_overrides", _pairs(self.dqn_overrides))
        for name in ("arm_networks", "arm_budget_episodes"):
            pairs = tuple((int(k), int(v)) for k, v in _pairs(getattr(self, name), int))
            object.__setattr__(self, name, pairs)
        object.__setattr__(self, "lam", float(self.lam))
        object.__setattr__(self, "tau", float(self.tau))
        object.__setattr__(
            self, "benchmark_lambdas", tuple(float(v) for v in self.benchmark_lambdas)
        )
        super().__post_init__()

    def check(self) -> None:
        """Distinct arms; per-arm pairs and the reuse arms among them; valid prune, arm
        and DQN configurations."""
        joints = self.joints
        if len(set(joints)) != len(joints):
            raise UserError(
                f"--joints: {joints!r} is not allowed; give distinct joint counts, e.g. 2,3,4"
            )
        for name in ("arm_networks", "arm_budget_episodes"):
            pairs = getattr(self, name)
            if any(k not in joints for k, _ in pairs):
                raise UserError(f"{name}: {pairs!r}; every joint count must be in --joints")
        if self.reuse and not {self.reuse_target_joints, self.reuse_source_joints} <= set(joints):
            raise UserError(
                f"reuse_target_joints / reuse_source_joints: {self.reuse_target_joints} / "
                f"{self.reuse_source_joints} must both be among --joints {list(joints)} "
                "(or pass --no-reuse)"
            )
        self.prune_config()
        for n in joints:
            self.dqn_config(n)
            self.arm_config(n)

    # -- the component configurations ----------------------------------------------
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

    # -- the scales ------------------------------------------------------------------
    @classmethod
    def smoke(cls) -> ProjectConfig:
        """Seconds-long run on the reach study's smoke networks (adopted); not a result."""
        reach = ReachStudyConfig.smoke()
        dqn = dict(reach.dqn_overrides)
        return dataclasses.replace(
            cls.quick(),
            joints=reach.joints,
            width=reach.width,
            max_steps=dict(reach.arm_overrides)["max_steps"],
            budget_episodes=dqn.pop("budget_episodes"),
            dqn_overrides=tuple(dqn.items()),
            include_unvalidated=True,  # the smoke networks never pass validation
            prune_sample_episodes=4,
            prune_analysis_episodes=4,
            retrain_budget_episodes=8,
            fit_episodes=4,
            validation_episodes=4,
        )

    @classmethod
    def quick(cls) -> ProjectConfig:
        """The reach part's quick networks (adopted: same arm and DQN config), one
        reduction step with a short retraining, 100-episode input sets; no reuse."""
        return cls(
            networks=1,
            prune_steps=1,
            retrain_budget_episodes=1000,
            prune_sample_episodes=100,
            prune_analysis_episodes=20,
            fit_episodes=100,
            validation_episodes=100,
            benchmark_lambdas=(),
            reuse=False,
        )

    @classmethod
    def paper(cls) -> ProjectConfig:
        """M = 5 networks per arm as in the paper, 70,000 training episodes each (and
        per retraining: a retraining's budget is a training's), reuse."""
        return cls(networks=PAPER_NETWORKS, budget_episodes=70_000, retrain_budget_episodes=70_000)

    @classmethod
    def full(cls) -> ProjectConfig:
        """The README's reuse run: M = 3 on the 3- and 4-joint arms and, on the 2-joint
        arm (43k episodes per network), the one network of the reach part (seed 0)."""
        return cls(
            networks=3,
            budget_episodes=70_000,
            arm_networks=((2, 1),),
            arm_budget_episodes=((2, DQNConfig.budget_episodes),),
        )


#: The presets ``config_for_scale`` knows: the three scales and the README's ``full``.
PRESETS: tuple[str, ...] = (*SCALES, "full")


def config_for_scale(scale: str, **overrides: Any) -> ProjectConfig:
    """The ``ProjectConfig`` of a named scale (or ``full``), with field overrides."""
    if scale not in PRESETS:
        raise UserError(f"--scale: {scale!r} is not known; valid scales are {', '.join(PRESETS)}")
    base = getattr(ProjectConfig, scale)()
    return dataclasses.replace(base, **overrides) if overrides else base
