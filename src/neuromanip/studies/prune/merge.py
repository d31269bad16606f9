"""Pruning by merging neurons (seed 001, §5), step by step: sample the current network's
greedy episodes, prune each layer (Eq. 2 distances → average-linkage tree → τ
segmentation → Eq. 4 merge, :func:`neuromanip.analysis.prune_member`), measure, retrain
to validation, and repeat on the retrained network.

Cluster threshold: the seed's §5 compares the Eq. 3 distance of a cluster (the mean over
all pairs inside it) with d_τ = τ · (the maximum cluster distance), so ``criterion`` is
``"eq3"`` by default; ``"linkage"`` (the UPGMA merge height) cuts deeper at the same τ.
Which "maximum cluster distance" the seed means is ``max_distance``
(``analysis.clustering.READINGS``).

Refit (``refit``, on by default; beyond the seed): Eq. 4 alone loses most of a network's
skill at τ = 0.2 (measured on three trained 3-joint networks: 277/281/286 successes on
their fixed goals → 20/121/26), and retraining from there learns about as fast as from
scratch, so it rarely passes again within its budget. The reduced network's later
layers are therefore re-solved by least squares on the same sample episodes (the
original's cluster sums as targets, ``analysis.refit``) before retraining: 190/249/209.
The Eq. 4 numbers stay in each record (``eq4_successes_after_reduction``).
"""

from __future__ import annotations

from typing import Any

from neuromanip.analysis.merge import prune_member
from neuromanip.analysis.refit import output_error, refit_member
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.studies.prune.measure import sample
from neuromanip.studies.prune.retrain import Build, Workspace
from neuromanip.studies.prune.seeds import RETRAIN, SAMPLE, derived_seed


def merge_builder(ws: Workspace, net: MLPEnsemble, tau: float, sample_seed: int, m: int) -> Build:
    """The reduction of network ``m`` (``net``) at threshold ``tau`` on its own sample
    episodes: Eq. 4, then (``refit``) the least-squares refit of ``analysis.refit``, with
    the Eq. 4 network's successes on the network's fixed goals recorded beside."""

    def build() -> tuple[MLPEnsemble, dict[str, Any]]:
        obs = sample(ws.arm, net, sample_seed, ws.prune.sample_episodes)
        result = prune_member(
            net, 0, obs, tau, criterion=ws.prune.criterion, reading=ws.prune.max_distance
        )
        silent = [int((z == 0).sum()) for z in result.maxima]
        info: dict[str, Any] = {"tau": tau, "silent_neurons": silent, "refit": ws.prune.refit}
        if not ws.prune.refit:
            return result.net, info
        eq4_successes, eq4_reward = ws.evaluate(result.net, m)
        info["eq4_successes_after_reduction"] = eq4_successes
        info["eq4_final_reward_after_reduction"] = eq4_reward
        refit = refit_member(net, 0, result.net, result.segmentation, result.maxima, obs)
        # Keep the refit only where it is closer to the original on the samples (where
        # Eq. 4 is exact, e.g. τ = 0, the least squares can only add rounding).
        errors = [output_error(net, candidate, obs) for candidate in (result.net, refit)]
        info["refit_used"] = bool(errors[1] < errors[0])
        info["eq4_output_mse"], info["refit_output_mse"] = errors
        return (refit if info["refit_used"] else result.net), info

    return build


def reduction_steps(
    ws: Workspace, chosen: list[int], nets: list[MLPEnsemble]
) -> tuple[list[list[dict[str, Any]]], dict[int, MLPEnsemble]]:
    """``steps`` reductions at τ of every chosen network, each retrained before the next:
    the job records per step and the network each ends with."""
    per_step: list[list[dict[str, Any]]] = [[] for _ in range(ws.prune.steps)]
    final: dict[int, MLPEnsemble] = {}
    for m in chosen:
        current = nets[m]
        for k in range(ws.prune.steps):
            ws.log(f"network {m}: reduction step {k + 1}/{ws.prune.steps}")
            build = merge_builder(
                ws, current, float(ws.prune.tau), derived_seed(ws.dqn.seed, m, SAMPLE, k), m
            )
            retrain_seed = derived_seed(ws.dqn.seed, m, RETRAIN, k)
            record, current = ws.job(f"net{m}_step{k}", m, current, build, retrain_seed)
            per_step[k].append(record)
        final[m] = current
    return per_step, final
