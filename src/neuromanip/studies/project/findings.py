"""The paper's findings (1)-(5) of section 6.2, checked against the cell means of the
projection study (each: ``holds`` and the numbers it was judged on)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, cast

import numpy as np

from neuromanip.studies.project.config import ProjectConfig


def _mean_of(summary: Mapping[str, dict[str, Any]], key: str, field: str) -> float | None:
    stats = summary.get(key, {}).get(field)
    return None if not stats else stats.get("mean")


def findings(
    config: ProjectConfig,
    summary: Mapping[str, dict[str, Any]],
    random_summary: Mapping[str, dict[str, Any]],
) -> dict[str, dict[str, Any]]:
    """The paper's findings (1)-(5) (section 6.2) checked against our cell means.

    Each entry has ``holds`` (True/False, None when the cells it needs are missing) and
    the numbers it was judged on.
    """
    E = "linear_normalized_error"
    C = "linear_coverage"
    cross = [(a, b) for a in config.joints for b in config.joints]

    def mean(key: str, field: str) -> float | None:
        return _mean_of(summary, key, field)

    out: dict[str, dict[str, Any]] = {}
    # (1) linear beats greedy (lower Ē and higher C) on the a-a mappings.
    same = [f"{a}-{a}" for a in config.joints if mean(f"{a}-{a}", E) is not None]
    lin = [mean(k, E) for k in same]
    gre = [mean(k, "greedy_normalized_error") for k in same]
    lin_c = [mean(k, C) for k in same]
    gre_c = [mean(k, "greedy_coverage") for k in same]
    out["1_linear_beats_greedy"] = {
        "holds": None
        if not same
        else bool(
            all(x < y for x, y in zip(lin, gre, strict=True) if x is not None and y is not None)
            and all(
                x > y for x, y in zip(lin_c, gre_c, strict=True) if x is not None and y is not None
            )
        ),
        "cells": same,
        "linear_error": lin,
        "greedy_error": gre,
        "linear_coverage": lin_c,
        "greedy_coverage": gre_c,
    }
    # (2) error grows and coverage falls with |a − b|.
    by_gap: dict[int, list[tuple[float, float]]] = {}
    for a, b in cross:
        e, c = mean(f"{a}-{b}", E), mean(f"{a}-{b}", C)
        if e is not None and c is not None:
            by_gap.setdefault(abs(a - b), []).append((e, c))
    gaps = sorted(by_gap)
    err_gap = [float(np.mean([v[0] for v in by_gap[g]])) for g in gaps]
    cov_gap = [float(np.mean([v[1] for v in by_gap[g]])) for g in gaps]
    out["2_worse_with_joint_difference"] = {
        "holds": None
        if len(gaps) < 2
        else bool(np.all(np.diff(err_gap) > 0) and np.all(np.diff(cov_gap) < 0)),
        "joint_difference": gaps,
        "error_mean": err_gap,
        "coverage_mean": cov_gap,
    }
    # (3) complex → simple (a > b) maps slightly better than the reverse.
    down = [mean(f"{a}-{b}", E) for a, b in cross if a > b]
    up = [mean(f"{a}-{b}", E) for a, b in cross if a < b]
    down_v = [v for v in down if v is not None]
    up_v = [v for v in up if v is not None]
    out["3_complex_into_simple_better"] = {
        "holds": None if not (down_v and up_v) else bool(np.mean(down_v) < np.mean(up_v)),
        "error_more_to_fewer_joints": float(np.mean(down_v)) if down_v else None,
        "error_fewer_to_more_joints": float(np.mean(up_v)) if up_v else None,
    }
    # (4) among cross-arm mappings 4-2 (balanced) is closest to 3-3, and 2-4 is worst.
    base = mean("3-3", E)
    others = {f"{a}-{b}": mean(f"{a}-{b}", E) for a, b in cross if a != b}
    others = {k: v for k, v in others.items() if v is not None}
    holds4: bool | None = None
    if base is not None and "4-2" in others and "2-4" in others:
        closest = min(others, key=lambda k: abs(cast(float, others[k]) - base))
        worst = max(others, key=lambda k: cast(float, others[k]))
        holds4 = closest == "4-2" and worst == "2-4"
    out["4_4to2_closest_2to4_worst"] = {
        "holds": holds4,
        "error_3_3": base,
        "error_cross": others,
        "error_4_2_naive": mean("4-2", "linear_naive_normalized_error")
        if config.transform == "balanced"
        else mean("4-2", E),
    }
    # (5) layer-wise: corresponding layers map best, first and last strongest (3-3 𝒫).
    out["5_layerwise_diagonal"] = _layer_finding(summary)
    return out


def _layer_finding(summary: Mapping[str, dict[str, Any]]) -> dict[str, Any]:
    cell = summary.get("3-3")
    if not cell or cell.get("layer_projection") is None:
        return {"holds": None}
    P = np.asarray(cell["layer_projection"], dtype=np.float64)
    if P.shape[0] != P.shape[1]:
        return {"holds": None}
    diag = np.diag(P)
    off = (P.sum(axis=0) - diag) / max(P.shape[0] - 1, 1)
    strongest = sorted(np.argsort(diag)[-2:].tolist())
    diagonal_best = bool(np.all(np.argmax(P, axis=0) == np.arange(P.shape[1])))
    first_last = strongest == [0, P.shape[0] - 1]
    record: dict[str, Any] = {
        "holds": bool(diagonal_best and first_last),
        "diagonal_is_column_max": diagonal_best,
        "first_and_last_strongest": first_last,
        "diagonal": diag.tolist(),
        "off_diagonal_mean": off.tolist(),
        "strongest_layers": [k + 1 for k in strongest],
    }
    if cell.get("layer_error") is not None:
        Ev = np.asarray(cell["layer_error"], dtype=np.float64)
        record["layer_error_diagonal"] = np.diag(Ev).tolist()
        record["layer_error_diagonal_is_column_min"] = bool(
            np.all(np.nanargmin(Ev, axis=0) == np.arange(Ev.shape[1]))
        )
    return record
