"""Reaching study I's configuration (Feldotto et al. 2022, sections 3-5) and its three
scales. Imports nothing heavy (the CLI reads it before parsing)."""

from __future__ import annotations

import dataclasses
from typing import Any

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError
from neuromanip.rl.config import ALLOWED_WIDTHS, DQNConfig
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.reach.claims import PAPER_NETWORKS

Overrides = tuple[tuple[str, Any], ...]


def _pairs(value: Any) -> Overrides:
    """``(name, value)`` pairs from a mapping or a sequence of pairs."""
    items = value.items() if isinstance(value, dict) else value
    return tuple((str(k), v) for k, v in items)


@dataclasses.dataclass(frozen=True)
class ReachStudyConfig(Knobs):
    """Which arms are trained, with how many networks of which width, until validation.

    Scales: ``smoke()`` (seconds, every code path, not a result), ``quick()`` (one
    network per arm) and ``paper()`` (the paper's 20 networks per arm).
    """

    joints: tuple[int, ...] = knob(
        (2, 3, 4), "arms (joint counts) trained, one run folder each", range=(2, 7)
    )
    width: int = knob(
        48, "neurons in each of the six hidden layers (paper: 48-512)", choices=ALLOWED_WIDTHS
    )
    networks: int = knob(1, f"networks M per arm (paper: {PAPER_NETWORKS})", range=(1, 256))
    seed: int = knob(0, "base seed; network m uses seed + m for everything it draws")
    transfer_episodes: int = knob(
        100, "episodes per network on the MuJoCo arm after training (0: skip)", range=(0, 100_000)
    )
    arm_overrides: tuple[tuple[str, Any], ...] = knob(
        (), "extra ArmConfig fields as (name, value) pairs"
    )
    dqn_overrides: tuple[tuple[str, Any], ...] = knob(
        (), "extra DQNConfig fields as (name, value) pairs"
    )

    def __post_init__(self) -> None:
        if not isinstance(self.joints, tuple | list) or not self.joints:
            raise UserError(f"ReachStudyConfig: joints={self.joints!r}; give joint counts 2 to 7")
        object.__setattr__(self, "joints", tuple(int(j) for j in self.joints))
        object.__setattr__(self, "arm_overrides", _pairs(self.arm_overrides))
        object.__setattr__(self, "dqn_overrides", _pairs(self.dqn_overrides))
        super().__post_init__()

    def check(self) -> None:
        """Each arm once; the arm and DQN configurations (with the overrides) are valid."""
        if len(set(self.joints)) != len(self.joints):
            raise UserError(f"ReachStudyConfig: joints={self.joints!r}; each arm once")
        for n in self.joints:
            self.arm_config(n)
        self.dqn_config()

    # -- the component configurations ----------------------------------------------
    def arm_config(self, n_joints: int) -> ArmConfig:
        """The arm with ``n_joints`` joints and the overrides."""
        return ArmConfig(n_joints=n_joints, **dict(self.arm_overrides))

    def dqn_config(self) -> DQNConfig:
        """The training configuration of every arm's networks."""
        return DQNConfig(
            width=self.width, networks=self.networks, seed=self.seed, **dict(self.dqn_overrides)
        )

    def arm_folder(self, n_joints: int) -> str:
        """Name of one arm's run folder (``n{joints}_w{width}_s{seed}``)."""
        return f"n{n_joints}_w{self.width}_s{self.seed}"

    # -- the scales of ``reproduce`` -------------------------------------------------
    @classmethod
    def smoke(cls) -> ReachStudyConfig:
        """Seconds-long run through every code path (tests, smoke checks); not a result."""
        return cls(
            joints=(2, 3),
            width=16,
            networks=1,
            transfer_episodes=2,
            arm_overrides=(("max_steps", 20),),
            dqn_overrides=(("envs_per_network", 4), ("batch_size", 16), ("budget_episodes", 16)),
        )

    @classmethod
    def quick(cls) -> ReachStudyConfig:
        """One width-48 network per arm of 2, 3 and 4 joints (minutes)."""
        return cls(joints=(2, 3, 4), width=48, networks=1, transfer_episodes=100)

    @classmethod
    def paper(cls) -> ReachStudyConfig:
        """The paper's 20 networks per arm, 300 transfer episodes each."""
        return cls(joints=(2, 3, 4), width=48, networks=PAPER_NETWORKS, transfer_episodes=300)
