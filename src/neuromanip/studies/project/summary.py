"""The projection study's numbers: statistics of a cell's mappings (mean, sd, the mean
layer-wise matrices), linear CKA against the projection, and the flat results of the
study with the paper's findings.

The a-a cells average the M(M-1) mappings between different networks; a network onto
itself (reflexive) is reported apart (the paper's 25 per cell included its 5 reflexive
ones, which would pull 3-3 towards 0). Findings are judged on the means; the spreads are
in results.json beside them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import stats as scipy_stats

from neuromanip.studies.project.claims import PAPER
from neuromanip.studies.project.config import ProjectConfig
from neuromanip.studies.project.findings import findings
from neuromanip.studies.project.networks import ArmNetworks

METRICS = ("normalized_error", "saturation", "coverage")


def _stats(values: list[float]) -> dict[str, float | int | None]:
    arr = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=np.float64)
    if arr.size == 0:
        return {"mean": None, "sd": None, "min": None, "max": None, "n": 0}
    return {
        "mean": float(arr.mean()),
        "sd": float(arr.std(ddof=1)) if arr.size > 1 else 0.0,
        "min": float(arr.min()),
        "max": float(arr.max()),
        "n": int(arr.size),
    }


def _mean_matrix(records: list[dict[str, Any]], key: str) -> list[list[float | None]] | None:
    mats = [np.asarray(r[key], dtype=np.float64) for r in records if key in r]
    if not mats or len({m.shape for m in mats}) != 1:
        return None
    with np.errstate(all="ignore"):
        mean = np.nanmean(np.stack(mats), axis=0)
    return [[None if not np.isfinite(v) else float(v) for v in row] for row in mean]


def summarise_cell(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean, sd, min, max and count of every variant's metrics over a cell's mappings,
    plus the mean layer-wise matrices."""
    cell: dict[str, Any] = {"mappings": len(records)}
    variants = sorted({k for r in records for k, v in r.items() if isinstance(v, dict)})
    for variant in variants:
        for metric in METRICS:
            cell[f"{variant}_{metric}"] = _stats(
                [r[variant][metric] for r in records if variant in r]
            )
    for key in ("layer_projection", "layer_error", "layer_cka"):
        cell[key] = _mean_matrix(records, key)
    return cell


def _spearman(x: np.ndarray, y: np.ndarray) -> dict[str, float | int | None]:
    keep = np.isfinite(x) & np.isfinite(y)
    if keep.sum() < 3:
        return {"rho": None, "p": None, "n": int(keep.sum())}
    res = scipy_stats.spearmanr(x[keep], y[keep])
    return {"rho": float(res.statistic), "p": float(res.pvalue), "n": int(keep.sum())}


def cka_agreement(cell: Mapping[str, Any]) -> dict[str, Any]:
    """Spearman rank correlation of mean CKA with 𝒫 and with −Ē over the layer pairs."""
    out: dict[str, Any] = {}
    if cell.get("layer_cka") is None or cell.get("layer_projection") is None:
        return out
    cka = np.asarray(cell["layer_cka"], dtype=np.float64)
    proj = np.asarray(cell["layer_projection"], dtype=np.float64)
    out["cka_vs_projection_all_pairs"] = _spearman(cka.ravel(), proj.ravel())
    out["cka_vs_projection_diagonal"] = _spearman(np.diag(cka), np.diag(proj))
    if cell.get("layer_error") is not None:
        err = np.asarray(cell["layer_error"], dtype=np.float64)
        out["cka_vs_layer_error_all_pairs"] = _spearman(cka.ravel(), -err.ravel())
        out["cka_vs_layer_error_diagonal"] = _spearman(np.diag(cka), -np.diag(err))
        out["projection_vs_layer_error_all_pairs"] = _spearman(proj.ravel(), -err.ravel())
    out["cka_diagonal"] = np.diag(cka).tolist()
    out["projection_diagonal"] = np.diag(proj).tolist()
    return out


def study_results(
    config: ProjectConfig,
    arms: Mapping[int, ArmNetworks],
    summary: dict[str, dict[str, Any]],
    random_summary: dict[str, dict[str, Any]],
    reflexive: dict[str, Any] | None,
) -> dict[str, Any]:
    results: dict[str, Any] = {
        "joints": list(config.joints),
        "networks": config.networks,
        "only_revalidated": config.only_revalidated,
        "width": config.width,
        "lam": config.lam,
        "transform": config.transform,
        "fit_episodes": config.fit_episodes,
        "validation_episodes": config.validation_episodes,
        "prune_steps": config.prune_steps,
        **PAPER,
    }
    for n, arm in arms.items():
        results[f"n{n}_networks_used"] = len(arm.nets)
        results[f"n{n}_network_ids"] = arm.ids
        results[f"n{n}_pruned_neurons_per_layer"] = arm.mean_widths
        results[f"n{n}_pruned_total_neurons"] = float(sum(arm.mean_widths))
        results[f"n{n}_trained_validated"] = arm.prune_results.get("networks_validated")
    for prefix, table in (("", summary), ("random_", random_summary)):
        for key, cell in table.items():
            pair = key.replace("-", "_")
            results[f"{prefix}{pair}_mappings"] = cell["mappings"]
            for field, stats in cell.items():
                metric = next((m for m in METRICS if field.endswith("_" + m)), None)
                if metric is None or not isinstance(stats, dict):
                    continue
                variant = field[: -len(metric) - 1]
                name = f"{prefix}{variant}_{pair}_{metric}"
                results[f"{name}_mean"] = stats["mean"]
                results[f"{name}_sd"] = stats["sd"]
    if reflexive:
        for metric in METRICS:
            results[f"reflexive_linear_{metric}_mean"] = reflexive[f"linear_{metric}"]["mean"]
            results[f"reflexive_greedy_{metric}_mean"] = reflexive[f"greedy_{metric}"]["mean"]
    # Linear CKA against the projection over the layer pairs of every cell that has both.
    for key, cell in summary.items():
        agreement = cka_agreement(cell)
        for name in (
            "cka_vs_projection_all_pairs",
            "cka_vs_projection_diagonal",
            "cka_vs_layer_error_all_pairs",
        ):
            if name in agreement:
                results[f"{key.replace('-', '_')}_{name}_rho"] = agreement[name]["rho"]
    results["cells"] = summary
    results["random_cells"] = random_summary
    results["reflexive"] = reflexive
    results["findings"] = findings(config, summary, random_summary)
    results.update({f"finding_{k}": v["holds"] for k, v in results["findings"].items()})
    return results
