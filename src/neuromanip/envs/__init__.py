"""Gymnasium environments over ``neuromanip.sim``; importing this package registers them.

| id | class | action space |
|---|---|---|
| ``neuromanip/ReachPlanar-v0`` | ``ReachPlanarEnv`` | ``MultiDiscrete([3] * n)`` joint moves |
| ``neuromanip/ReachPlanarMuJoCo-v0`` | ``ReachPlanarMuJoCoEnv`` | the same, on MuJoCo |
| ``neuromanip/Grasp-v0`` | ``GraspEnv`` | ``Discrete(8)`` grasp actions |

Every id renders with ``render_mode="rgb_array"``; ``gymnasium.make_vec`` of
``neuromanip/ReachPlanar-v0`` gives the native batched ``ReachPlanarVectorEnv``.
"""

import lazy_loader as lazy

from neuromanip.envs.registry import ENV_IDS as ENV_IDS
from neuromanip.envs.registry import register_envs as register_envs

register_envs()

__getattr__, __dir__, _lazy_all = lazy.attach(
    __name__,
    submod_attrs={
        "reach": ["ReachPlanarEnv", "FlattenReachActions", "arm_config_of"],
        "reach_mujoco": ["ReachPlanarMuJoCoEnv", "evaluate_on_mujoco"],
        "reach_vector": ["ReachPlanarVectorEnv"],
        "render": ["planar_arm_frame"],
        "grasp": ["GraspEnv"],
        "sma_hand": ["SMAHandEnv"],
        "sma_hand_batch": ["SMAHandVectorEnv"],
        "sma_hand_config": ["SMAHandEnvConfig"],
        "sma_hand_pwm": ["PWMPolicy"],
    },
)
__all__ = ["ENV_IDS", "register_envs", *_lazy_all]
