"""Reaching study II (Feldotto et al. 2022, sections 4–5): activation analysis and pruning
by merging neurons, iterated with retraining, plus removing whole layers (beyond the paper).

Procedure (``neuromanip reach prune``):

1. Train M networks to validation (``ReachTraining`` in ``DIR/train``; a finished run
   there is reused, an interrupted one resumed).
2. For every network that passed (all networks with ``include_unvalidated``) and each of
   ``steps`` reduction steps: roll out ``sample_episodes`` greedy episodes of the current
   network (paper: m = 300), prune it (layer-wise Eq. 2 → average-linkage tree → τ
   segmentation → Eq. 4 merge, :func:`neuromanip.analysis.prune_member`), measure its
   accuracy before retraining on 300 fresh goals (``accuracy_after_reduction``), then
   retrain it until it passes the validation test again (``episodes_to_revalidate``).
3. Layer removal (the seed's future work): fold the hidden layer whose linear stand-in
   changes the outputs least into its successor (:func:`neuromanip.analysis.fold_layer`),
   retrain, and repeat while the network still passes; ``layers_removed`` counts the
   layers that could go.
4. Optionally (``sweep_tau``) one reduction step per τ ∈ {0, 0.05, …, 0.4} on the same
   trained networks (Figure 4A), and always the Figure 2/3 analysis of random (Xavier),
   trained and pruned networks on ``analysis_episodes`` episodes (paper: m = 500).

Retraining (:mod:`~neuromanip.studies.prune.retrain`) and the cluster threshold
(:mod:`~neuromanip.studies.prune.merge`) document the choices the seed leaves open.
Measured: τ = 0 removes only silent neurons and leaves the successes unchanged, so it
needs retraining exactly when the network before the reduction already misses 279 on
these fixed goals (the two 48-wide networks passed their training validation but score
275 and 265 here, and retrained for 448 and 1,600 episodes); on a trained 3-joint,
48-wide network at τ = 0.2 the ``"linkage"`` criterion keeps 156 instead of 170 hidden
neurons, accuracy before retraining 4 % instead of 40 %. The accuracy before and after
a reduction is measured on one fixed set of 300 goals per network (goal stream 3, unused
by training), so the two are paired; it is the validation test (pass at ≥ 279).

Seeds: every random choice derives from ``DQNConfig.seed``, the network id and a purpose
code via ``numpy.random.SeedSequence`` (:mod:`~neuromanip.studies.prune.seeds`), so a
rerun reproduces it.

Run folder ``DIR``::

    study.json                resolved ArmConfig, DQNConfig, PruneConfig (resume checks it)
    train/                    the initial ReachTraining run folder (M networks)
    steps/<job>_reduced.json  reduction record of a job, written before its retraining
    steps/<job>_reduced.safetensors  the reduced weights (policy file)
    retrain/<job>/            the job's retraining run folder (resumable)
    steps/<job>.json          the finished job (reduction + retraining); reused on resume
    steps/<job>.safetensors   the network the job ends with (policy file)
    results.json, figures/    headline numbers and Figures 2, 3, 4 (PNG + SVG)

with jobs ``net{m}_step{k}`` (reduction steps), ``sweep_tau{τ}_net{m}`` and
``net{m}_fold{j}`` (layer removal). Each file is written atomically once its part is done,
so a rerun with ``resume`` reuses every finished part and continues an interrupted
retraining from its last checkpoint.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import torch

from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.dqn import DQNConfig
from neuromanip.rl.policy import load_network
from neuromanip.run_folder import Progress, RunFolder
from neuromanip.runs import atomic_write_json, to_jsonable
from neuromanip.sim.arm_config import ArmConfig
from neuromanip.studies.prune import figures as prune_figures
from neuromanip.studies.prune.analysis import distance_analysis
from neuromanip.studies.prune.config import DEFAULT_NETWORKS, N_JOINTS, PruneConfig
from neuromanip.studies.prune.folding import remove_layers
from neuromanip.studies.prune.merge import reduction_steps
from neuromanip.studies.prune.retrain import Workspace
from neuromanip.studies.prune.summary import study_results
from neuromanip.studies.prune.sweep import tau_sweep
from neuromanip.studies.reach.training import adopt_training, adoption_problem

STUDY_FILE = "study.json"


class PruneStudy:
    """Drives the pruning study of one run folder (module docstring)."""

    def __init__(
        self,
        arm: ArmConfig,
        dqn: DQNConfig,
        prune: PruneConfig,
        out_dir: str | Path,
        *,
        resume: bool = False,
        checkpoint_every_s: float = 30.0,
        trained: str | Path | None = None,
        log: Progress | None = None,
        force: bool = False,
    ) -> None:
        """``trained``: a finished ``ReachTraining`` folder of the same arm and DQN
        configuration whose networks this study adopts instead of training its own;
        ``force`` starts a study in a folder that holds one afresh."""
        self.arm = arm
        self.dqn = dqn
        self.prune = prune
        self.out = Path(out_dir)
        self.ws = Workspace(arm, dqn, prune, self.out, checkpoint_every_s)
        if log is not None:
            self.ws.log = log
        adopt = trained is not None and not (self.out / "train" / "results.json").exists()
        if adopt:  # refused before anything is written
            problem = adoption_problem(Path(str(trained)), arm, dqn)
            if problem is not None:
                raise UserError(f"--trained: {problem}")
        self.folder = self._claim(resume, force)
        # Only after the study has claimed its folder (study.json): a folder holding
        # anything else is refused by _claim.
        if adopt:
            adopt_training(Path(str(trained)), self.out / "train", arm, dqn)

    @property
    def trainings_run(self) -> int:
        """Training runs started by this object (initial training and retrainings); a
        rerun that reuses every finished part starts none."""
        return self.ws.trainings_run

    # -- run folder -----------------------------------------------------------------------
    @property
    def config_json(self) -> dict[str, Any]:
        """The resolved configuration as written to study.json."""
        return {
            "arm": to_jsonable(self.arm),
            "dqn": to_jsonable(self.dqn),
            "prune": to_jsonable(self.prune),
        }

    def _claim(self, resume: bool, force: bool) -> RunFolder:
        if not (self.out / STUDY_FILE).exists() and self.out.is_dir() and any(self.out.iterdir()):
            raise UserError(
                f"--out: {str(self.out)!r} is not empty and holds no pruning study; "
                "choose an empty or new folder"
            )
        if resume:
            self._allow_added_sweep()
        return RunFolder(
            self.out,
            {"arm": self.arm, "dqn": self.dqn, "prune": self.prune},  # defaults known
            resume=resume,
            force=force,
            what="pruning study",
            config_name=STUDY_FILE,
        )

    def _allow_added_sweep(self) -> None:
        """Let ``--resume --sweep-tau`` add the τ sweep to an existing study.

        The sweep only adds jobs (``sweep_tau…`` files) on the same trained networks and
        changes no other part, so a study.json that differs from this configuration in
        nothing but ``sweep_tau`` / ``sweep_taus`` is updated to it (atomically) before
        the usual same-options check; any other difference is still refused.
        """
        config_file = self.out / STUDY_FILE
        if not config_file.exists():
            return
        try:
            saved = json.loads(config_file.read_text())
        except (OSError, json.JSONDecodeError):
            return  # RunFolder reports the unreadable file
        wanted = json.loads(json.dumps(to_jsonable(self.config_json), sort_keys=True))
        if not isinstance(saved, dict) or not isinstance(saved.get("prune"), dict):
            return
        additive = ("sweep_tau", "sweep_taus")
        strip = {k: v for k, v in saved["prune"].items() if k not in additive}
        if {**saved, "prune": strip} == {
            **wanted,
            "prune": {k: v for k, v in wanted["prune"].items() if k not in additive},
        } and saved != wanted:
            atomic_write_json(config_file, self.config_json)

    @property
    def steps_dir(self) -> Path:
        """Folder of the per-job records and networks."""
        return self.ws.steps_dir

    def evaluate(self, net: MLPEnsemble, m: int) -> tuple[int, float]:
        """Validation test of a one-member network on network m's fixed 300 goals:
        (successes, mean final reward)."""
        return self.ws.evaluate(net, m)

    # -- the study ------------------------------------------------------------------------
    def run(self, *, figures: bool = True) -> dict[str, Any]:
        """Run every part not yet finished; write results.json (and the figures unless
        ``figures`` is False); return the results."""
        ws = self.ws
        torch.set_num_threads(self.dqn.torch_threads)
        start = time.perf_counter()
        ws.log(f"training {self.dqn.networks} network(s) in {self.out / 'train'}")
        trained = ws.train(self.out / "train", self.dqn, None)
        nets = [
            load_network(self.out / "train" / "policies" / f"net{m}.safetensors")[0]
            for m in range(self.dqn.networks)
        ]
        validated = [bool(v) for v in trained["passed"]]  # training's rule (confirmed)
        chosen = [
            m for m in range(self.dqn.networks) if validated[m] or self.prune.include_unvalidated
        ]
        per_step, final = reduction_steps(ws, chosen, nets)
        sweep = tau_sweep(ws, chosen, nets, per_step[0]) if self.prune.sweep_tau else []
        layers = remove_layers(ws, chosen, final, per_step[-1])
        analysis = distance_analysis(ws, chosen, nets, final)
        initial_successes = [ws.evaluate(nets[m], m)[0] for m in chosen]
        results = study_results(
            ws, trained, chosen, validated, initial_successes, per_step, sweep, layers
        )
        results.update(analysis["summary"])
        results["wall_s"] = time.perf_counter() - start
        results["trainings_run"] = ws.trainings_run
        written = self.folder.write_results(results)
        if figures:
            prune_figures.draw_all(analysis, written, self.folder.figures)
        return written


def run(
    config: PruneConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: Progress | None = None,
    arm: ArmConfig | None = None,
    dqn: DQNConfig | None = None,
    trained: str | Path | None = None,
    checkpoint_every_s: float = 30.0,
    force: bool = False,
    figures: bool = True,
) -> dict[str, Any]:
    """Train (or adopt, with ``trained``) the networks of ``arm`` and ``dqn`` and prune
    them with ``config`` in ``out``; write and return the results.

    Without ``arm``/``dqn``: the 3-joint arm and two width-48 networks (the command's
    defaults); ``networks_at_scale(scale)`` gives the networks of a ``reproduce`` scale.
    """
    study = PruneStudy(
        arm if arm is not None else ArmConfig(n_joints=N_JOINTS),
        dqn if dqn is not None else DQNConfig(networks=DEFAULT_NETWORKS),
        config,
        out,
        resume=resume,
        checkpoint_every_s=checkpoint_every_s,
        trained=trained,
        log=progress,
        force=force,
    )
    return study.run(figures=figures)
