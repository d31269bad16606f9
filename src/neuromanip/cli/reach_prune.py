"""The ``neuromanip reach prune`` command (reaching study II: analysis and pruning).

``cli/reach.py`` adds it to the ``reach`` sub-app with ``register(reach_app)``. Only light
configuration modules are imported here; the study when the command runs.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from neuromanip.cli.common import ScaleChoice
from neuromanip.config import at_scale, doc_of, with_overrides
from neuromanip.rl.config import DQNConfig
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.prune.config import (
    DEFAULT_NETWORKS,
    N_JOINTS,
    PruneConfig,
    networks_at_scale,
)


class MaxDistance(StrEnum):
    """``PruneConfig.max_distance``: the readings of the seed's "maximum cluster distance"."""

    layer = "layer"
    network = "network"
    layer_pairwise = "layer_pairwise"
    network_pairwise = "network_pairwise"


SCALE_HELP_PRUNE = (
    "start from the configuration of `reproduce --scale` (smoke|quick|paper: its pruning "
    "settings and the reach study's 3-joint networks); the options given override it "
    "(default: the defaults shown)"
)


def register(reach_app: typer.Typer) -> None:
    """Add the ``prune`` command to the ``reach`` sub-app."""
    reach_app.command(
        "prune", short_help="Prune trained networks by merging neurons (Eq. 2-4), retrain."
    )(reach_prune)


def _help(cls: type, name: str, default: Any) -> str:
    return f"{doc_of(cls, name)} (default: {default}, or the --scale's)"


def prune_configs(
    scale: ScaleChoice | None, network: dict[str, Any], pruning: dict[str, Any]
) -> tuple[ArmConfig, DQNConfig, PruneConfig]:
    """The arm, DQN and pruning configuration of ``reach prune``: the scale's (or the
    defaults) with the options given (None: not given)."""
    if scale is None:
        arm = ArmConfig(n_joints=N_JOINTS)
        dqn = DQNConfig(networks=DEFAULT_NETWORKS)
        prune = PruneConfig()
    else:
        networks = networks_at_scale(scale.value)
        arm, dqn = networks.arm_config(N_JOINTS), networks.dqn_config()
        prune = at_scale(PruneConfig, scale.value)
    joints = network.pop("n_joints", None)
    if joints is not None:
        arm = with_overrides(arm, n_joints=joints)
    dqn = with_overrides(dqn, **{k: v for k, v in network.items() if v is not None})
    prune = with_overrides(prune, **{k: v for k, v in pruning.items() if v is not None})
    return arm, dqn, prune


def reach_prune(
    out: Annotated[Path, typer.Option(help="study folder to write (train/, steps/, results)")],
    scale: Annotated[ScaleChoice | None, typer.Option(help=SCALE_HELP_PRUNE)] = None,
    joints: Annotated[int | None, typer.Option(help=_help(ArmConfig, "n_joints", N_JOINTS))] = None,
    width: Annotated[int | None, typer.Option(help=_help(DQNConfig, "width", 48))] = None,
    networks: Annotated[
        int | None, typer.Option(help=_help(DQNConfig, "networks", DEFAULT_NETWORKS))
    ] = None,
    seed: Annotated[int | None, typer.Option(help=_help(DQNConfig, "seed", 0))] = None,
    tau: Annotated[
        float | None, typer.Option(help=_help(PruneConfig, "tau", PruneConfig.tau))
    ] = None,
    steps: Annotated[
        int | None, typer.Option(help=_help(PruneConfig, "steps", PruneConfig.steps))
    ] = None,
    sweep_tau: Annotated[
        bool | None,
        typer.Option(help="also run one reduction step per tau in 0, 0.05, ..., 0.4"),
    ] = None,
    sample_episodes: Annotated[
        int | None,
        typer.Option(help=_help(PruneConfig, "sample_episodes", PruneConfig.sample_episodes)),
    ] = None,
    analysis_episodes: Annotated[
        int | None,
        typer.Option(help=_help(PruneConfig, "analysis_episodes", PruneConfig.analysis_episodes)),
    ] = None,
    budget_episodes: Annotated[
        int | None,
        typer.Option(help=_help(DQNConfig, "budget_episodes", DQNConfig.budget_episodes)),
    ] = None,
    retrain_budget_episodes: Annotated[
        int | None,
        typer.Option(
            help=_help(PruneConfig, "retrain_budget_episodes", PruneConfig.retrain_budget_episodes)
        ),
    ] = None,
    max_layer_removals: Annotated[
        int | None,
        typer.Option(help=_help(PruneConfig, "max_layer_removals", PruneConfig.max_layer_removals)),
    ] = None,
    include_unvalidated: Annotated[
        bool | None, typer.Option(help=doc_of(PruneConfig, "include_unvalidated"))
    ] = None,
    max_distance: Annotated[
        MaxDistance | None,
        typer.Option(help=_help(PruneConfig, "max_distance", PruneConfig.max_distance)),
    ] = None,
    trained: Annotated[
        Path | None,
        typer.Option(
            help="a finished training folder (the train/ of a study with the same arm and "
            "network options) whose networks to prune instead of training new ones"
        ),
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="reuse the finished parts in --out and continue the rest")
    ] = False,
    force: Annotated[bool, typer.Option(help="start afresh over a study in --out")] = False,
    checkpoint_every_s: Annotated[
        float, typer.Option(help="wall seconds between training checkpoints")
    ] = 30.0,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="override any ArmConfig, DQNConfig or PruneConfig field, KEY=VALUE "
            "(repeatable), e.g. --set max_steps=20",
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option(help="no progress lines")] = False,
) -> None:
    """Train networks, prune them by merging neurons (Eq. 2-4), retrain, remove layers."""
    from neuromanip.cli.common import parse_sets, progress_printer, user_errors
    from neuromanip.studies.prune.study import run

    with user_errors():
        network = {
            "n_joints": joints,
            "width": width,
            "networks": networks,
            "seed": seed,
            "budget_episodes": budget_episodes,
        }
        pruning = {
            "tau": tau,
            "steps": steps,
            "sweep_tau": sweep_tau,
            "sample_episodes": sample_episodes,
            "analysis_episodes": analysis_episodes,
            "retrain_budget_episodes": retrain_budget_episodes,
            "max_layer_removals": max_layer_removals,
            "include_unvalidated": include_unvalidated,
            "max_distance": None if max_distance is None else max_distance.value,
        }
        arm, dqn, prune = prune_configs(scale, network, pruning)
        arm, dqn, prune = parse_sets(set_ or [], arm, dqn, prune)
        results = run(
            prune,
            out,
            resume=resume,
            force=force,
            progress=progress_printer(quiet),
            arm=arm,
            dqn=dqn,
            trained=trained,
            checkpoint_every_s=checkpoint_every_s,
        )
    if results["networks_pruned"]:
        typer.echo(
            f"pruned {len(results['networks_pruned'])}/{results['networks']} networks: "
            f"{results['initial_total_neurons']:.0f} -> {results['final_total_neurons']:.1f} "
            f"hidden neurons, all revalidated: {bool(results['final_validated'])}, "
            f"layers removed: {results['layers_removed']}; results: {out / 'results.json'}"
        )
    else:
        typer.echo(f"{results['note']}; results: {out / 'results.json'}")
