"""The grasp-learning part of ``neuromanip reproduce`` (Matsuoka 1995): one piece, the
study at the reproduce scale, in ``DIR/grasp/run``."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, StudyPart
from neuromanip.studies.grasp.claims import CAPTIONS, CLAIMS, SEED_FILE, TITLE

# Single-core seconds on this project's 2-core reference machine.
# Paper: the run (about 1,620 s) and 4 seed replicates without the design sweeps.
ESTIMATES_S = {"quick": 95.0, "paper": 3400.0, "smoke": 24.0}
NEEDS: tuple[str, ...] = ()


def run_piece(out_dir: str, scale: str) -> dict[str, Any]:
    """Run (or resume) the grasp study at ``scale``; returns its results."""
    from neuromanip.config import at_scale
    from neuromanip.studies.grasp.config import GraspStudyConfig
    from neuromanip.studies.grasp.study import run

    config = at_scale(GraspStudyConfig, scale)
    return run(config, out_dir, resume=(Path(out_dir) / "config.json").exists())


def run_part(out: Path, scale: str, executor: Any) -> PartReport:
    """The grasp study as one piece; rows of the paper's numbers beside ours."""
    start = time.perf_counter()
    (r,) = executor.map(run_piece, [{"out_dir": str(out / "run"), "scale": scale}])
    return PART.report(
        r,
        out / "run" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"grasp study at its {scale} scale, {_seeds(scale)} seed(s) (see the "
        "run's config.json)",
        config={"scale": scale},
    )


def _seeds(scale: str) -> int:
    """The master seeds the headline rows average over at ``scale``."""
    from neuromanip.config import at_scale
    from neuromanip.studies.grasp.config import GraspStudyConfig

    return at_scale(GraspStudyConfig, scale).seeds


def resolved_config(scale: str) -> dict[str, Any]:
    """Every knob the part runs with at ``scale`` (``GraspStudyConfig``)."""
    from neuromanip.config import at_scale, to_jsonable
    from neuromanip.studies.grasp.config import GraspStudyConfig

    return dict(to_jsonable(at_scale(GraspStudyConfig, scale)))


PART = StudyPart(
    name="grasp",
    title=TITLE,
    seed=SEED_FILE,
    claims=CLAIMS,
    captions=CAPTIONS,
    estimates_s=ESTIMATES_S,
    needs=NEEDS,
    runner=run_part,
    configure=resolved_config,
)

"""The old name ``reproduce`` still reads (with ``ESTIMATES_S`` and ``NEEDS``)."""
