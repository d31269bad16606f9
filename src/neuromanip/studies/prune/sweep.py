"""The τ sweep of Figure 4A: one reduction step per τ on the trained networks (the same
sample episodes as step 1), each retrained to validation."""

from __future__ import annotations

from typing import Any

from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.studies.prune.merge import merge_builder
from neuromanip.studies.prune.retrain import Workspace
from neuromanip.studies.prune.seeds import SAMPLE, SWEEP_RETRAIN, derived_seed
from neuromanip.studies.prune.summary import aggregate


def tau_sweep(
    ws: Workspace, chosen: list[int], nets: list[MLPEnsemble], first_step: list[dict[str, Any]]
) -> list[dict[str, Any]]:
    """One row per τ of ``sweep_taus``: the step's means over networks and their jobs."""
    rows = []
    for i, tau in enumerate(ws.prune.sweep_taus):
        records = []
        for j, m in enumerate(chosen):
            if abs(float(tau) - float(ws.prune.tau)) < 1e-12:
                records.append(first_step[j])  # the same sample, τ and network: step 1
                continue
            ws.log(f"network {m}: tau sweep {tau:.2f}")
            build = merge_builder(
                ws, nets[m], float(tau), derived_seed(ws.dqn.seed, m, SAMPLE, 0), m
            )
            seed = derived_seed(ws.dqn.seed, m, SWEEP_RETRAIN, i)
            record, _ = ws.job(f"sweep_tau{tau:.2f}_net{m}", m, nets[m], build, seed)
            records.append(record)
        rows.append({"tau": float(tau), **aggregate(records)})
    return rows
