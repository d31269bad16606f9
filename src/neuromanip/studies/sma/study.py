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
* Training: ``train_trials`` staircases at 20 C on ``train_hands`` hands, from the
  controller's physical prior. The networks keep learning in every later phase (the seed
  retunes continuously), except the SVD phase, which freezes the reduced networks.
* Fig. 11 table: for each ambient of ``fig11_ambients_c`` (in that order, like a warming
  room), retune with staircases until one has every step of every joint within ±1 deg (at
  most ``retune_max_trials``), then measure 10 trials.
* Drift: ``drift_trials`` staircases while the ambient rises linearly from 15 to 35 C.
* Step: one staircase at 20 C, then the ambient jumps to 30 C (a 10 C step); moves per
  joint until a staircase is within ±1 deg everywhere (at most ``step_max_trials``).
* Baselines: PID on duty and the plain-MLP PWM controller (trained like ours) through the
  same drift and step scenarios.
* SVD: the trained timing network reduced at each threshold of ``svd_thresholds``,
  frozen, one staircase at 20 C each.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from neuromanip.config import check_range, knob
from neuromanip.control.baselines import PIDConfig, PIDController
from neuromanip.control.pwm import (
    DEG,
    MOVE_KINDS,
    Controller,
    PWMConfig,
    PWMController,
    SegmentResult,
    parameter_count,
    run_control,
    staircase,
)
from neuromanip.control.svd_reduction import network_complexity, reduce_network
from neuromanip.errors import UserError
from neuromanip.figures import new_figure, save_figure
from neuromanip.nets.generalised import GeneralisedNetwork
from neuromanip.runs import (
    atomic_write_json,
    load_checkpoint,
    save_checkpoint,
    to_jsonable,
)
from neuromanip.sim.sma.hand import HandConfig, SMAHand

CHECKPOINT_KIND = "sma-pwm-controller"
DESIRED_DEG: tuple[int, ...] = tuple(range(10, 100, 10))  # seed, Fig. 11
#: Fig. 11 of the seed: minimum and maximum measured angle over 10 trials (deg).
PAPER_FIG11: tuple[tuple[int, int, int], ...] = (
    (10, 5, 11),
    (20, 18, 23),
    (30, 27, 30),
    (40, 38, 41),
    (50, 47, 52),
    (60, 57, 63),
    (70, 69, 73),
    (80, 76, 81),
    (90, 89, 92),
)
PAPER_TRIALS = 10  # seed: "The measurement is carried out in 10 times"


@dataclasses.dataclass(frozen=True)
class SMAStudyConfig:
    """Scale and protocol of the SMA study (defaults: the quick scale, a few minutes)."""

    step_s: float = knob(4.0, "time each reference of a staircase is held (s)")
    rest_s: float = knob(8.0, "rest (wires off) before each staircase (s)")
    train_hands: int = knob(2, "hands trained side by side, sharing the networks")
    train_trials: int = knob(10, "staircases at 20 C to train from the prior")
    fig11_trials: int = knob(
        10, "Fig. 11 trials per ambient, one after another, learning on (seed: 10)"
    )
    fig11_hands: int = knob(1, "hands measured side by side in each Fig. 11 trial")
    fig11_ambients_c: tuple[float, ...] = knob(
        (15.0, 25.0, 35.0), "ambient temperatures of the Fig. 11 table (C), in this order"
    )
    retune_max_trials: int = knob(6, "most staircases of retuning at each ambient")
    drift_trials: int = knob(12, "staircases of the 15 -> 35 C drift scenario")
    drift_from_c: float = knob(15.0, "ambient at the start of the drift (C)")
    drift_to_c: float = knob(35.0, "ambient at the end of the drift (C)")
    step_from_c: float = knob(20.0, "ambient before the step (C)")
    step_to_c: float = knob(30.0, "ambient after the step (C): a 10 C step")
    step_max_trials: int = knob(8, "most staircases after the ambient step")
    baselines: bool = knob(True, "run the PID and MLP baselines")
    svd_thresholds: tuple[float, ...] = knob(
        (0.0, 0.005, 0.02, 0.05, 0.1, 0.2, 0.5),
        "error thresholds of the SVD reduction of the timing network (its output: pulse "
        "length x net drive, duty s; x ~1.4 for seconds of an up move at full duty)",
    )
    band_deg: float = knob(1.0, "tolerance of 'within' and of settling (deg): the goal +-1 deg")
    seed: int = knob(0, "seed of the networks")

    def __post_init__(self) -> None:
        owner = "SMAStudyConfig"
        for name in ("fig11_ambients_c", "svd_thresholds"):  # from JSON (--set) as lists
            value = getattr(self, name)
            if isinstance(value, list | tuple):
                object.__setattr__(self, name, tuple(float(v) for v in value))
            else:
                raise UserError(f"{owner}: {name}={value!r} must be a list of numbers")
        check_range(owner, "step_s", self.step_s, 0.1, 600.0)
        check_range(owner, "rest_s", self.rest_s, 0.0, 600.0)
        for name in ("train_hands", "fig11_hands", "fig11_trials"):
            check_range(owner, name, getattr(self, name), 1, 1000)
        for name in ("train_trials", "retune_max_trials", "drift_trials", "step_max_trials"):
            check_range(owner, name, getattr(self, name), 0, 10_000)
        for name in ("drift_from_c", "drift_to_c", "step_from_c", "step_to_c"):
            check_range(owner, name, getattr(self, name), -40.0, 60.0)
        if not self.fig11_ambients_c:
            raise UserError(f"{owner}: fig11_ambients_c must name at least one temperature")
        for amb in self.fig11_ambients_c:
            check_range(owner, "fig11_ambients_c", amb, -40.0, 60.0)
        for eps in self.svd_thresholds:
            check_range(owner, "svd_thresholds", eps, 0.0, 10.0)
        check_range(owner, "band_deg", self.band_deg, 0.01, 90.0)

    @classmethod
    def smoke(cls) -> SMAStudyConfig:
        """The fast scale (<= 60 s on 2 cores): every phase, figure and table, with short
        staircases (3 s steps), two ambients, few trials; its numbers are not results."""
        return cls(
            step_s=3.0,
            rest_s=4.0,
            train_trials=4,
            fig11_ambients_c=(20.0, 35.0),
            retune_max_trials=2,
            drift_trials=3,
            step_max_trials=2,
            svd_thresholds=(0.0, 0.02, 0.1, 0.5),
        )

    @classmethod
    def full(cls) -> SMAStudyConfig:
        """The full scale: every ambient 15–35 C in 5 C steps, longer runs (~1 h)."""
        return cls(
            train_trials=15,
            fig11_ambients_c=(15.0, 20.0, 25.0, 30.0, 35.0),
            retune_max_trials=12,
            drift_trials=30,
            step_max_trials=15,
            svd_thresholds=(0.0, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0),
        )


# --------------------------------------------------------------------------- helpers
def _errors(segments: Sequence[SegmentResult]) -> np.ndarray:
    """Final errors (deg) of the staircase steps, (steps, hands, joints)."""
    return np.array([s.error_deg for s in segments if float(np.max(s.reference_rad)) > 0.0])


def _summary(segments: Sequence[SegmentResult], band_deg: float) -> dict[str, float]:
    steps = [s for s in segments if float(np.max(s.reference_rad)) > 0.0]
    err = _errors(steps)
    settle = np.array([s.settling_s for s in steps])
    energy = np.array([s.energy_j for s in steps])
    return {
        "max_abs_error_deg": float(np.abs(err).max()),
        "rms_error_deg": float(np.sqrt(np.mean(err**2))),
        "within_band_fraction": float(np.mean(np.abs(err) <= band_deg)),
        "settling_s_mean": float(np.nanmean(settle)) if np.isfinite(settle).any() else math.nan,
        "unsettled_fraction": float(np.mean(~np.isfinite(settle))),
        "energy_j_per_step_per_hand": float(energy.mean()),
    }


def _clean(value: Any) -> Any:
    """JSON-safe: NaN/inf become None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


class SMAStudy:
    """Runs the SMA study phase by phase into ``out_dir`` (see the module notes)."""

    def __init__(
        self,
        config: SMAStudyConfig | None = None,
        *,
        pwm: PWMConfig | None = None,
        pid: PIDConfig | None = None,
        hand: HandConfig | None = None,
        out_dir: str | Path,
        resume: bool = False,
    ) -> None:
        self.config = config if config is not None else SMAStudyConfig()
        self.pwm = pwm if pwm is not None else PWMConfig(seed=self.config.seed)
        self.pid = pid if pid is not None else PIDConfig()
        self.hand = hand if hand is not None else HandConfig()
        self.out = Path(out_dir)
        self.log: Callable[[str], None] = lambda _msg: None
        self._prepare(resume)

    # -------------------------------------------------------------- run folder
    @property
    def config_json(self) -> dict[str, Any]:
        """The resolved configuration as written to config.json."""
        return {
            "study": to_jsonable(self.config),
            "pwm": to_jsonable(self.pwm),
            "pid": to_jsonable(self.pid),
            "hand": to_jsonable(self.hand),
        }

    def _prepare(self, resume: bool) -> None:
        if self.out.exists() and not self.out.is_dir():
            raise UserError(f"--out: {str(self.out)!r} exists and is not a folder")
        config_file = self.out / "config.json"
        if config_file.exists():
            if not resume:
                raise UserError(
                    f"--out: {str(self.out)!r} already holds a run; pass --resume to "
                    "continue it or choose another folder (nothing was overwritten)"
                )
            try:
                saved = json.loads(config_file.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise UserError(f"--out: {str(config_file)!r} is unreadable ({exc})") from None
            if saved != json.loads(json.dumps(self.config_json)):
                raise UserError(
                    f"--resume: the options differ from the run in {str(self.out)!r}; "
                    "use the same options or another --out"
                )
            return
        self.out.mkdir(parents=True, exist_ok=True)
        atomic_write_json(config_file, self.config_json)

    def _phase(self, name: str, compute: Callable[[], dict[str, Any]]) -> dict[str, Any]:
        path = self.out / "phases" / f"{name}.json"
        if path.exists():
            self.log(f"{name}: done before, reused")
            return dict(json.loads(path.read_text()))
        start = time.perf_counter()
        self.log(f"{name}: running")
        result = compute()
        result["wall_s"] = time.perf_counter() - start
        atomic_write_json(path, _clean(result))
        self.log(f"{name}: {result['wall_s']:.0f} s")
        return dict(json.loads(path.read_text()))

    def _save_controller(self, name: str, controller: PWMController) -> None:
        save_checkpoint(
            self.out / "checkpoints" / f"{name}.safetensors",
            controller.state_dict(),
            {"config": to_jsonable(controller.config)},
            kind=CHECKPOINT_KIND,
        )

    def _load_controller(
        self, name: str, *, network: str = "generalised", batch: int
    ) -> PWMController:
        controller = self._new_pwm(batch, network=network, fit_prior=False)
        tensors, _ = load_checkpoint(
            self.out / "checkpoints" / f"{name}.safetensors", kind=CHECKPOINT_KIND
        )
        controller.load_state_dict(tensors)
        return controller

    # -------------------------------------------------------------- building blocks
    def _new_hand(self, batch: int, ambient_c: float) -> SMAHand:
        return SMAHand(self.hand, batch=batch, ambient_c=ambient_c)

    def _new_pwm(
        self, batch: int, *, network: str = "generalised", fit_prior: bool = True
    ) -> PWMController:
        cfg = dataclasses.replace(self.pwm, network=network)  # type: ignore[arg-type]
        hand = self._new_hand(1, 20.0)
        return PWMController(
            cfg,
            batch=batch,
            n_actuators=hand.n_actuators,
            limits_rad=hand.actuated_limits_rad,
            actuator_names=hand.actuator_names,
            fit_prior=fit_prior,
        )

    def _new_pid(self, batch: int) -> PIDController:
        hand = self._new_hand(1, 20.0)
        return PIDController(
            self.pid,
            batch=batch,
            n_actuators=hand.n_actuators,
            limits_rad=hand.actuated_limits_rad,
            actuator_names=hand.actuator_names,
        )

    def _with_batch(self, controller: PWMController, batch: int) -> PWMController:
        """A controller of another batch size sharing the same (learning) networks."""
        twin = self._new_pwm(batch, network=controller.config.network, fit_prior=False)
        twin.use_networks(
            timing=controller.timing_network,
            edges=controller.edge_network,
            learning=controller.learning,
        )
        return twin

    def _staircases(
        self,
        controller: Controller,
        hand: SMAHand,
        trials: int,
        ambient: float | Callable[[float], float],
        *,
        stop_when_within: bool = False,
        start_time_s: float = 0.0,
        record: bool = False,
    ) -> tuple[list[list[SegmentResult]], float, Any]:
        """Run up to ``trials`` staircases; with ``stop_when_within`` stop after the first
        one whose every step is within the band. Returns (per-trial segments, time, last
        trace)."""
        cfg = self.config
        protocol = staircase(DESIRED_DEG, step_s=cfg.step_s, rest_s=cfg.rest_s)
        out: list[list[SegmentResult]] = []
        t, trace = start_time_s, None
        for _ in range(trials):
            reset = getattr(controller, "reset", None)
            if callable(reset):
                reset()
            hand.reset(ambient_c=ambient(t) if callable(ambient) else ambient)
            trace = run_control(
                controller,
                hand,
                protocol,
                ambient,
                start_time_s=t,
                band_deg=cfg.band_deg,
                record=record,
            )
            t = trace.end_time_s
            out.append(trace.segments)
            if stop_when_within and float(np.abs(_errors(trace.segments)).max()) <= cfg.band_deg:
                break
        return out, t, trace

    # -------------------------------------------------------------- phases
    def _train(self, network: str, name: str) -> dict[str, Any]:
        cfg = self.config
        controller = self._new_pwm(cfg.train_hands, network=network)
        hand = self._new_hand(cfg.train_hands, 20.0)
        trials, _, _ = self._staircases(controller, hand, cfg.train_trials, 20.0)
        self._save_controller(name, controller)
        curve = [_summary(t, cfg.band_deg)["max_abs_error_deg"] for t in trials]
        return {
            "max_abs_error_deg_per_trial": curve,
            "final": _summary(trials[-1], cfg.band_deg) if trials else {},
            "timing_parameters": parameter_count(controller.timing_network),
            "edge_parameters": parameter_count(controller.edge_network),
        }

    def _fig11(self) -> dict[str, Any]:
        cfg = self.config
        controller = self._load_controller("train", batch=cfg.train_hands)
        rows, retune = [], {}
        for amb in cfg.fig11_ambients_c:
            hand = self._new_hand(cfg.train_hands, amb)
            tuned, _, _ = self._staircases(
                controller, hand, cfg.retune_max_trials, amb, stop_when_within=True
            )
            within = bool(tuned) and float(np.abs(_errors(tuned[-1])).max()) <= cfg.band_deg
            retune[str(amb)] = {
                "trials": len(tuned),
                "within_band": within,
                "moves_per_joint": 9 * len(tuned),
            }
            wide = self._with_batch(controller, cfg.fig11_hands)
            hands = self._new_hand(cfg.fig11_hands, amb)
            measured, _, _ = self._staircases(wide, hands, cfg.fig11_trials, amb)
            err = np.stack([_errors(t) for t in measured], axis=1)  # (9, trials, hands, joints)
            angles = err + np.array(DESIRED_DEG, dtype=np.float64)[:, None, None, None]
            for k, desired in enumerate(DESIRED_DEG):
                rows.append(
                    {
                        "ambient_c": amb,
                        "desired_deg": desired,
                        "min_deg": float(angles[k].min()),
                        "max_deg": float(angles[k].max()),
                        "max_abs_error_deg": float(np.abs(err[k]).max()),
                        "trials": cfg.fig11_trials,
                        "hands": cfg.fig11_hands,
                        "joints": int(err.shape[3]),
                    }
                )
        self._save_controller("fig11", controller)
        return {"fig11_table": rows, "retune": retune}

    def _drift(self, controller: Controller) -> dict[str, Any]:
        cfg = self.config
        duration = cfg.drift_trials * (cfg.rest_s + 9 * cfg.step_s)
        lo, hi = cfg.drift_from_c, cfg.drift_to_c

        def ambient(t: float) -> float:
            return lo + (hi - lo) * min(max(t / duration, 0.0), 1.0)

        hand = self._new_hand(controller.batch, lo)
        trials, _, _ = self._staircases(controller, hand, cfg.drift_trials, ambient)
        per_trial = [
            _summary(t, cfg.band_deg) | {"ambient_c": float(np.mean([s.ambient_c for s in t]))}
            for t in trials
        ]
        later = [s for t in trials[1:] for s in t] or [s for t in trials for s in t]
        return {
            "per_trial": per_trial,
            "overall": _summary([s for t in trials for s in t], cfg.band_deg),
            "after_first_trial": _summary(later, cfg.band_deg),
        }

    def _step(self, controller: Controller) -> dict[str, Any]:
        cfg = self.config
        hand = self._new_hand(controller.batch, cfg.step_from_c)
        before, t, _ = self._staircases(controller, hand, 1, cfg.step_from_c)
        after, _, _ = self._staircases(
            controller,
            hand,
            cfg.step_max_trials,
            cfg.step_to_c,
            stop_when_within=True,
            start_time_s=t,
        )
        within = bool(after) and float(np.abs(_errors(after[-1])).max()) <= cfg.band_deg
        curve = [_summary(tr, cfg.band_deg)["max_abs_error_deg"] for tr in after]
        return {
            "before": _summary(before[0], cfg.band_deg),
            "max_abs_error_deg_per_trial_after": curve,
            "retune_trials_after_step": len(after) if within else None,
            # every trial is 9 reference moves per joint; the within trial counts too
            "retune_moves_after_step": 9 * len(after) if within else None,
            "last": _summary(after[-1], cfg.band_deg) if after else {},
        }

    def _svd(self) -> dict[str, Any]:
        cfg = self.config
        trained = self._load_controller("train", batch=cfg.train_hands)
        net = trained.timing_network
        assert isinstance(net, GeneralisedNetwork)
        lo = torch.tensor(trained.timing_low, dtype=torch.float64)
        hi = torch.tensor(trained.timing_high, dtype=torch.float64)
        gen = torch.Generator().manual_seed(cfg.seed)
        grid = lo + (hi - lo) * torch.rand(20_000, 3, generator=gen, dtype=torch.float64)
        with torch.no_grad():
            reference = net(grid)
        levels = []
        for eps in cfg.svd_thresholds:
            reduced, report = reduce_network(net, threshold=eps)
            with torch.no_grad():
                max_err = float((reduced(grid) - reference).abs().max())
            controller = self._load_controller("train", batch=cfg.train_hands)
            controller.use_networks(timing=reduced, learning=False)
            hand = self._new_hand(cfg.train_hands, 20.0)
            trials, _, _ = self._staircases(controller, hand, 1, 20.0)
            ticks = len(DESIRED_DEG) * cfg.step_s / controller.config.control_period_s
            per_tick = controller.network_evaluations / (
                ticks * controller.batch * controller.n_actuators
            )
            layer = report.layers[0]
            levels.append(
                {
                    "threshold": eps,
                    "complexity_before": report.complexity_before,
                    "complexity": report.complexity_after,
                    "antecedents": list(layer.antecedents_after),
                    "neurons": layer.neurons_after,
                    "bound": report.bound,
                    "max_output_error": max_err,
                    "tracking": _summary(trials[0], cfg.band_deg),
                    "evaluations_per_joint_per_control_step": per_tick,
                    "products_per_joint_per_control_step": per_tick * report.complexity_after,
                }
            )
        return {"svd_levels": levels, "complexity_full": network_complexity(net)}

    def _step_response_demo(self) -> dict[str, Any]:
        """Figures 8–9: one move to 50 deg at full duty and at 0.6, then the hold duty.

        The pulse that lands at 50 deg is found by two batched grid searches (64 hands with
        64 pulse lengths, then 64 around the best), all from the same state."""
        hold, amb, target = 0.3, 20.0, 50 * DEG
        start = self._new_hand(1, amb)
        for _ in range(3000):  # slowly to 10 deg, then 4 s of hold
            start.step(np.where(start.actuated_angles_rad < 10 * DEG, 0.55, hold), amb)
        start.advance(hold, amb, 4000)
        start_deg = float(np.degrees(start.actuated_angles_rad[0, 0]))
        state = {k: np.repeat(v, 64, axis=0) for k, v in start.get_state().items()}
        out: dict[str, Any] = {}
        for duty in (1.0, 0.6):
            lo, hi = 0.0, 2.0
            for _ in range(2):
                pulses = np.linspace(lo, hi, 64)
                hand = self._new_hand(64, amb)
                hand.set_state(state)
                for k in range(round((hi + 1.0) * 1000)):
                    on = (k + 0.5) * 1e-3 < pulses
                    angles = hand.step(np.where(on, duty, hold)[:, None] * np.ones(8), amb)
                best = int(np.argmin(np.abs(angles[:, 0] - target)))
                step = pulses[1] - pulses[0]
                lo, hi = max(pulses[best] - step, 0.0), pulses[best] + step
            pulse = float(pulses[best])
            hand = self._new_hand(1, amb)
            hand.set_state(start.get_state())
            times, series, duties = [], [], []
            for k in range(round((pulse + 2.0) * 1000)):
                d = duty if (k + 0.5) * 1e-3 < pulse else hold
                series.append(math.degrees(hand.step(d, amb)[0, 0]))
                times.append((k + 1) * 1e-3)
                duties.append(d)
            out[f"duty_{duty:g}"] = {
                "pulse_s": pulse,
                "start_deg": start_deg,
                "final_deg": series[-1],
                "t": times[::10],
                "angle_deg": series[::10],
                "duty": duties[::10],
            }
        return out

    # -------------------------------------------------------------- the run
    def run(self) -> dict[str, Any]:
        """Run (or resume) every phase, write results.json and the figures."""
        wall = time.perf_counter()
        cfg = self.config
        train = self._phase("train", lambda: self._train("generalised", "train"))
        fig11 = self._phase("fig11", self._fig11)
        drift = self._phase(
            "drift", lambda: self._drift(self._load_controller("train", batch=cfg.train_hands))
        )
        step = self._phase(
            "step", lambda: self._step(self._load_controller("train", batch=cfg.train_hands))
        )
        comparison: dict[str, Any] = {"generalised_pwm": {"drift": drift, "step": step}}
        if cfg.baselines:
            mlp_train = self._phase("mlp_train", lambda: self._train("mlp", "mlp_train"))
            comparison["mlp_pwm"] = {
                "train": mlp_train,
                "drift": self._phase(
                    "mlp_drift",
                    lambda: self._drift(
                        self._load_controller("mlp_train", network="mlp", batch=cfg.train_hands)
                    ),
                ),
                "step": self._phase(
                    "mlp_step",
                    lambda: self._step(
                        self._load_controller("mlp_train", network="mlp", batch=cfg.train_hands)
                    ),
                ),
            }
            comparison["pid"] = {
                "drift": self._phase(
                    "pid_drift", lambda: self._drift(self._new_pid(cfg.train_hands))
                ),
                "step": self._phase("pid_step", lambda: self._step(self._new_pid(cfg.train_hands))),
            }
        svd = self._phase("svd", self._svd)
        demo = self._phase("step_response", self._step_response_demo)
        results = self._results(train, fig11, comparison, svd)
        results["wall_s_this_session"] = time.perf_counter() - wall
        atomic_write_json(self.out / "results.json", _clean(results))
        self._figures(fig11, drift, comparison, svd, demo)
        return _clean(results)

    def _results(
        self,
        train: dict[str, Any],
        fig11: dict[str, Any],
        comparison: dict[str, Any],
        svd: dict[str, Any],
    ) -> dict[str, Any]:
        cfg = self.config
        table = fig11["fig11_table"]
        paper = [{"desired_deg": d, "min_deg": lo, "max_deg": hi} for d, lo, hi in PAPER_FIG11]
        ours_err = max(r["max_abs_error_deg"] for r in table)
        paper_err = max(max(d - lo, hi - d) for d, lo, hi in PAPER_FIG11)
        gen = comparison["generalised_pwm"]
        results: dict[str, Any] = {
            "fig11_table": table,
            "paper_fig11_table": paper,
            "fig11_trials": cfg.fig11_trials,
            "paper_fig11_trials": PAPER_TRIALS,
            "max_abs_error_deg": ours_err,
            "paper_max_abs_error_deg": float(paper_err),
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
            "svd_output_unit": "pulse length x net drive (duty s); PWMConfig.normalise_by_drive"
            if self.pwm.normalise_by_drive
            else "pulse length (s)",
            "comparison": {
                name: {
                    "drift_max_abs_error_deg": block["drift"]["overall"]["max_abs_error_deg"],
                    "drift_rms_error_deg": block["drift"]["overall"]["rms_error_deg"],
                    "drift_within_1deg_fraction": block["drift"]["overall"]["within_band_fraction"],
                    "settling_s_mean": block["drift"]["overall"]["settling_s_mean"],
                    "unsettled_fraction": block["drift"]["overall"]["unsettled_fraction"],
                    "energy_j_per_step_per_hand": block["drift"]["overall"][
                        "energy_j_per_step_per_hand"
                    ],
                    "retune_moves_after_step": block["step"]["retune_moves_after_step"],
                    "step_max_abs_error_deg_per_trial": block["step"][
                        "max_abs_error_deg_per_trial_after"
                    ],
                }
                for name, block in comparison.items()
            },
        }
        if "mlp_pwm" in comparison:
            results["mlp_timing_parameters"] = comparison["mlp_pwm"]["train"]["timing_parameters"]
        return results

    # -------------------------------------------------------------- figures
    def _figures(
        self,
        fig11: dict[str, Any],
        drift: dict[str, Any],
        comparison: dict[str, Any],
        svd: dict[str, Any],
        demo: dict[str, Any],
    ) -> None:
        folder = self.out / "figures"
        # Figures 8–9: a move at full and at reduced duty
        fig, _ = new_figure(9.0, 4.0)
        fig.clf()
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        for key, label in (
            ("duty_1", "move duty 1 (Fig. 8)"),
            ("duty_0.6", "move duty 0.6 (Fig. 9)"),
        ):
            run = demo[key]
            text = (
                f"{label}: {run['start_deg']:.0f} -> 50 deg, pulse {run['pulse_s'] * 1000:.0f} ms"
            )
            ax1.plot(run["t"], run["angle_deg"], label=text)
            ax2.plot(run["t"], run["duty"], label=label)
        ax1.axhline(50, color="grey", lw=0.8, ls="--")
        ax1.set_ylabel("index knuckle angle (deg)")
        ax1.legend(fontsize=8)
        ax2.set_ylabel("PWM duty")
        ax2.set_xlabel("time from the move's start (s)")
        save_figure(fig, folder / "fig8_9_step_responses")
        # Figure 11: ours per ambient next to the paper's
        fig, ax = new_figure(7.0, 4.5)
        desired = np.array(DESIRED_DEG)
        p_lo = np.array([lo for _, lo, _ in PAPER_FIG11])
        p_hi = np.array([hi for _, _, hi in PAPER_FIG11])
        ax.fill_between(
            desired,
            p_lo - desired,
            p_hi - desired,
            color="tab:red",
            alpha=0.2,
            label="paper min..max",
        )
        ambients = sorted({r["ambient_c"] for r in fig11["fig11_table"]})
        for i, amb in enumerate(ambients):
            rows = [r for r in fig11["fig11_table"] if r["ambient_c"] == amb]
            lo = np.array([r["min_deg"] - r["desired_deg"] for r in rows])
            hi = np.array([r["max_deg"] - r["desired_deg"] for r in rows])
            x = desired + (i - (len(ambients) - 1) / 2) * 1.2
            ax.vlines(x, lo, hi, lw=3, color=f"C{i}", label=f"ours, {amb:g} C")
        ax.axhline(1, color="k", lw=0.6, ls=":")
        ax.axhline(-1, color="k", lw=0.6, ls=":")
        ax.set_xlabel("desired angle (deg)")
        ax.set_ylabel("measured - desired (deg), min..max of 10 trials")
        ax.legend(fontsize=8)
        save_figure(fig, folder / "fig11")
        # the 15 -> 35 C scenario
        fig, ax = new_figure(7.0, 4.0)
        for name, block in comparison.items():
            rows = block["drift"]["per_trial"]
            ax.plot(
                [r["ambient_c"] for r in rows],
                [r["max_abs_error_deg"] for r in rows],
                "o-",
                label=name,
            )
        ax.axhline(1, color="k", lw=0.6, ls=":")
        ax.set_yscale("log")
        ax.set_xlabel("ambient during the staircase (C)")
        ax.set_ylabel("max |error| of the staircase (deg)")
        ax.set_title("ambient drifting 15 -> 35 C")
        ax.legend(fontsize=8)
        save_figure(fig, folder / "ambient_scenario")
        # compression versus accuracy
        fig, ax = new_figure(6.0, 4.0)
        levels = svd["svd_levels"]
        ax.plot(
            [lv["complexity"] for lv in levels],
            [lv["tracking"]["max_abs_error_deg"] for lv in levels],
            "o-",
            label="max |error|",
        )
        ax.plot(
            [lv["complexity"] for lv in levels],
            [lv["tracking"]["rms_error_deg"] for lv in levels],
            "s--",
            label="rms error",
        )
        for lv in levels:
            ax.annotate(
                f"{lv['threshold']:g}",
                (lv["complexity"], lv["tracking"]["max_abs_error_deg"]),
                fontsize=7,
            )
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("P_c: products per evaluation of the timing network (Eq. 11-13)")
        ax.set_ylabel("tracking error, Fig. 11 staircase at 20 C (deg)")
        ax.legend(fontsize=8)
        save_figure(fig, folder / "reduction_curve")


def run_study(
    config: SMAStudyConfig | None = None,
    *,
    out_dir: str | Path,
    pwm: PWMConfig | None = None,
    pid: PIDConfig | None = None,
    hand: HandConfig | None = None,
    resume: bool = False,
    log: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the SMA study into ``out_dir``; returns the results (as in results.json)."""
    torch.set_num_threads(1)
    study = SMAStudy(config, pwm=pwm, pid=pid, hand=hand, out_dir=out_dir, resume=resume)
    if log is not None:
        study.log = log
    return study.run()
