"""``PWMController``: the seed's two-duty PWM controller (seed 002, section 5, Figures
8–9; the scheme is described in ``neuromanip.control.pwm``).

Everything is batched: ``batch`` hands × ``n_actuators`` wires, one shared pair of networks
(a fleet of identical hands learns together; with ``batch`` = 1 it is the seed's single
hand). A reference at an actuator's lower limit (0) is the rest position: the wire is
switched off. The element-wise arithmetic of each tick (masks, duty, bookkeeping, observer)
is compiled (``pwm_kernels``); the events it flags (learning, hold changes) run here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray
from torch import Tensor, nn

from neuromanip.control.actuators import actuator_setup, check_angles, check_reference
from neuromanip.control.pwm.config import (
    CD,
    COLD,
    COOL_DOWN,
    COOL_UP,
    CU,
    DD,
    DEG,
    DU,
    HEAT_DOWN,
    HEAT_UP,
    N_EDGES,
    N_KINDS,
    UD,
    UU,
    FloatArray,
    PWMConfig,
)
from neuromanip.control.pwm.learning import Rule, shift_edges, train_edges, train_timing
from neuromanip.control.pwm.networks import build_networks, timing_bounds
from neuromanip.control.pwm.observer import clip01, derived_onset_lag, observer_args
from neuromanip.control.pwm_kernels import (
    HOLD_EVENT,
    ONSET,
    SETTLED_NEW,
    tick_duty,
    tick_masks,
)
from neuromanip.nets.generalised import GeneralisedNetwork, evaluate_numpy


def _evaluate(net: nn.Module, x: FloatArray) -> FloatArray:
    """A network's outputs at ``x`` (numpy in, numpy out): generalised networks in numpy
    (``nets.generalised.evaluate_numpy``, the few wires of an event), others by torch."""
    if isinstance(net, GeneralisedNetwork):
        return evaluate_numpy(net, x)
    with torch.no_grad():
        return np.asarray(net(torch.as_tensor(x)).numpy())


class PWMController:
    """The seed's two-duty PWM controller for ``batch`` × ``n_actuators`` wires.

    Networks: ``timing_network`` maps (start angle rad, target angle rad, u) to the pulse
    length (s) — times the net drive when ``normalise_by_drive`` (duty·s) — for each
    (actuator, kind): column ``actuator * 7 + kind``; ``edge_network``
    maps (angle rad, 0) to the four hysteresis edges (duty units) of each actuator: column
    ``actuator * 4 + edge``. ``learning=False`` freezes both (e.g. for a reduced network).
    ``fit_prior=False`` skips fitting the MLP baseline's networks to the physical prior
    (~3.5 s of Adam), for a controller whose networks are loaded or replaced next.
    """

    def __init__(
        self,
        config: PWMConfig | None = None,
        *,
        batch: int = 1,
        n_actuators: int = 8,
        limits_rad: ArrayLike | None = None,
        actuator_names: Sequence[str] | None = None,
        fit_prior: bool = True,
    ) -> None:
        self.config = cfg = config if config is not None else PWMConfig()
        top = cfg.max_angle_deg * DEG
        setup = actuator_setup(
            batch, n_actuators, limits_rad, actuator_names, default_upper_rad=top
        )
        self.batch, self.n_actuators = batch, n_actuators
        self.shape, self.limits_rad, self.actuator_names = setup
        self.learning = True
        self._span = cfg.transformation_span_deg * DEG
        self.timing_low, self.timing_high = timing_bounds(cfg)
        self.timing_network, self.edge_network = build_networks(
            cfg, n_actuators, fit_mlp_prior=fit_prior
        )
        self.rule: Rule = "eq10" if cfg.network == "generalised" else "sgd"
        self._observer = observer_args(cfg)
        # step()'s masks: settled, newly settled, creep, droop, onset (scratch, per tick)
        self._masks = np.zeros((5, batch, n_actuators), dtype=bool)
        self.reset()

    # -------------------------------------------------------------- networks
    def use_networks(
        self,
        *,
        timing: nn.Module | None = None,
        edges: nn.Module | None = None,
        learning: bool | None = None,
    ) -> None:
        """Replace the networks (e.g. by reduced ones) and/or freeze learning."""
        if timing is not None:
            self.timing_network = timing
        if edges is not None:
            self.edge_network = edges
        if learning is not None:
            self.learning = learning

    def state_dict(self) -> dict[str, Tensor]:
        """Both networks' tensors (prefixed ``timing.`` / ``edges.``) for a checkpoint."""
        out = {f"timing.{k}": v for k, v in self.timing_network.state_dict().items()}
        out.update({f"edges.{k}": v for k, v in self.edge_network.state_dict().items()})
        return out

    def load_state_dict(self, state: dict[str, Tensor]) -> None:
        """Restore both networks from ``state_dict()``."""
        self.timing_network.load_state_dict(
            {k[7:]: v for k, v in state.items() if k.startswith("timing.")}
        )
        self.edge_network.load_state_dict(
            {k[6:]: v for k, v in state.items() if k.startswith("edges.")}
        )

    # -------------------------------------------------------------- state
    def reset(self) -> None:
        """Forget the run (hands at rest, wires cold); the networks keep what they learnt."""
        shape = self.shape
        self.reference_rad = np.zeros(shape)
        self.aim_rad = np.zeros(shape)
        self.z = np.zeros(shape)
        self.prev_angle_rad = np.zeros(shape)
        self.arrival = np.zeros(shape, dtype=np.int64)  # +1 up, −1 down, 0 cold/rest
        self.direction = np.zeros(shape, dtype=np.int64)
        self.kind = np.zeros(shape, dtype=np.int64)
        self.remaining_s = np.zeros(shape)
        self.pulse_s = np.zeros(shape)
        self.since_end_s = np.full(shape, 1e9)
        self.learned = np.ones(shape, dtype=bool)
        self.start_angle_rad = np.zeros(shape)
        self.start_drive = np.zeros(shape)
        self.start_rate = np.ones(shape)  # net drive at the start (duty units)
        self.onset_rate = np.ones(shape)
        self.onset_drive = np.full(shape, np.nan)  # u at the onset (NaN: not re-planned)
        self.onset_pulse_s = np.zeros(shape)  # pulse time already spent at the onset
        self.start_arrival = np.zeros(shape, dtype=np.int64)
        self.onset_seen = np.ones(shape, dtype=bool)
        self.hold_duty = np.zeros(shape)
        self.settled_angle_rad = np.full(shape, np.nan)
        self.corrections_left = np.zeros(shape, dtype=np.int64)
        self.moves = np.zeros(shape, dtype=np.int64)
        self._readings: list[FloatArray] = []  # the last reading_median_ticks readings
        self.corrections = np.zeros(shape, dtype=np.int64)
        self.hold_events = np.zeros(shape, dtype=np.int64)
        self.network_evaluations = 0
        # onset scheme: stage 0 none/timed, 1 fast to the edge, 2 approach, 3 rest of move
        self.stage = np.zeros(shape, dtype=np.int64)
        self.move_duty_now = np.zeros(shape)  # the duty of the running pulse (per wire)
        self.approach_z = np.zeros(shape)  # z where stage 1 ends
        self.approach_duty = np.zeros(shape)  # stage 2's duty
        self.onset_angle_rad = np.zeros(shape)  # the angle when the onset was seen
        self.onset_stage = np.zeros(shape, dtype=np.int64)  # the stage it was seen in

    # -------------------------------------------------------------- evaluation helpers
    def _martensite_estimate(self, angle_rad: FloatArray) -> FloatArray:
        return 1.0 - clip01(angle_rad / self._span)

    def edges(self, angle_rad: ArrayLike) -> FloatArray:
        """The four learned edges (duty units) at ``angle_rad`` (rad, broadcast to
        (batch, n_actuators)), shape (batch, n_actuators, 4), ``EDGE_KINDS`` order."""
        angle = check_angles("angle_rad", angle_rad, self.shape)
        b, a = np.nonzero(np.ones(self.shape, dtype=bool))
        return self._edges_at(b, a, angle[b, a]).reshape(*self.shape, N_EDGES)

    def hold_duty_for(self, angle_rad: ArrayLike, *, arrival: Literal[1, -1] = 1) -> FloatArray:
        """The hold duty the controller would use at ``angle_rad`` after an up (+1) or down
        (−1) arrival, (batch, n_actuators)."""
        angle = check_angles("angle_rad", angle_rad, self.shape)
        b, a = np.nonzero(np.ones(self.shape, dtype=bool))
        arr = np.full(len(b), arrival, dtype=np.int64)
        return self._hold_for(b, a, angle[b, a], arr).reshape(self.shape)

    def _hold_for(
        self,
        b: NDArray[np.int64],
        a: NDArray[np.int64],
        target: FloatArray,
        arrival: NDArray[np.int64],
    ) -> FloatArray:
        """Hold duty that puts the wire at ``hold_fraction`` of the window at ``target``."""
        e = self._edges_at(b, a, target)
        up = arrival > 0
        hi = np.where(up, e[:, HEAT_UP], e[:, HEAT_DOWN])
        lo = np.where(up, e[:, COOL_UP], e[:, COOL_DOWN])
        z_hold = lo + self.config.hold_fraction * (hi - lo)
        r = self.config.resistance_drop
        return np.clip(z_hold * (1.0 - r * self._martensite_estimate(target)), 0.0, 1.0)

    def _edges_at(
        self, b: NDArray[np.int64], a: NDArray[np.int64], angle: FloatArray
    ) -> FloatArray:
        x = np.stack([angle, np.zeros_like(angle)], axis=1)
        out = _evaluate(self.edge_network, x).reshape(len(a), self.n_actuators, N_EDGES)
        return out[np.arange(len(a)), a]

    def _approach_duty(
        self, direction: NDArray[np.int64], edge: FloatArray, angle: FloatArray
    ) -> FloatArray:
        """The duty whose steady z is ``approach_drive`` past ``edge`` in the move's
        direction (duty units; within [0, move_duty])."""
        cfg = self.config
        z_aim = edge + direction * cfg.approach_drive
        duty = z_aim * (1.0 - cfg.resistance_drop * self._martensite_estimate(angle))
        return np.clip(duty, 0.0, cfg.move_duty)

    def _net_drive(self, up: NDArray[np.bool_], angle: FloatArray, edge: FloatArray) -> FloatArray:
        """Net heating (up) or cooling (down) drive at the edge, duty units; 1 when the
        output is not normalised."""
        cfg = self.config
        if not cfg.normalise_by_drive:
            return np.ones_like(angle)
        heat = cfg.move_duty / (1.0 - cfg.resistance_drop * self._martensite_estimate(angle))
        return np.maximum(np.where(up, heat - edge, edge), cfg.min_net_drive)

    @staticmethod
    def _edge_of(kind: NDArray[np.int64], arrival: NDArray[np.int64]) -> NDArray[np.int64]:
        up_move = np.isin(kind, (UU, UD, COLD, CU))
        after_up = arrival > 0
        heat = np.where(after_up, HEAT_UP, HEAT_DOWN)
        cool = np.where(after_up, COOL_UP, COOL_DOWN)
        return np.where(up_move, heat, cool)

    # -------------------------------------------------------------- moves
    def _start(self, mask: NDArray[np.bool_], angles: FloatArray, *, correction: bool) -> None:
        mask = mask & (self.reference_rad > self.limits_rad[:, 0])
        if not mask.any():
            return
        b, a = np.nonzero(mask)
        ref, theta = self.reference_rad[b, a], angles[b, a]
        up = ref > theta
        arrival = self.arrival[b, a]
        cold = self.z[b, a] < self.config.cold_threshold
        kind = np.where(
            up, np.where(cold, COLD, np.where(arrival > 0, UU, UD)), np.where(arrival > 0, DU, DD)
        )
        if correction:
            kind = np.where(up, CU, CD)
        # u = z − the edge the move has to cross, at the start angle
        edges = self._edges_at(b, a, theta)
        edge = np.where(kind == COLD, HEAT_DOWN, self._edge_of(kind, arrival))
        drive = self.z[b, a] - edges[np.arange(len(b)), edge]
        direction = np.where(up, 1, -1)
        self.move_duty_now[b, a] = np.where(up, self.config.move_duty, 0.0)
        self.stage[b, a] = 0
        if self.config.move_scheme == "onset" and not correction:
            # the onset scheme: fast to approach_margin before the learned edge, then the
            # approach until the joint moves; the network times the rest from there (step 4)
            e = edges[np.arange(len(b)), edge]
            self.stage[b, a] = 1
            self.approach_z[b, a] = e - direction * self.config.approach_margin
            self.approach_duty[b, a] = self._approach_duty(direction, e, theta)
            pulse = np.full(len(b), self.config.max_move_s)
            self.start_rate[b, a] = 1.0
        else:
            out = _evaluate(self.timing_network, np.stack([theta, ref, drive], axis=1))
            self.network_evaluations += len(b)
            rate = self._net_drive(up, theta, edges[np.arange(len(b)), edge])
            self.start_rate[b, a] = rate
            pulse = np.clip(
                out[np.arange(len(b)), a * N_KINDS + kind] / rate, 0.0, self.config.max_move_s
            )
        self.kind[b, a], self.direction[b, a] = kind, direction
        self.aim_rad[b, a] = ref
        self.remaining_s[b, a] = pulse
        self.pulse_s[b, a] = 0.0
        self.since_end_s[b, a] = 0.0
        self.learned[b, a] = False
        self.onset_seen[b, a] = kind >= CU  # corrections measure no edge
        self.start_angle_rad[b, a], self.start_drive[b, a] = theta, drive
        self.start_arrival[b, a] = arrival
        self.onset_drive[b, a] = np.nan
        self.settled_angle_rad[b, a] = np.nan
        self.moves[b, a] += 1
        self.corrections[b, a] += int(correction)
        # the hold after this move: the window of the arrival direction at the reference
        # (the onset scheme sets it at the onset, from the edges learned there)
        timed = self.stage[b, a] == 0
        if timed.any():
            bt, at = b[timed], a[timed]
            self.hold_duty[bt, at] = self._hold_for(bt, at, ref[timed], direction[timed])
        self.arrival[b, a] = direction

    def set_reference(self, reference_rad: ArrayLike, angles_rad: FloatArray) -> None:
        """New references (rad, within the joint limits; the lower limit = rest, wire off).

        A changed reference starts a move at once; an unchanged one is left alone.
        """
        ref = check_reference(reference_rad, self.limits_rad, self.shape, self.actuator_names)
        angles = check_angles("angles_rad", angles_rad, self.shape)
        changed = ref != self.reference_rad
        self.reference_rad = np.where(changed, ref, self.reference_rad)
        rest = changed & (ref <= self.limits_rad[:, 0])
        self.remaining_s[rest] = 0.0
        self.hold_duty[rest] = 0.0
        self.learned[rest] = True
        self.onset_seen[rest] = True
        self.arrival[rest] = 0
        self.settled_angle_rad[rest] = np.nan
        self.corrections_left[changed] = self.config.max_corrections
        self._start(changed & ~rest, angles, correction=False)

    # -------------------------------------------------------------- learning
    def _learn_moves(self, mask: NDArray[np.bool_], angles: FloatArray) -> None:
        """Eq. 10 on (start angle, achieved angle, u) → the pulse length used; a re-planned
        move adds (start angle, achieved angle, u at the onset) → the pulse after it."""
        b, a = np.nonzero(mask)
        self.learned[b, a] = True
        self.settled_angle_rad[b, a] = angles[b, a]
        if not self.learning or len(b) == 0:
            return
        stage = self.stage[b, a]
        if stage.any():
            # an onset-gated move teaches the timing only when its onset came during the
            # approach: one that never saw it, or saw it in the fast stage (the edge was
            # further off than approach_margin), says nothing of the rest at the approach
            keep = (stage == 0) | ((stage == 3) & (self.onset_stage[b, a] == 2))
            b, a, stage = b[keep], a[keep], stage[keep]
        col = a * N_KINDS + self.kind[b, a]
        gated = stage == 3  # the onset scheme: (onset angle, achieved, u) -> the rest
        start = np.where(gated, self.onset_angle_rad[b, a], self.start_angle_rad[b, a])
        drive = np.where(gated, self.onset_drive[b, a], self.start_drive[b, a])
        pulse = np.where(
            gated,
            self.pulse_s[b, a] - self.onset_pulse_s[b, a],
            self.pulse_s[b, a] * self.start_rate[b, a],  # the output: pulse x net drive
        )
        replanned = np.isfinite(self.onset_drive[b, a]) & ~gated
        if replanned.any():
            br, ar = b[replanned], a[replanned]
            rest = (self.pulse_s[br, ar] - self.onset_pulse_s[br, ar]) * self.onset_rate[br, ar]
            b, a = np.concatenate([b, br]), np.concatenate([a, ar])
            col = np.concatenate([col, col[replanned]])
            start = np.concatenate([start, self.start_angle_rad[br, ar]])
            drive = np.concatenate([drive, self.onset_drive[br, ar]])
            pulse = np.concatenate([pulse, rest])
        if len(b) == 0:
            return
        x = torch.as_tensor(np.stack([start, angles[b, a], drive], axis=1))
        train_timing(
            self.timing_network,
            x,
            col,
            pulse,
            N_KINDS * self.n_actuators,
            rule=self.rule,
            learning_rate=self._rate(),
        )

    def _rate(self, edges: bool = False) -> float:
        cfg = self.config
        if self.rule == "sgd":
            return cfg.mlp_learning_rate
        if edges:
            return cfg.edge_learning_rate
        return cfg.multilayer_learning_rate if cfg.timing_hidden else cfg.learning_rate

    def _learn_edges(
        self,
        b: NDArray[np.int64],
        a: NDArray[np.int64],
        angle: FloatArray,
        edge: NDArray[np.int64],
        value: FloatArray,
    ) -> None:
        """Train the edge network: ``value`` for edge ``edge`` at ``angle``; the other three
        edges move by ``edge_common_mode`` of the same change (``learning.train_edges``);
        not with ``learn_edges=False``."""
        if not (self.learning and self.config.learn_edges) or len(b) == 0:
            return
        train_edges(
            self.edge_network,
            a,
            angle,
            edge,
            value,
            self.n_actuators,
            common_mode=self.config.edge_common_mode,
            global_share=self.config.edge_global_share,
            rule=self.rule,
            learning_rate=self._rate(edges=True),
        )

    def _shift_edges(self, shift: FloatArray) -> None:
        """Add ``shift`` (duty units, one per edge-network output) at every angle."""
        shift_edges(self.edge_network, shift)

    def _onset(self, onset: NDArray[np.bool_], angles: FloatArray) -> None:
        """Step 4: the joint started to move; z then, less the lag since the true onset
        (``observer.derived_onset_lag``), is the edge the move crossed: train the edge
        network. The onset scheme then asks the timing network for the rest of the move
        from here (u = z − that edge) at the approach drive past the measured edge; the
        timed scheme with ``replan_at_onset`` re-plans the rest of its pulse."""
        cfg = self.config
        b, a = np.nonzero(onset)
        kind = self.kind[b, a]
        direction = self.direction[b, a]
        theta, z = angles[b, a], self.z[b, a]
        edge = np.where(kind == COLD, HEAT_DOWN, self._edge_of(kind, self.start_arrival[b, a]))
        travel = theta - self.start_angle_rad[b, a]
        lag = derived_onset_lag(cfg, z, self.move_duty_now[b, a], theta, travel)
        value = z - lag * direction
        self._learn_edges(b, a, self.start_angle_rad[b, a], edge, value)
        self.onset_seen[b, a] = True
        gated = self.stage[b, a] > 0
        if gated.any():
            bg, ag, kg, dg = b[gated], a[gated], kind[gated], direction[gated]
            e_now, th = value[gated], theta[gated]
            drive = z[gated] - e_now
            x = np.stack([th, self.aim_rad[bg, ag], drive], axis=1)
            out = _evaluate(self.timing_network, x)
            self.network_evaluations += len(bg)
            rest = out[np.arange(len(bg)), ag * N_KINDS + kg]
            self.onset_stage[bg, ag] = self.stage[bg, ag]
            self.stage[bg, ag] = 3
            self.move_duty_now[bg, ag] = self._approach_duty(dg, e_now, th)
            self.remaining_s[bg, ag] = np.clip(rest, 0.0, cfg.max_move_s)
            self.onset_drive[bg, ag] = drive
            self.onset_pulse_s[bg, ag] = self.pulse_s[bg, ag]
            self.onset_angle_rad[bg, ag] = th
            # the hold after the move, from the edges just learned
            self.hold_duty[bg, ag] = self._hold_for(bg, ag, self.reference_rad[bg, ag], dg)
        if cfg.replan_at_onset and (~gated).any():
            b, a, kind, edge = b[~gated], a[~gated], kind[~gated], edge[~gated]
            # the wire is at its edge now: the rest of the pulse from u measured here
            theta0 = self.start_angle_rad[b, a]
            edge_now = self._edges_at(b, a, theta0)[np.arange(len(b)), edge]
            drive = self.z[b, a] - edge_now
            x = np.stack([theta0, self.aim_rad[b, a], drive], axis=1)
            out = _evaluate(self.timing_network, x)
            self.network_evaluations += len(b)
            up = self.direction[b, a] > 0
            rate = self._net_drive(up, theta0, edge_now)
            rest = out[np.arange(len(b)), a * N_KINDS + kind] / rate
            self.onset_rate[b, a] = rate
            self.remaining_s[b, a] = np.clip(rest, 0.0, cfg.max_move_s)
            self.onset_drive[b, a] = drive
            self.onset_pulse_s[b, a] = self.pulse_s[b, a]

    # -------------------------------------------------------------- the control law
    def step(self, angles_rad: FloatArray) -> FloatArray:
        """One control period: read the angles (rad), learn, decide; return the duty (0–1).

        The last period of a pulse mixes move and hold duty in proportion (the PWM
        stage switches within the period; the wire's ~1.7 s time constant averages it).
        """
        cfg = self.config
        angles = check_angles("angles_rad", angles_rad, self.shape)
        if cfg.reading_median_ticks > 1:
            self._readings = [*self._readings[1 - cfg.reading_median_ticks :], angles.copy()]
            angles = np.median(np.stack(self._readings), axis=0)
        lower = self.limits_rad[:, 0]
        settled, done, creep, droop, onset = self._masks  # all overwritten by tick_masks
        flags = tick_masks(
            angles,
            self.reference_rad,
            lower,
            self.remaining_s,
            self.since_end_s,
            cfg.settle_s,
            self.learned,
            self.settled_angle_rad,
            cfg.drift_deg * DEG,
            self.onset_seen,
            self.start_angle_rad,
            self.direction,
            cfg.onset_deg * DEG,
            settled,
            done,
            creep,
            droop,
            onset,
        )
        # 1. a settled move: the achieved angle trains the timing network (Eq. 10)
        if flags & SETTLED_NEW:
            self._learn_moves(done, angles)
        # 2. creep or droop while holding: the wire crossed an edge; move the hold inside
        if flags & HOLD_EVENT:
            b, a = np.nonzero(creep | droop)
            arrival = self.arrival[b, a]
            r = cfg.resistance_drop
            z_hold = self.hold_duty[b, a] / (1.0 - r * self._martensite_estimate(angles[b, a]))
            up = creep[b, a]
            edge = np.where(
                up,
                np.where(arrival > 0, HEAT_UP, HEAT_DOWN),
                np.where(arrival > 0, COOL_UP, COOL_DOWN),
            )
            self._learn_edges(b, a, angles[b, a], edge, z_hold + np.where(up, -0.01, 0.01))
            self.hold_duty[b, a] = self._hold_for(b, a, self.reference_rad[b, a], arrival)
            self.settled_angle_rad[b, a] = angles[b, a]
            self.hold_events[b, a] += 1
        # 3. optional corrections
        if cfg.max_corrections:
            late = (
                settled & self.learned & (self.since_end_s >= cfg.settle_s + cfg.correction_delay_s)
            )
            off = np.abs(angles - self.reference_rad) > cfg.correction_tolerance_deg * DEG
            need = late & off & (self.corrections_left > 0)
            self.corrections_left[need] -= 1
            self._start(need, angles, correction=True)
            if need.any():  # a correction started: its onset is not due in this tick
                onset &= ~need
        # 4. onset of motion: z there is the edge the move crossed
        if onset.any() if cfg.max_corrections else flags & ONSET:
            self._onset(onset, angles)
        # 5. duty: move duty (up) or off (down) for the pulse, the hold duty after it;
        # 6. bookkeeping of the pulse and the thermal observer (in place)
        duty = tick_duty(
            angles,
            self.reference_rad,
            lower,
            self.direction,
            self.hold_duty,
            self.remaining_s,
            self.pulse_s,
            self.since_end_s,
            self.z,
            self.prev_angle_rad,
            cfg.control_period_s,
            self.move_duty_now,
            self.stage,
            self.approach_z,
            self.approach_duty,
            *self._observer,
        )
        return duty
