"""The Gymnasium ids of neuromanip's environments and their registration (idempotent).

Gymnasium is imported inside ``register_envs``: importing it runs the package's
post-import hook, which registers through this very module.
"""

ENV_IDS: tuple[str, ...] = (
    "neuromanip/ReachPlanar-v0",
    "neuromanip/ReachPlanarMuJoCo-v0",
    "neuromanip/Grasp-v0",
    "neuromanip/SMAHand-v0",
)


def register_envs() -> None:
    """Register every neuromanip environment id with Gymnasium (idempotent)."""
    import gymnasium as gym

    if "neuromanip/ReachPlanar-v0" not in gym.registry:
        gym.register(
            id="neuromanip/ReachPlanar-v0",
            entry_point="neuromanip.envs.reach:ReachPlanarEnv",
            # make_vec builds the native batched env (envs.reach_vector) by default
            vector_entry_point="neuromanip.envs.reach_vector:ReachPlanarVectorEnv",
            max_episode_steps=None,
        )
    if "neuromanip/ReachPlanarMuJoCo-v0" not in gym.registry:
        # Entry point by name: MuJoCo is imported only when this id is made.
        gym.register(
            id="neuromanip/ReachPlanarMuJoCo-v0",
            entry_point="neuromanip.envs.reach_mujoco:ReachPlanarMuJoCoEnv",
            max_episode_steps=None,
        )
    if "neuromanip/Grasp-v0" not in gym.registry:
        # Entry point by name: MuJoCo is imported only when this id is made.
        gym.register(
            id="neuromanip/Grasp-v0",
            entry_point="neuromanip.envs.grasp:GraspEnv",
            max_episode_steps=None,
        )
    if "neuromanip/SMAHand-v0" not in gym.registry:
        # make_vec builds the batched hands (envs.sma_hand_batch) by default
        gym.register(
            id="neuromanip/SMAHand-v0",
            entry_point="neuromanip.envs.sma_hand:SMAHandEnv",
            vector_entry_point="neuromanip.envs.sma_hand_batch:SMAHandVectorEnv",
            max_episode_steps=None,
        )
