"""The SMA-actuated hand of seed 002: Flexinol wires (datasheet, kernels, bank), the hand's
configuration and simulator, its camera scene and its Denavit–Hartenberg model (exports
load on first use; the configuration modules import no numba or MuJoCo)."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "datasheet": [
            "FLEXINOL_ALLOYS",
            "FLEXINOL_SIZES",
            "FlexinolAlloy",
            "FlexinolSize",
            "WireConfig",
            "flexinol",
        ],
        "dh": ["DHHand", "DHParameters", "dh_matrix", "split_angles"],
        "geometry": [
            "HAND_COLOURS",
            "MARKER_NAMES",
            "HandGeometry",
            "SceneConfig",
            "flexion_planes",
            "forward_kinematics",
            "passive_pose_rad",
        ],
        "hand": ["SMAHand"],
        "hand_config": [
            "DEFAULT_ACTUATORS",
            "DIGITS",
            "JOINT_NAMES",
            "VALID_ACTUATORS",
            "HandConfig",
            "joint_index",
        ],
        "mjcf": ["HandScene", "hand_mjcf"],
        "wire": [
            "SMAWireBank",
            "check_duty",
            "check_temperature",
            "contraction_time_s",
            "relaxation_time_s",
        ],
        "wire_kernels": ["WireConstants", "wire_constants", "wire_step"],
    },
)
