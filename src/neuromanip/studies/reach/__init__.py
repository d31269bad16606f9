"""Reaching study I (Feldotto et al. 2022, sections 3-5): DQN networks on planar arms of
2-4 joints trained to the paper's validation test, then tried on the MuJoCo arm."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": ["ReachStudyConfig"],
        "study": ["run", "train_arm"],
        "training": ["ReachTraining", "adopt_training"],
        "claims": ["CAPTIONS", "CLAIMS"],
        "part": ["PART"],
    },
)
