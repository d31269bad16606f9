"""Seed replicates of the grasp study: every headline row as the mean over seeds with its
95 % interval (issue "Seed 000 at the paper's numbers", *Across seeds*).

The main run (``config.seed``) is the study as it is; replicate ``k`` (1 ... seeds − 1) is
the same study at master seed ``config.seed + k`` in ``replicates/seed<N>/`` of the main
run folder, each its own ``RunFolder`` (resumable one by one). Two design steps are not
repeated per replicate, because they choose the method rather than measure it:

* Figure 4's sweep of hidden widths × learning rates: a replicate trains the paper's
  6–6–6–1 network only (``slip_hidden_sweep=(6,)``, one initialisation);
* the RPN's (η, β) grid: a replicate sweeps only the cells the main run's tuning chose
  (one per selector), so each replicate still picks its selector on its own tuning runs.

Every claim key of ``claims.CLAIMS`` that a run measured gets ``<key>_mean``,
``<key>_ci95_low``, ``<key>_ci95_high`` and ``<key>_seeds`` (the seeds that measured it)
in the main run's results.json; the rows (``neuromanip.claims.rows``) then show the mean,
marked, with the interval.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from neuromanip.claims import number
from neuromanip.studies.grasp.claims import CLAIMS
from neuromanip.studies.grasp.config import GraspStudyConfig

PAPER_SLIP_HIDDEN = 6
"""The seed's 6–6–6–1 slip network: the one width a replicate trains."""

RunStudy = Callable[..., dict[str, Any]]
"""``study.run`` (passed in, so that this module does not import the study)."""


def mean_ci95(values: Sequence[float]) -> tuple[float, float, float]:
    """The mean of ``values`` and its two-sided 95 % Student-t interval; with one value
    the interval is that value (no spread measured)."""
    from scipy import stats

    n = len(values)
    if n == 0:
        raise ValueError("mean_ci95 needs at least one value")
    mean = math.fsum(values) / n
    if n == 1:
        return mean, mean, mean
    sd = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return mean, mean - half, mean + half


def aggregate(runs: Sequence[Mapping[str, Any]], keys: Iterable[str]) -> dict[str, Any]:
    """``<key>_mean``, ``_ci95_low``, ``_ci95_high`` and ``_seeds`` of each key over the runs
    that measured it (a number, not None or NaN); keys no run measured are left out."""
    out: dict[str, Any] = {}
    for key in keys:
        values = [v for run in runs if (v := number(dict(run), key)) is not None]
        if not values:
            continue
        mean, low, high = mean_ci95(values)
        out.update(
            {
                f"{key}_mean": mean,
                f"{key}_ci95_low": low,
                f"{key}_ci95_high": high,
                f"{key}_seeds": len(values),
            }
        )
    return out


def replicate_config(config: GraspStudyConfig, k: int, main: Mapping[str, Any]) -> GraspStudyConfig:
    """Replicate ``k``'s configuration: master seed ``config.seed + k``, no replicates of
    its own, the paper's slip width only and the RPN cells the main run tuned to."""
    tuned = main.get("rpn_tuned") or {}
    etas = sorted({float(cell["learning_rate"]) for cell in tuned.values()})
    betas = sorted({float(cell["damping"]) for cell in tuned.values()})
    return dataclasses.replace(
        config,
        seed=config.seed + k,
        seeds=1,
        slip_hidden_sweep=(PAPER_SLIP_HIDDEN,),
        slip_seeds=1,
        rpn_sweep_eta=tuple(etas) or config.rpn_sweep_eta,
        rpn_sweep_beta=tuple(betas) or config.rpn_sweep_beta,
    )


def run_replicates(
    run_study: RunStudy,
    config: GraspStudyConfig,
    folder: Path,
    main: Mapping[str, Any],
    components: Mapping[str, Any],
    progress: Callable[[str], None],
) -> dict[str, Any]:
    """Run (or resume) the replicates under ``folder/replicates`` and return the seed
    statistics of every claim key over the main run and them, with ``seeds``."""
    runs: list[Mapping[str, Any]] = [main]
    for k in range(1, config.seeds):
        replicate = replicate_config(config, k, main)
        out = folder / "replicates" / f"seed{replicate.seed}"
        progress(f"replicate {k} of {config.seeds - 1} (seed {replicate.seed})")
        runs.append(run_study(replicate, out, resume=(out / "config.json").exists(), **components))
    return {"seeds": config.seeds, **aggregate(runs, [claim.key for claim in CLAIMS])}
