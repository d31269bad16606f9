"""Per-sub-env generators of the native vector envs, as ``SyncVectorEnv`` keeps them.

Sub-env i has its own generator, made on first use or reseeded by ``reset(seed=...)``
with ``Env.reset``'s rule, so a native vector env draws exactly what N single envs with
the same seeds draw.
"""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding

__all__ = ["SubEnvSeeds"]


class SubEnvSeeds:
    """Mixin of a vector env with ``num_envs`` sub-envs, each seeded on its own."""

    num_envs: int

    def _init_seeds(self, num_envs: int) -> None:
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._seeds: list[int | None] = [None] * num_envs

    def _rng(self, i: int, seed: int | None = None) -> np.random.Generator:
        """Sub-env i's generator, reseeded when ``seed`` is given (``Env.reset``'s rule)."""
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], self._seeds[i] = seeding.np_random(seed)
        rng = self._rngs[i]
        assert rng is not None
        return rng

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """The sub-envs' generators (each made on first use, as ``Env.np_random``);
        read-only, as in ``SyncVectorEnv``."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int | None, ...]:
        """The sub-envs' seeds (drawn from the OS for a generator made without one)."""
        self.np_random  # noqa: B018  (makes any missing generator)
        return tuple(self._seeds)
