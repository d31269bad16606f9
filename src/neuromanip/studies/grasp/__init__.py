"""The grasp-learning study of seed 000 (Matsuoka 1995): hardness, slip and grasp choice."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": ["GraspStudyConfig"],
        "study": ["run", "Components", "config_json"],
        "claims": ["PAPER", "CLAIMS", "CAPTIONS", "ours_vs_paper_markdown"],
        "data": ["GraspData", "TraceBank"],
        "hardness": ["HardnessNetwork", "train_hardness"],
        "slip": ["train_slip_network", "majority_patterns", "best_pattern_accuracy"],
        "slip_windows": ["compare_window_detectors"],
        "ground_truth": ["GroundTruth"],
        "replay": ["Replay", "iterations_to"],
        "grasping": ["GraspingStage"],
        "part": ["PART"],
    },
)
