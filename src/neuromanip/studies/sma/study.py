"""SMA hand study (seed 002, sections 2–6, Figures 8–12): the two-duty PWM controller with
a generalised network, retuned online; Fig. 11 at several ambient temperatures; the 15 → 35
C ambient drift; PID and plain-MLP baselines; SVD complexity reduction.

Run folder layout::

    config.json            resolved SMAStudyConfig, PWMConfig, PIDConfig, HandConfig
    phases/<name>.json     each finished phase's numbers (a resumed run skips these phases)
    checkpoints/<name>.safetensors  controller networks after each phase (safetensors)
    results.json           headline numbers (flat keys, paper_* next to ours)
    figures/fig8_9_step_responses, fig11, ambient_scenario, reduction_curve (.png, .svg)

Protocol (values the seed fixes are marked *seed*):

* Fig. 11 trial: from rest (wires off for ``rest_s``), the reference steps through 10, 20, …,
  90 deg (*seed*), each held ``step_s``; the measured angle of a step is the angle at its
  end. ``fig11_trials`` = 10 such trials one after another (*seed*: "the measurement is
  carried out in 10 times"), each from rest, the networks learning on, on ``fig11_hands``
  hand(s) with 8 driven joints each: every (min, max) is over 10 × 8 measurements per hand.
  (Ten identical simulated hands side by side would give ten identical trials.)
* Training (``training.py``): ``train_trials`` staircases at 20 C on ``train_hands``
  hands, from the controller's physical prior. The networks keep learning in every later
  phase (the seed retunes continuously), except the SVD phase, which freezes the reduced
  networks.
* Fig. 11 table (``fig11.py``): for each ambient of ``fig11_ambients_c`` (in that order,
  like a warming room), retune with staircases until one has every step of every joint
  within ±1 deg (at most ``retune_max_trials``), then measure 10 trials.
* Drift (``drift.py``): ``drift_trials`` staircases while the ambient rises linearly from
  15 to 35 C.
* Step (``drift.py``): one staircase at 20 C, then the ambient jumps to 30 C (a 10 C
  step); moves per joint until a staircase is within ±1 deg everywhere (at most
  ``step_max_trials``).
* Baselines (``baselines.py``): PID on duty and the plain-MLP PWM controller (trained like
  ours) through the same drift and step scenarios.
* SVD (``reduction.py``): the trained timing network reduced at each threshold of
  ``svd_thresholds``, frozen, one staircase at 20 C each.
* Ablations (``ablations.py``): the physical prior off, the observer off, the edge network
  off, the seed's multi-layer timing network, the timed scheme, each trained at 20 C, Fig.
  11 at 20 C and the drift, beside the full controller on the same protocol.
* Sensors (``sensors.py``): Fig. 11 at 20 C through exact, noisy and noisy delayed
  angles with one setting (``NOISY_SENSOR``, the onset lag derived), and fixed onset lags
  beside the derived one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from neuromanip.control.baselines import PIDConfig
from neuromanip.control.pwm.config import MOVE_KINDS, PWMConfig
from neuromanip.run_folder import Progress, RunFolder
from neuromanip.sim.sma.hand import HandConfig
from neuromanip.studies.sma.ablations import ablations, flat_ablation_keys
from neuromanip.studies.sma.baselines import baselines
from neuromanip.studies.sma.bench import CHECKPOINT_KIND as CHECKPOINT_KIND
from neuromanip.studies.sma.bench import Bench
from neuromanip.studies.sma.claims import PAPER
from neuromanip.studies.sma.claims import PAPER_FIG11 as PAPER_FIG11
from neuromanip.studies.sma.config import SMAStudyConfig
from neuromanip.studies.sma.drift import drift, step
from neuromanip.studies.sma.fig11 import fig11
from neuromanip.studies.sma.figures import draw_figures
from neuromanip.studies.sma.reduction import svd
from neuromanip.studies.sma.sensors import flat_sensor_keys, sensors
from neuromanip.studies.sma.step_response import step_response
from neuromanip.studies.sma.training import train


def _phase_runner(
    folder: RunFolder, progress: Progress
) -> Callable[[str, Callable[[], dict[str, Any]]], dict[str, Any]]:
    """Runs phase ``name`` once (its wall time added), or reuses it from the folder."""

    def phase(name: str, compute: Callable[[], dict[str, Any]]) -> dict[str, Any]:
        if folder.has_phase(name):
            progress(f"{name}: done before, reused")
            return folder.load_phase(name)
        start = time.perf_counter()
        progress(f"{name}: running")
        result = compute()
        result["wall_s"] = time.perf_counter() - start
        progress(f"{name}: {result['wall_s']:.0f} s")
        return folder.save_phase(name, result)

    return phase


def run(
    config: SMAStudyConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: Progress | None = None,
    force: bool = False,
    pwm: PWMConfig | None = None,
    pid: PIDConfig | None = None,
    hand: HandConfig | None = None,
) -> dict[str, Any]:
    """Run (or resume) the SMA study into ``out``: every phase, results.json and the
    figures; returns the results as written. ``pwm`` (default: ``PWMConfig`` with the
    study's seed), ``pid`` and ``hand`` configure the controller, the PID baseline and
    the simulated hand; they are part of the run's configuration."""
    torch.set_num_threads(1)
    wall = time.perf_counter()
    pwm = pwm if pwm is not None else PWMConfig(seed=config.seed)
    pid = pid if pid is not None else PIDConfig()
    hand = hand if hand is not None else HandConfig()
    folder = RunFolder(
        out, {"study": config, "pwm": pwm, "pid": pid, "hand": hand}, resume=resume, force=force
    )
    bench = Bench(config, pwm, pid, hand, folder.path)
    phase = _phase_runner(folder, progress or (lambda _message: None))
    batch = config.train_hands

    trained = phase("train", lambda: train(bench, "generalised", "train"))
    table = phase("fig11", lambda: fig11(bench))
    comparison: dict[str, Any] = {
        "generalised_pwm": {
            "drift": phase(
                "drift", lambda: drift(bench, bench.load_controller("train", batch=batch))
            ),
            "step": phase("step", lambda: step(bench, bench.load_controller("train", batch=batch))),
        }
    }
    if config.baselines:
        comparison |= baselines(bench, phase)
    levels = phase("svd", lambda: svd(bench))
    demo = phase("step_response", lambda: step_response(bench))
    ablated = phase("ablations", lambda: ablations(bench)) if config.ablations else {}
    sensed = phase("sensors", lambda: sensors(bench)) if config.sensors else {}
    results = _results(config, pwm, trained, table, comparison, levels)
    results |= _every_staircase(table, comparison["generalised_pwm"])
    results |= flat_ablation_keys(ablated) | flat_sensor_keys(sensed)
    if ablated:
        results["ablations"] = {k: v for k, v in ablated.items() if isinstance(v, dict)}
    if sensed:
        results["sensors"] = {k: v for k, v in sensed.items() if isinstance(v, dict)}
    results["wall_s_this_session"] = time.perf_counter() - wall
    written = folder.write_results(results)
    draw_figures(folder.figures, table, comparison, levels, demo, ablated)
    return written


def _results(
    cfg: SMAStudyConfig,
    pwm: PWMConfig,
    train: dict[str, Any],
    fig11: dict[str, Any],
    comparison: dict[str, Any],
    svd: dict[str, Any],
) -> dict[str, Any]:
    """The headline numbers (flat keys, the paper's beside ours) from the phases."""
    table = fig11["fig11_table"]
    gen = comparison["generalised_pwm"]
    results: dict[str, Any] = {
        "fig11_table": table,
        **PAPER,
        "fig11_trials": cfg.fig11_trials,
        "max_abs_error_deg": max(r["max_abs_error_deg"] for r in table),
        "within_1deg_every_trial": all(r["max_abs_error_deg"] <= cfg.band_deg for r in table),
        "fig11_retune": fig11["retune"],
        "retune_moves_after_step": gen["step"]["retune_moves_after_step"],
        "retune_trials_after_step": gen["step"]["retune_trials_after_step"],
        "drift_max_abs_error_deg_after_first_trial": gen["drift"]["after_first_trial"][
            "max_abs_error_deg"
        ],
        "drift_within_1deg_fraction": gen["drift"]["overall"]["within_band_fraction"],
        "train_max_abs_error_deg_per_trial": train["max_abs_error_deg_per_trial"],
        "timing_network_parameters": train["timing_parameters"],
        "edge_network_parameters": train["edge_parameters"],
        "move_kinds": list(MOVE_KINDS),
        "svd_levels": svd["svd_levels"],
        "svd_complexity_full": svd["complexity_full"],
        "svd_output_unit": _output_unit(pwm),
        "comparison": {name: _comparison_row(block) for name, block in comparison.items()},
    }
    if "mlp_pwm" in comparison:
        results["mlp_timing_parameters"] = comparison["mlp_pwm"]["train"]["timing_parameters"]
    return results


def _output_unit(pwm: PWMConfig) -> str:
    """What the timing network's outputs are (the SVD curve's error unit)."""
    if pwm.move_scheme == "onset":
        return "the rest of a move after its onset at the approach drive (s)"
    if pwm.normalise_by_drive:
        return "pulse length x net drive (duty s); PWMConfig.normalise_by_drive"
    return "pulse length (s)"


def _every_staircase(fig11: dict[str, Any], ours: dict[str, Any]) -> dict[str, Any]:
    """Signed worst errors of every staircase our controller ran at a fixed ambient (the
    retuning at each Fig. 11 ambient from its first staircase, the Fig. 11 trials) and of
    the first staircase after the 10 C step, against the paper's band (Fig. 11's min and
    max error: -5, +3 deg)."""
    lows = [r["min_deg"] - r["desired_deg"] for r in fig11["fig11_table"]]
    highs = [r["max_deg"] - r["desired_deg"] for r in fig11["fig11_table"]]
    for block in fig11["retune"].values():
        lows.extend(block.get("min_error_deg_per_trial", []))
        highs.extend(block.get("max_error_deg_per_trial", []))
    first = ours["step"].get("first_after", {})
    if first:
        lows.append(first["min_error_deg"])
        highs.append(first["max_error_deg"])
    low, high = min(lows), max(highs)
    return {
        "worst_error_deg_after_ambient_step": first.get("max_abs_error_deg"),
        "min_error_deg_after_ambient_step": first.get("min_error_deg"),
        "max_error_deg_after_ambient_step": first.get("max_error_deg"),
        "min_error_deg_every_staircase": low,
        "max_error_deg_every_staircase": high,
        "within_paper_band_every_staircase": bool(
            low >= PAPER["paper_min_error_deg"] and high <= PAPER["paper_max_error_deg"]
        ),
    }


def _comparison_row(block: dict[str, Any]) -> dict[str, Any]:
    """One controller's drift and step numbers for the comparison table."""
    overall = block["drift"]["overall"]
    return {
        "drift_max_abs_error_deg": overall["max_abs_error_deg"],
        "drift_rms_error_deg": overall["rms_error_deg"],
        "drift_within_1deg_fraction": overall["within_band_fraction"],
        "settling_s_mean": overall["settling_s_mean"],
        "unsettled_fraction": overall["unsettled_fraction"],
        "energy_j_per_step_per_hand": overall["energy_j_per_step_per_hand"],
        "retune_moves_after_step": block["step"]["retune_moves_after_step"],
        "step_max_abs_error_deg_per_trial": block["step"]["max_abs_error_deg_per_trial_after"],
    }
