"""Reaching study III (Feldotto et al. 2022, section 6): projections of neuron activation
between networks of arms with 2-4 joints (Eq. 5-9), and the layer-reuse experiment."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": ["ProjectConfig", "REUSE_CONDITIONS", "config_for_scale"],
        "study": ["run", "run_study"],
        "networks": ["ArmNetworks", "arm_networks"],
        "mapping": ["TargetInputs", "map_pair", "target_inputs"],
        "summary": ["summarise_cell"],
        "findings": ["findings"],
        "reuse": ["run_reuse"],
        "claims": ["CAPTIONS", "CLAIMS", "PAPER"],
        "part": ["PART"],
    },
)
