"""Controllers for the SMA hand: the two-duty PWM controller with generalised networks
(seed 002, section 5), PID and MLP baselines, and SVD complexity reduction (section 6)."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submodules=["pwm"],
    submod_attrs={
        "baselines": ["mlp_controller"],
        "pid": ["PIDConfig", "PIDController"],
        "pwm.config": ["NOISY_SENSOR", "PWMConfig"],
        "pwm.controller": ["PWMController"],
        "pwm.loop": [
            "ControlTrace",
            "MeasureFn",
            "Segment",
            "SegmentResult",
            "run_control",
            "staircase",
        ],
        "pwm.observer": ["observer_constants"],
        "svd_reduction": [
            "LayerReduction",
            "NetworkReduction",
            "ReducedLayer",
            "ReducedNetwork",
            "layer_complexity",
            "network_complexity",
            "reduce_layer",
            "reduce_network",
        ],
    },
)
