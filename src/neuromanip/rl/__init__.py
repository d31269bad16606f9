"""Reinforcement learning: DQN with factored heads, validation test, saving and loading
policies; ``DQNConfig`` lives in ``rl.config`` (light)."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": ["DQNConfig"],
        "dqn": ["EnsembleDQN"],
        "policy": ["load_network", "load_policy", "save_policy"],
        "replay": ["EnsembleReplay"],
        "validation": ["passes", "required_successes"],
    },
)
