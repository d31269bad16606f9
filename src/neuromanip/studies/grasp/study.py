"""Grasp learning study (Matsuoka 1995): data collection on the simulated hand, the three
networks, the integrated grasping loop, and the comparisons beyond the paper.

``run(config, out)`` claims a ``RunFolder`` and runs the stages, each cached for resume:

    1. data      (``data.py``) curling experiments (section 2.1) of the 8 training and 4
                 test objects, the new object's curls, and grasp trials of every object
                 with each of the 8 actions; kept in ``checkpoints/data.safetensors``.
    2. hardness  (``hardness.py``) the competitive layer (6 neurons), Figure 3, and the
                 new object's neuron retrained for 500 epochs, timed; (``new_object.py``)
                 the new object curled one experiment at a time until its neuron settles.
    3. slip      (``slip.py``, ``slip_windows.py``, ``shear_slip.py``) the 6–6–6–1
                 back-propagation network on one reading per finger and Figure 4's sweep
                 of learning rates and hidden widths; the same network on the shear rows
                 across the slip direction (``sim.grasp.shear``) and its inputs'
                 ambiguity; beyond the paper, window detectors on the 2-level and the raw
                 readings.
    4. grasping  (``ground_truth.py``, ``expected_reward.py``, ``replay.py``,
                 ``grasping.py``, ``new_class.py``) the strict optimum per class from the
                 simulator, the paper's optimum (the highest expected r) from fresh trials,
                 the classified RPN loop (steps 1–8) with both selectors' η/β sweeps on
                 tuning runs and Figure 7, the multiple-hidden-layer RPN on a class met
                 late, and two contextual bandits.

    5. seeds     (``replicates.py``) where ``seeds`` > 1, the study again at seed + 1, ...
                 in ``replicates/seed<N>/`` (Figure 4's sweep and the RPN grid reduced to
                 the choices this run made) and every claim's mean and 95 % interval.

A resumed run loads each finished stage (its ``phases/<name>.json`` and checkpoint)
instead of running it; every stage draws from its own seeded streams, so the numbers
are those of an uninterrupted run.

Run folder::

    config.json  metrics.jsonl  results.json  ours_vs_paper.md  phases/*.json
    checkpoints/{data,hardness,slip,reward_trials}.safetensors
    figures/{fig3_hardness,fig4_slip_training,shear_rows,fig7_rpn_weights,curls,
             learners}.{png,svg}
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import torch

from neuromanip.config import to_jsonable
from neuromanip.nets.competitive import CompetitiveConfig
from neuromanip.nets.rpn import RPNConfig
from neuromanip.nets.slip_mlp import SlipMLP, SlipNetConfig
from neuromanip.run_folder import Progress, RunFolder
from neuromanip.runs import atomic_write_bytes
from neuromanip.sim.grasp.hand import GraspHand, GraspHandConfig
from neuromanip.sim.grasp.objects import NEW_OBJECT, TEST_OBJECTS, TRAINING_OBJECTS
from neuromanip.sim.grasp.tactile import TactileConfig
from neuromanip.studies.grasp import figures
from neuromanip.studies.grasp.claims import ours_vs_paper_markdown, paper_results
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.data import N_TRAIN, GraspData, simulate
from neuromanip.studies.grasp.expected_reward import (
    expected_reward,
    load_reward_trials,
    paper_goals,
    save_reward_trials,
    simulate_reward_trials,
)
from neuromanip.studies.grasp.grasping import grasping
from neuromanip.studies.grasp.ground_truth import GroundTruth, ground_truth
from neuromanip.studies.grasp.hardness import (
    HardnessNetwork,
    all_curl_features,
    train_hardness,
)
from neuromanip.studies.grasp.new_object import settle_new_object
from neuromanip.studies.grasp.replay import Replay
from neuromanip.studies.grasp.replicates import run_replicates
from neuromanip.studies.grasp.shear_slip import train_shear_network
from neuromanip.studies.grasp.slip import (
    load_slip_network,
    save_slip_networks,
    train_slip_network,
)
from neuromanip.studies.grasp.slip_windows import compare_window_detectors


@dataclasses.dataclass(frozen=True)
class Components:
    """The component configurations a grasp run uses beside its study config."""

    hand: GraspHandConfig = dataclasses.field(default_factory=GraspHandConfig)
    tactile: TactileConfig = dataclasses.field(default_factory=TactileConfig)
    rpn: RPNConfig = dataclasses.field(default_factory=RPNConfig)
    slip: SlipNetConfig = dataclasses.field(default_factory=SlipNetConfig)
    hardness: CompetitiveConfig = dataclasses.field(default_factory=CompetitiveConfig)
    mjcf_path: str | Path | None = None


def config_json(config: GraspStudyConfig, parts: Components) -> dict[str, Any]:
    """The resolved configuration written to config.json."""
    return {
        "study": to_jsonable(config),
        "hand": to_jsonable(parts.hand),
        "tactile": to_jsonable(parts.tactile),
        "rpn": to_jsonable(parts.rpn),
        "slip": to_jsonable(parts.slip),
        "hardness": to_jsonable(parts.hardness),
        "mjcf": None if parts.mjcf_path is None else str(parts.mjcf_path),
        "objects": {
            "training": to_jsonable(TRAINING_OBJECTS),
            "test": to_jsonable(TEST_OBJECTS),
            "new": to_jsonable(NEW_OBJECT),
        },
    }


def _scalars(results: dict[str, Any]) -> dict[str, Any]:
    """The entries of a stage's results that are not nested (for metrics.jsonl)."""
    return {k: v for k, v in results.items() if not isinstance(v, dict)}


def _checkpoint(folder: RunFolder, stage: str) -> Path:
    return folder.file(f"checkpoints/{stage}.safetensors")


def _data_phase(
    folder: RunFolder,
    config: GraspStudyConfig,
    hand: GraspHand,
    parts: Components,
    progress: Progress,
) -> tuple[GraspData, dict[str, Any]]:
    """Stage 1: simulate (or load) the recorded data; the curls figure."""
    path = _checkpoint(folder, "data")
    if path.exists():
        data = GraspData.load(path)
    else:
        data = simulate(config, hand, progress)
        data.save(path)
        folder.metric({"stage": "data", "wall_s": data.wall_s, "sim_s": data.sim_s})

    def summary() -> dict[str, Any]:
        figures.curls(folder.figures, data, parts.tactile, config.seed)
        return data.summary()

    return data, folder.phase("data", summary)


def _hardness_phase(
    folder: RunFolder, config: GraspStudyConfig, data: GraspData, parts: Components
) -> tuple[HardnessNetwork, dict[str, Any]]:
    """Stage 2: the hardness network (loaded when finished before); Figure 3."""
    path = _checkpoint(folder, "hardness")
    if folder.has_phase("hardness") and path.exists():
        return HardnessNetwork.load(path), folder.load_phase("hardness")
    stage = train_hardness(data, config, parts.tactile, parts.hardness)
    stage.network.save(path, stage.retrained)
    figures.fig3_hardness(folder.figures, stage.figure)
    folder.metric({"stage": "hardness", **_scalars(stage.results)})
    return stage.network, folder.save_phase("hardness", stage.results)


def _slip_phase(
    folder: RunFolder, config: GraspStudyConfig, data: GraspData, parts: Components
) -> tuple[SlipMLP, dict[str, Any]]:
    """Stage 3: the slip network S(x), the window detectors and the shear rows' network;
    Figure 4 and the shear rows' figure."""
    path = _checkpoint(folder, "slip")
    if folder.has_phase("slip") and path.exists():
        return load_slip_network(path, parts.slip.init_range), folder.load_phase("slip")
    paper = train_slip_network(data, config, parts.hand, parts.tactile, parts.slip)
    windows = compare_window_detectors(data, config, parts.hand, parts.tactile, parts.slip)
    shear = train_shear_network(data, config, parts.hand, parts.tactile, parts.slip)
    networks = {
        "sdn": paper.network,
        "window": windows.binary,
        "raw": windows.raw,
        "shear": shear.network,
    }
    save_slip_networks(path, networks, parts.slip.hidden)
    figures.fig4_slip_training(folder.figures, paper.histories, config.slip_hidden_sweep)
    results = {**paper.results, **windows.results, **shear.results}
    figures.shear_rows(folder.figures, results, parts.tactile)
    folder.metric({"stage": "slip", **_scalars(results)})
    return paper.network, folder.save_phase("slip", results)


def _new_object_phase(
    folder: RunFolder,
    config: GraspStudyConfig,
    data: GraspData,
    network: HardnessNetwork,
    hand: GraspHand,
    parts: Components,
) -> dict[str, Any]:
    """Stage 2b: the new object's curls, one at a time, until its neuron settles."""

    def compute() -> dict[str, Any]:
        x_all = all_curl_features(data, parts.tactile, config.seed)
        x_train = x_all[data.curls.object_index < N_TRAIN]
        found = settle_new_object(
            network.layer, x_train, hand, parts.tactile, config, parts.hardness
        )
        folder.metric({"stage": "new_object", **_scalars(found)})
        return found

    return folder.phase("new_object", compute)


def _expected_reward_phase(
    folder: RunFolder,
    config: GraspStudyConfig,
    hand: GraspHand,
    parts: Components,
    nets: tuple[HardnessNetwork, SlipMLP, GroundTruth],
    progress: Progress,
) -> dict[str, Any]:
    """Stage 4a: the expected r of every (class, action) from fresh trials (kept in
    ``checkpoints/reward_trials.safetensors``), the paper's optimum and the grip scans."""
    network, sdn, truth = nets

    def compute() -> dict[str, Any]:
        path = _checkpoint(folder, "reward_trials")
        if path.exists():
            bank = load_reward_trials(path)
        else:
            bank = simulate_reward_trials(config, hand, progress)
            save_reward_trials(path, bank)
        found = expected_reward(
            bank, sdn, parts.hand, parts.tactile, network.object_class, truth.optimal, config
        )
        folder.metric({"stage": "expected_reward", **_scalars(found)})
        return found

    return folder.phase("expected_reward", compute)


def _grasping_phase(
    folder: RunFolder,
    config: GraspStudyConfig,
    parts: Components,
    replay_inputs: tuple[GraspData, HardnessNetwork, SlipMLP, GroundTruth],
    paper: dict[str, Any],
) -> dict[str, Any]:
    """Stage 4b: the learning loops on the replayed trials; Figure 7 and the learners
    (``paper``: the expected-reward stage's results)."""
    data, hardness, sdn, truth = replay_inputs

    def compute() -> dict[str, Any]:
        goals = paper_goals(paper, hardness.n_classes)
        replay = Replay.record(data, hardness, sdn, truth, parts.tactile, config.seed, goals)
        prototypes = hardness.layer.weight.numpy()
        costs = (
            paper["grip_cost_for_strict_optimum"],
            paper["vision_grip_cost_for_strict_optimum"],
        )
        stage = grasping(replay, config, parts.rpn, prototypes, folder.metric, costs)
        figures.fig7_rpn_weights(folder.figures, stage.fig7, truth.optimal)
        figures.learners(folder.figures, stage.curves, config.rpn_iterations)
        return stage.results

    return folder.phase("grasping", compute)


def _quiet(message: str) -> None:
    """The default progress sink: nothing."""


def run(
    config: GraspStudyConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: Progress | None = None,
    force: bool = False,
    hand: GraspHandConfig | None = None,
    tactile: TactileConfig | None = None,
    rpn: RPNConfig | None = None,
    slip: SlipNetConfig | None = None,
    hardness: CompetitiveConfig | None = None,
    mjcf_path: str | Path | None = None,
) -> dict[str, Any]:
    """Run (or resume) the grasp study into ``out``; returns the results as written.

    The component configurations default to their paper values; ``mjcf_path`` replaces
    the generated hand (it keeps the names of assets/grasp_hand.xml).
    """
    say = progress or _quiet
    parts = Components(
        hand=hand or GraspHandConfig(),
        tactile=tactile or TactileConfig(),
        rpn=rpn or RPNConfig(),
        slip=slip or SlipNetConfig(),
        hardness=hardness or CompetitiveConfig(),
        mjcf_path=mjcf_path,
    )
    torch.set_num_threads(config.torch_threads)
    start = time.perf_counter()
    grasp_hand = GraspHand(parts.hand, parts.tactile, mjcf_path=mjcf_path)  # checks the MJCF
    folder = RunFolder(
        out, config_json(config, parts), resume=resume, force=force, what="grasp run"
    )
    if folder.finished:
        say("finished before: its results are reused")
        return folder.results()
    say("data")
    data, results = _data_phase(folder, config, grasp_hand, parts, say)
    say("hardness network")
    network, found = _hardness_phase(folder, config, data, parts)
    results.update(found)
    say("new object: curls until its neuron settles")
    results.update(_new_object_phase(folder, config, data, network, grasp_hand, parts))
    say("slip network")
    sdn, found = _slip_phase(folder, config, data, parts)
    results.update(found)
    say("ground truth")
    truth = ground_truth(
        data.trials,
        network.object_class,
        network.n_classes,
        parts.hand,
        config.success_rate_required,
    )
    results.update(folder.phase("ground_truth", lambda: truth.results))
    say("expected reward of every action (the paper's optimum)")
    paper = _expected_reward_phase(folder, config, grasp_hand, parts, (network, sdn, truth), say)
    results.update(paper)
    say("grasping action network")
    results.update(_grasping_phase(folder, config, parts, (data, network, sdn, truth), paper))
    if config.seeds > 1:
        components = {f.name: getattr(parts, f.name) for f in dataclasses.fields(parts)}
        main = dict(results)
        results.update(
            folder.phase(
                "replicates",
                lambda: run_replicates(run, config, folder.path, main, components, say),
            )
        )
    results.update(paper_results())
    results["wall_s"] = time.perf_counter() - start
    written = folder.write_results(results)
    atomic_write_bytes(folder.file("ours_vs_paper.md"), ours_vs_paper_markdown(written).encode())
    return written
