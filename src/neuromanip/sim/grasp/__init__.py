"""The grasp hand of Matsuoka 1995 in MuJoCo: its configuration, model, objects, sensors
(with the shear rows across the slip direction) and the signal processing of its
readings (exports load on first use)."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": [
            "CURL_SAMPLES",
            "HOLD_SAMPLES",
            "N_ACTIONS",
            "SQUEEZE_M",
            "STRAIGHTEN_SAMPLES",
            "GraspHandConfig",
        ],
        "hand": ["GraspAction", "GraspHand", "check_action"],
        "mjcf": ["ASSET_PATH", "hand_mjcf", "load_model"],
        "objects": [
            "NEW_OBJECT",
            "TEST_OBJECTS",
            "TRAINING_OBJECTS",
            "ObjectSpec",
            "direct_solref",
        ],
        "shear": ["finger_forces_n", "flamant_fraction", "row_edges_m", "row_loads_n"],
        "signals": [
            "CurlFeatures",
            "RawTrace",
            "Sensed",
            "curl_features",
            "sense",
            "slip_displacement_m",
            "trial_slipped",
            "window_slip_labels",
        ],
        "tactile": [
            "COUNTS_MAX",
            "FINGER_NAMES",
            "N_SENSORS",
            "SAMPLE_PERIOD_S",
            "SENSOR_NAMES",
            "TactileConfig",
            "finger_readings",
            "force_counts",
            "potentiometer_counts",
            "six_levels",
            "two_levels",
        ],
    },
)
