"""The reaching study III part of ``neuromanip reproduce``: projections between the
networks of the 2-, 3- and 4-joint arms (Eq. 5-9), on the reach part's networks.

Its folder: ``DIR/project/run/`` is the study's run folder; each arm's pruning study in
``run/prune/n{n}/train`` adopts the reach part's networks (``DIR/reach/n{n}_w{w}_s0``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from neuromanip.claims import PartReport, StudyPart
from neuromanip.config import at_scale, to_jsonable
from neuromanip.studies.project.claims import CAPTIONS, CLAIMS, TITLE, finding_rows
from neuromanip.studies.project.config import ProjectConfig
from neuromanip.studies.reach.claims import SEED_FILE
from neuromanip.studies.reach.config import ReachStudyConfig

NEEDS = ("reach",)
# Single-core seconds on this project's 2-core reference machine.
# paper: measured 73 min for train + prune + map at M = 5 and 73 min for the reuse run
# (one core each, side by side).
ESTIMATES_S = {"quick": 120.0, "paper": 2 * 4400.0, "smoke": 15.0}


def config_for(scale: str) -> ProjectConfig:
    """The study configuration of ``scale`` (``ProjectConfig.smoke/quick/paper``)."""
    return at_scale(ProjectConfig, scale)


def project_piece(out_dir: str, reach_dir: str, scale: str) -> dict[str, Any]:
    """Run (or resume) the projection study on the reach part's networks."""
    from neuromanip.studies.project.study import run

    config = config_for(scale)
    reach = at_scale(ReachStudyConfig, scale)
    trained = {n: Path(reach_dir) / reach.arm_folder(n) for n in config.joints}
    return run(config, out_dir, resume=True, trained=trained)


def run_part(out: Path, scale: str, executor: Any) -> PartReport:
    """The projection study as one piece, in ``out / "run"``."""
    start = time.perf_counter()
    piece = {"out_dir": str(out / "run"), "reach_dir": str(out.parent / "reach"), "scale": scale}
    (r,) = executor.map(project_piece, [piece])
    config = config_for(scale)
    return PART.report(
        r,
        out / "run" / "figures",
        wall_s=time.perf_counter() - start,
        sample_sizes=f"{config.networks} network(s) per arm ({', '.join(map(str, config.joints))}"
        f" joints), {config.prune_steps} pruning step(s), {config.validation_episodes} "
        "validation episodes per target",
        config={"scale": scale, "study": to_jsonable(config)},
    )


def resolved_config(scale: str) -> dict[str, Any]:
    """Every knob the part runs with at ``scale`` (its study config)."""
    return to_jsonable(config_for(scale))


PART = StudyPart(
    name="project",
    title=TITLE,
    seed=SEED_FILE,
    claims=CLAIMS,
    captions=CAPTIONS,
    estimates_s=ESTIMATES_S,
    needs=NEEDS,
    runner=run_part,
    configure=resolved_config,
    extra_rows=finding_rows,
)
