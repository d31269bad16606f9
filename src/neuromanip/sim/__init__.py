"""Physical worlds, with no learning inside: the planar reaching arm (fast and in MuJoCo),
the grasp hand (``sim.grasp``) and the SMA hand (``sim.sma``). Exports load on first use."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submodules=["grasp", "sma"],
    submod_attrs={
        "arm_config": ["ArmConfig"],
        "planar_inputs": ["INPUT_TRANSFORMS", "transform_angles", "transform_observations"],
        "planar_arm": [
            "PlanarArmBatch",
            "fingertip",
            "forward_kinematics",
            "observation",
            "reach_reward",
            "sample_goals",
        ],
        "mujoco_arm_config": ["MuJoCoArmConfig"],
        "mujoco_arm": ["MuJoCoArm", "arm_mjcf"],
    },
)
