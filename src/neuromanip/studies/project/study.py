"""Reaching study III (Feldotto et al. 2022, section 6), the entry point: projections of
neuron activation between networks trained on arms of 2-4 joints (Eq. 5-9, Figures 6-7),
and the layer-reuse experiment (beyond the paper).

Procedure (``neuromanip reach project``):

1. Per arm: train and prune the networks (:mod:`~neuromanip.studies.project.networks`).
2. Per target network: sample its inputs, and map every source network of every arm
   (and every random baseline) onto it (:mod:`~neuromanip.studies.project.mapping`).
3. Summarise each cell "a-b" and check the paper's findings (1)-(5)
   (:mod:`~neuromanip.studies.project.summary`, :mod:`~neuromanip.studies.project.findings`).
4. The reuse experiment (:mod:`~neuromanip.studies.project.reuse`).

Run folder ``DIR``::

    study.json                 the ProjectConfig (less the reuse settings, which may change)
    prune/n{n}/                each arm's PruneStudy run folder
    mappings/<key>.json        one mapping's numbers, written when done
    reuse/train/               the reuse experiment's ReachTraining run folder
    results.json, figures/     flat named numbers (``linear_3_3_normalized_error_mean`` …),
                               the per-cell summaries, the mean 6 × 6 matrices, findings

so a rerun (``resume``) recomputes nothing finished.

Choices the seed leaves open: width 48 before pruning (the seed's 3-3 baseline used 256;
48 is the width of its pruning study and ≈ 8× cheaper to train here); τ = 0.2, three
steps (paper).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from neuromanip.errors import UserError
from neuromanip.run_folder import Progress, RunFolder
from neuromanip.runs import to_jsonable
from neuromanip.studies.project import figures as project_figures
from neuromanip.studies.project.config import ProjectConfig
from neuromanip.studies.project.mapping import mapping_record, target_inputs
from neuromanip.studies.project.networks import ArmNetworks, arm_networks
from neuromanip.studies.project.reuse import run_reuse
from neuromanip.studies.project.summary import study_results, summarise_cell

STUDY_FILE = "study.json"


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, bool | int | float | str)


def claim(folder: Path, config: ProjectConfig, *, resume: bool, force: bool) -> RunFolder:
    """Claim ``folder`` (study.json); a folder holding only ``prune/`` runs is adopted."""
    if (
        not (folder / STUDY_FILE).exists()
        and folder.is_dir()
        and any(p.name not in {"prune", "mappings", "reuse"} for p in folder.iterdir())
    ):
        raise UserError(
            f"--out: {str(folder)!r} is not empty and holds no projection study; "
            "choose an empty or new folder"
        )
    # The reuse settings do not change the projections: a study may be resumed with the
    # reuse experiment switched on or resized (reuse/train guards its own configuration).
    # only_revalidated picks a subset of the same networks, whose mappings are cached by
    # network, so it may change on resume too.
    claimed = {
        k: v
        for k, v in to_jsonable(config).items()
        if not k.startswith("reuse") and k != "only_revalidated"
    }
    return RunFolder(
        folder,
        {"project": claimed},
        resume=resume,
        force=force,
        what="projection study",
        config_name=STUDY_FILE,
    )


def _map_all(
    folder: Path, config: ProjectConfig, arms: Mapping[int, ArmNetworks], say: Progress
) -> tuple[dict[str, list[dict[str, Any]]], dict[str, list[dict[str, Any]]], list[dict[str, Any]]]:
    """Every mapping (cached): the records per cell, per random cell, and the reflexive."""
    cells: dict[str, list[dict[str, Any]]] = {}
    random_cells: dict[str, list[dict[str, Any]]] = {}
    reflexive: list[dict[str, Any]] = []
    for b in config.joints:
        for j, net in enumerate(arms[b].nets):
            say(f"target {b} joints, network {arms[b].ids[j]}: sampling and mapping")
            inputs = target_inputs(config, net, b, arms[b].ids[j])
            for a in config.joints:
                for i in range(len(arms[a].nets)):
                    rec = mapping_record(folder, config, arms, a, i, b, j, inputs)
                    if rec["reflexive"]:
                        reflexive.append(rec)
                    else:
                        cells.setdefault(f"{a}-{b}", []).append(rec)
                for r in range(len(arms[a].random)):
                    rec = mapping_record(folder, config, arms, a, r, b, j, inputs, random=True)
                    random_cells.setdefault(f"{a}-{b}", []).append(rec)
    return cells, random_cells, reflexive


def run(
    config: ProjectConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: Progress | None = None,
    trained: Mapping[int, Path] | None = None,
    figures: bool = True,
    force: bool = False,
) -> dict[str, Any]:
    """Run (or, with ``resume``, continue) the projection study in ``out``; write and
    return the results.

    ``trained`` maps a joint count to a finished ``ReachTraining`` folder whose networks
    are adopted when its configuration equals this study's (e.g. ``reproduce``'s reach
    part); everything finished in ``out`` is reused.
    """
    folder = Path(out)
    say = progress or (lambda _line: None)
    run_folder = claim(folder, config, resume=resume, force=force)
    start = time.perf_counter()
    arms: dict[int, ArmNetworks] = {}
    for n in config.joints:
        say(f"arm with {n} joints: training and pruning {config.dqn_config(n).networks} network(s)")
        arms[n] = arm_networks(folder, config, n, trained=(trained or {}).get(n), log=progress)
    cells, random_cells, reflexive = _map_all(folder, config, arms, say)
    summary = {key: summarise_cell(records) for key, records in sorted(cells.items())}
    random_summary = {key: summarise_cell(records) for key, records in sorted(random_cells.items())}
    reflexive_summary = summarise_cell(reflexive) if reflexive else None
    results = study_results(config, arms, summary, random_summary, reflexive_summary)
    results["wall_s"] = time.perf_counter() - start
    if config.reuse:  # the projections first, so they are on disk while reuse trains
        results["reuse_done"] = False
        run_folder.write_results(results)
        say("reuse experiment")
        results["reuse"] = run_reuse(folder, config, arms, log=progress)
        results.update({f"reuse_{k}": v for k, v in results["reuse"].items() if _is_scalar(v)})
        results["reuse_done"] = True
        results["wall_s"] = time.perf_counter() - start
    written = run_folder.write_results(results)
    if figures:
        project_figures.draw_all(written, run_folder.figures)
    return written


def run_study(
    out: str | Path,
    config: ProjectConfig,
    *,
    trained: Mapping[int, Path] | None = None,
    figures: bool = True,
    log: Progress | None = None,
) -> dict[str, Any]:
    """``run(config, out, resume=True, ...)``: run or continue the study in ``out``."""
    return run(config, out, resume=True, progress=log, trained=trained, figures=figures)
