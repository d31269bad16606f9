"""The grasp study's configuration (Matsuoka 1995) and its three scales.

Light on purpose: it imports no torch, MuJoCo or matplotlib, so the command line can
read it without loading the study.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from neuromanip.config import Knobs, knob
from neuromanip.errors import UserError


@dataclasses.dataclass(frozen=True)
class GraspStudyConfig(Knobs):
    """Scale and constants of the grasp study; the defaults are the quick scale."""

    seed: int = knob(
        0, "master seed of the study (placements, noise, initial weights)", range=(0, 2**31 - 1)
    )
    curl_repeats: int = knob(3, "curling experiments per training and test object", range=(1, 1000))
    grasp_repeats: int = knob(3, "grasp trials per object and action (placements)", range=(1, 1000))
    new_object_experiments: int = knob(
        10, "curls of the new object (seed: about 10)", range=(1, 1000)
    )
    slip_hidden_sweep: tuple[int, ...] = knob(
        (3, 6, 9), "hidden widths of the Figure 4 sweep", range=(1, 10**4)
    )
    slip_seeds: int = knob(3, "initialisations per slip-network sweep cell", range=(1, 100))
    slip_max_epochs: int = knob(
        4000, "back-propagation epochs at most per slip run", range=(1, 10**7)
    )
    raw_epochs: int = knob(1500, "Adam epochs of the raw-reading slip detector", range=(1, 10**6))
    rpn_runs: int = knob(
        30, "independent seeded learning runs per hardness class", range=(1, 10**5)
    )
    rpn_iterations: int = knob(15, "grasp iterations per class (seed: 15)", range=(1, 10**5))
    rpn_sweep_eta: tuple[float, ...] = knob(
        (0.1, 1.0, 5.0), "learning rates of the RPN sweep", range=(0.0, 1000.0)
    )
    rpn_sweep_beta: tuple[float, ...] = knob(
        (0.1, 1.0, 5.0), "damping constants of the sweep", range=(0.0, 1000.0)
    )
    learner_iterations: int = knob(
        40, "iterations per class when counting to 97.5%", range=(1, 10**5)
    )
    success_rate_required: float = knob(
        0.95,
        "success rate an action needs over a class's trials to count as good (0-1)",
        range=(0.0, 1.0),
    )
    grip_cost: float = knob(
        0.5,
        "beyond the paper: lambda of r = -2 S + 1 - lambda * mean finger reading / 127",
        range=(0.0, 10.0),
    )
    expected_reward_trials: int = knob(
        10,
        "fresh grasp trials per training object and action estimating each action's "
        "expected r, which defines the paper's optimum",
        range=(2, 10**5),
    )
    tune_selector: bool = knob(
        True,
        "choose the stochastic action selector (proportional or boltzmann) on the tuning "
        "runs; false: use RPNConfig.selector",
    )
    grip_cost_scan: tuple[float, ...] = knob(
        (0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0),
        "beyond the paper: the lambdas of r - lambda * grip reading / 127 whose expected "
        "values are ranked to find a reward that singles out the least-force grasp",
        range=(0.0, 100.0),
    )
    new_object_max_experiments: int = knob(
        20,
        "curls of the new object at most while its neuron settles (each followed by the "
        "500-epoch retraining)",
        range=(2, 1000),
    )
    new_object_settle_fraction: float = knob(
        0.05,
        "the new neuron has settled when each further curl moves it less than this "
        "fraction of the trained neurons' spacing",
        range=(1e-6, 1.0),
    )
    new_object_settle_patience: int = knob(
        2, "further curls that must each move the new neuron less", range=(1, 100)
    )
    seeds: int = knob(
        1,
        "master seeds the headline rows are averaged over, with their 95 % interval: the "
        "run itself and seeds - 1 replicates at seed + 1, ... (studies/grasp/replicates.py)",
        range=(1, 100),
    )
    torch_threads: int = knob(1, "torch intra-op threads", range=(1, 256))

    def check(self) -> None:
        """The sweeps and the scan need a value each; the settling needs room for its patience."""
        if not self.slip_hidden_sweep:
            raise UserError("GraspStudyConfig: slip_hidden_sweep=() needs at least one width")
        if not self.rpn_sweep_eta or not self.rpn_sweep_beta:
            raise UserError("GraspStudyConfig: the RPN sweep needs at least one eta and one beta")
        if not self.grip_cost_scan:
            raise UserError("GraspStudyConfig: grip_cost_scan=() needs at least one lambda")
        if self.new_object_settle_patience >= self.new_object_max_experiments:
            raise UserError(
                f"GraspStudyConfig: new_object_settle_patience={self.new_object_settle_patience}"
                f" must be below new_object_max_experiments={self.new_object_max_experiments}"
            )

    @classmethod
    def smoke(cls, **overrides: Any) -> GraspStudyConfig:
        """Seconds-long run through every code path (tests, smoke checks); not a result."""
        base: dict[str, Any] = {
            "curl_repeats": 1,
            "grasp_repeats": 1,
            "slip_hidden_sweep": (6,),
            "slip_seeds": 1,
            "slip_max_epochs": 200,
            "raw_epochs": 50,
            "rpn_runs": 2,
            "rpn_sweep_eta": (1.0,),
            "rpn_sweep_beta": (1.0,),
            "learner_iterations": 15,
            "expected_reward_trials": 2,
            "new_object_max_experiments": 6,
        }
        return cls(**{**base, **overrides})

    @classmethod
    def quick(cls, **overrides: Any) -> GraspStudyConfig:
        """The quick scale (the defaults): a few minutes on one core."""
        return cls(**overrides)

    @classmethod
    def paper(cls, **overrides: Any) -> GraspStudyConfig:
        """The paper's scale: more repeats, runs and epochs (about 10–20 min on one core)."""
        base: dict[str, Any] = {
            "curl_repeats": 10,
            "grasp_repeats": 10,
            "slip_hidden_sweep": (2, 4, 6, 8, 10),
            "slip_seeds": 5,
            "slip_max_epochs": 20000,
            "raw_epochs": 3000,
            "rpn_runs": 200,
            "expected_reward_trials": 40,
            "new_object_max_experiments": 30,
            "seeds": 5,
        }
        return cls(**{**base, **overrides})
