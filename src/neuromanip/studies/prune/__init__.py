"""Reaching study II (Feldotto et al. 2022, sections 4-5): activation distances, pruning
by merging neurons with retraining, the τ sweep and layer removal."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": ["PruneConfig", "SWEEP_TAUS", "networks_at_scale"],
        "study": ["PruneStudy", "run"],
        "seeds": ["derived_seed"],
        "measure": ["evaluate", "total_neurons"],
        "claims": ["CAPTIONS", "CLAIMS", "PAPER"],
        "part": ["PART"],
    },
)
