"""The SMA hand study (seed 002): two-duty PWM control by a generalised network, Fig. 11
at several ambients, the ambient drift and step, baselines and SVD reduction."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "config": ["SMAStudyConfig"],
        "study": ["run"],
        "claims": ["CAPTIONS", "CLAIMS", "DESIRED_DEG", "PAPER", "PAPER_FIG11", "PAPER_TRIALS"],
        "bench": ["CHECKPOINT_KIND", "Bench"],
        "part": ["PART"],
    },
)
