"""The camera feedback study (seed 002, section 7): joint angles from the red markers,
the conditions that break them, the pipeline's speed, Figure 11 through the camera."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": ["CONDITIONS", "PROTOCOLS", "SOURCES", "CameraStudyConfig", "ClosedLoopConfig"],
        "study": ["run"],
        "loop": ["run_closed_loop"],
        "conditions": ["condition_setup", "demo_pose", "random_poses"],
        "accuracy": ["evaluate", "summarise"],
        "claims": ["CAPTIONS", "CLAIMS"],
        "part": ["PART"],
    },
)
