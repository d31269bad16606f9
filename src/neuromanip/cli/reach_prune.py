"""The ``neuromanip reach prune`` command (reaching study II: analysis and pruning).

``cli.py`` adds it to the ``reach`` sub-app with ``register(reach_app)``. Everything from
``neuromanip.cli`` is imported inside the command, so this module can be imported while
``cli.py`` itself is still being initialised.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from neuromanip.config import doc_of
from neuromanip.rl.dqn import DQNConfig
from neuromanip.sim.planar_arm import ArmConfig
from neuromanip.studies.prune.study import PruneConfig

#: Default training budget of the prune command (episodes per network; DQNConfig's).
DEFAULT_BUDGET = DQNConfig.budget_episodes


def register(reach_app: typer.Typer) -> None:
    """Add the ``prune`` command to the ``reach`` sub-app."""
    reach_app.command("prune")(reach_prune)


def reach_prune(
    out: Annotated[Path, typer.Option(help="study folder to write (train/, steps/, results)")],
    joints: Annotated[int, typer.Option(help=doc_of(ArmConfig, "n_joints"))] = 3,
    width: Annotated[int, typer.Option(help=doc_of(DQNConfig, "width"))] = 48,
    networks: Annotated[int, typer.Option(help=doc_of(DQNConfig, "networks"))] = 2,
    seed: Annotated[int, typer.Option(help=doc_of(DQNConfig, "seed"))] = 0,
    tau: Annotated[float, typer.Option(help=doc_of(PruneConfig, "tau"))] = PruneConfig.tau,
    steps: Annotated[int, typer.Option(help=doc_of(PruneConfig, "steps"))] = PruneConfig.steps,
    sweep_tau: Annotated[
        bool, typer.Option(help="also run one reduction step per tau in 0, 0.05, ..., 0.4")
    ] = False,
    sample_episodes: Annotated[
        int, typer.Option(help=doc_of(PruneConfig, "sample_episodes"))
    ] = PruneConfig.sample_episodes,
    analysis_episodes: Annotated[
        int, typer.Option(help=doc_of(PruneConfig, "analysis_episodes"))
    ] = PruneConfig.analysis_episodes,
    budget_episodes: Annotated[
        int, typer.Option(help=doc_of(DQNConfig, "budget_episodes"))
    ] = DEFAULT_BUDGET,
    retrain_budget_episodes: Annotated[
        int, typer.Option(help=doc_of(PruneConfig, "retrain_budget_episodes"))
    ] = PruneConfig.retrain_budget_episodes,
    max_layer_removals: Annotated[
        int, typer.Option(help=doc_of(PruneConfig, "max_layer_removals"))
    ] = PruneConfig.max_layer_removals,
    include_unvalidated: Annotated[
        bool, typer.Option(help=doc_of(PruneConfig, "include_unvalidated"))
    ] = False,
    resume: Annotated[
        bool, typer.Option(help="reuse the finished parts in --out and continue the rest")
    ] = False,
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
    from neuromanip.cli.common import parse_sets, user_errors
    from neuromanip.studies.prune.study import PruneStudy

    with user_errors():
        prune = PruneConfig(
            tau=tau,
            steps=steps,
            sample_episodes=sample_episodes,
            analysis_episodes=analysis_episodes,
            retrain_budget_episodes=retrain_budget_episodes,
            sweep_tau=sweep_tau,
            max_layer_removals=max_layer_removals,
            include_unvalidated=include_unvalidated,
        )
        arm = ArmConfig(n_joints=joints)
        dqn = DQNConfig(width=width, networks=networks, seed=seed, budget_episodes=budget_episodes)
        arm, dqn, prune = parse_sets(set_ or [], arm, dqn, prune)
        study = PruneStudy(
            arm,
            dqn,
            prune,
            out,
            resume=resume,
            checkpoint_every_s=checkpoint_every_s,
            log=None if quiet else typer.echo,
        )
        results = study.run()
    if results["networks_pruned"]:
        typer.echo(
            f"pruned {len(results['networks_pruned'])}/{results['networks']} networks: "
            f"{results['initial_total_neurons']:.0f} -> {results['final_total_neurons']:.1f} "
            f"hidden neurons, all revalidated: {bool(results['final_validated'])}, "
            f"layers removed: {results['layers_removed']}; results: {out / 'results.json'}"
        )
    else:
        typer.echo(f"{results['note']}; results: {out / 'results.json'}")
