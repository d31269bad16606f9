"""The seven studies, each a package of one shape (see ARCHITECTURE.md, "A study").

``neuromanip.studies.<name>.run(config, out, *, resume=False, progress=None) -> dict``
runs a study into a run folder; ``<Name>Config.smoke() / .quick() / .paper()`` are its
scales (the same ones ``neuromanip reproduce --scale`` runs). Studies: ``reach``,
``prune``, ``project`` (seed 001), ``grasp`` (seed 000), ``sma``, ``camera``, ``tele``
(seed 002).

    from neuromanip.studies import SMAStudyConfig, sma
    results = sma.run(SMAStudyConfig.smoke(), "runs/sma")
"""

import lazy_loader as lazy

STUDIES = ("reach", "prune", "project", "grasp", "sma", "camera", "tele")

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submodules=list(STUDIES),
    submod_attrs={
        "reach.config": ["ReachStudyConfig"],
        "prune.config": ["PruneConfig"],
        "project.config": ["ProjectConfig"],
        "grasp.config": ["GraspStudyConfig"],
        "sma.config": ["SMAStudyConfig"],
        "camera.config": ["CameraStudyConfig"],
        "tele.config": ["TeleStudyConfig"],
    },
)
