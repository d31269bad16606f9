"""Reinforcement learning: DQN with factored heads, validation test, saving and loading
policies of every learner (``load_policy``); ``DQNConfig`` lives in ``rl.config`` (light)."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": ["DQNConfig"],
        "dqn": ["EnsembleDQN"],
        "grasp_policy": ["GraspPolicy", "load_grasp_policy", "save_grasp_policy"],
        "kinds": ["POLICY_KINDS"],
        "policy": [
            "checkpoint_kind",
            "load_network",
            "load_policy",
            "load_reach_policy",
            "save_policy",
        ],
        "sma_policy": ["SMAControllerPolicy", "load_sma_policy"],
        "replay": ["EnsembleReplay"],
        "validation": ["passes", "required_successes"],
    },
)
