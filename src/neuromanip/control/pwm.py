"""Two-duty PWM control of the SMA hand with generalised networks (seed 002, section 5,
Figures 8–9), retuned online from what every move achieved.

The scheme of the seed
    Two duty ratios: a *move* duty that drives the joint (``move_duty``; 1 is Fig. 8's
    "maximum speed", less is Fig. 9's slower move) and a *hold* duty that keeps it. When the
    operator changes the reference, a generalised network says how long to switch the move
    voltage across the wire (for a move down: how long to switch it off); then the hold duty
    takes over. The network is retuned continuously, so it follows the ambient temperature.

What the controller measures and estimates (per actuator, at the 50 Hz control rate)
    * the joint angle (the camera of section 7; here the simulated angle),
    * a thermal observer z: the wire's temperature above ambient in units of "duty of a hot
      wire", from the duty it applied and datasheet constants — a first-order lag with the
      wire's time constant, the martensite's lower resistance (more power at the same
      voltage) and the latent heat taken or given while the angle changes:

          z ← z + (1 − e^{−Δt/τ}) (D / (1 − r ξ̂) − z) + κ Δξ̂,   ξ̂ = 1 − θ / θ_span

      (tests/test_pwm_controller.py checks it against the simulated wire to ~1 K).

Hysteresis, and why the hold duty is learned too
    The wire transforms on heating only above the heating edge and on cooling only below
    the cooling edge; between them (the hysteresis window, ~25 K wide) the angle holds. Both
    edges move with the ambient temperature (~1/164 duty per K) and depend on the angle and
    on the direction the joint arrived from. The controller learns the edges as functions
    of the angle (the *edge network*, 4 outputs per actuator: heating/cooling edge after an
    up/down arrival) from the value of z at which each move sets the joint in motion
    ("onset"), and from creep or droop while holding. The hold duty puts the wire at
    ``hold_fraction`` of the window at the reference angle (the middle by default), so a
    held joint neither creeps nor droops and the next move starts a known distance from its
    edge.

The timing network (the seed's network)
    Inputs: the angle at the start, the target angle and u = z − (the edge the move has to
    cross): the distance to the edge, which makes the timing nearly independent of the
    ambient. Outputs: for each of seven kinds of move per actuator — up after an up
    arrival, up after a down arrival, down after up, down after down, up from a cold wire,
    and upward / downward corrections — the heat the pulse must deliver above the losses,
    in duty·s. The pulse length is that divided by the net drive at the edge (move duty
    over (1 − r ξ̂) minus the heating edge going up, the cooling edge going down: the loss
    there), so a warmer room that heats faster gives a shorter pulse without relearning
    (``normalise_by_drive``). After each move has settled (``settle_s``), the sample
    (start angle, *achieved* angle, u) → pulse × drive used is an exact example of the
    inverse model, and Eq. 10 (``eq10_update``) trains on it.

Corrections (optional, ``max_corrections``): after a further ``correction_delay_s``, a joint
off its reference by more than ``correction_tolerance_deg`` gets another, shorter move with
its own output of the network. The seed's scheme has none (the default); measured on the
Fig. 11 staircase they make matters worse (2–3 moves per step, 3–7 deg errors instead of
~1 deg): a correction leaves the wire in a state the next step's move has not learnt.
``replan_at_onset`` (off) asks the network again when the joint starts to move; at full
duty the joint's ~50 ms lag makes that too late for 10 deg steps (measured: worse).

Everything is batched: ``batch`` hands × ``n_actuators`` wires, one shared pair of networks
(a fleet of identical hands learns together; with ``batch`` = 1 it is the seed's single
hand). A reference at an actuator's lower limit (0) is the rest position: the wire is
switched off. The element-wise arithmetic of each tick (masks, duty, bookkeeping, observer)
is compiled (``pwm_kernels``); the events it flags (learning, hold changes) run here.

``run_control(..., measure=f)``: the controller sees ``f(true angles, t)`` instead of the
true angles (e.g. a camera); NaN = missing, the last valid measurement is held.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Literal, Protocol

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray
from torch import Tensor, nn

from neuromanip.config import check_choice, check_range, knob
from neuromanip.control.actuators import actuator_setup, check_angles, check_reference
from neuromanip.control.pwm_kernels import (
    HOLD_EVENT,
    ONSET,
    SETTLED_NEW,
    observer_array,
    tick_duty,
    tick_masks,
)
from neuromanip.errors import UserError
from neuromanip.nets.generalised import GeneralisedNetwork, eq10_update
from neuromanip.sim.sma.hand import SMAHand
from neuromanip.sim.sma.wire import WireConfig, check_temperature

FloatArray = NDArray[np.float64]
DEG = math.pi / 180.0

#: PWMConfig overrides for a controller that reads noisy angles (a camera): the median of
#: the last 3 readings, and 1 deg (instead of 0.3) before a change counts as the onset of
#: a move or as creep/droop while holding. Seen later, the onset finds the wire further
#: past its edge: one more tick of filter delay and 0.7 deg more travel double the time
#: from the true onset (~50 -> ~100 ms), so onset_lag doubles too (0.015 -> 0.03; of
#: 0.015, 0.025, 0.03, 0.035, 0.05 the best on seed 0 at 20 C, and better than 0.015 on
#: seeds 1-2 and at 15 and 25 C). Measured in ``studies.camera_loop`` (README, camera):
#: with 0.2 deg noise per reading the seed's settings reach 57 deg worst, these 2.2; on
#: exact angles 0.83 instead of 0.74.
NOISY_SENSOR: dict[str, float | int] = {
    "reading_median_ticks": 3,
    "onset_deg": 1.0,
    "drift_deg": 1.0,
    "onset_lag": 0.03,
}

#: The seven kinds of move, one output of the timing network each (per actuator).
MOVE_KINDS: tuple[str, ...] = (
    "up_after_up",
    "up_after_down",
    "down_after_up",
    "down_after_down",
    "up_from_cold",
    "correction_up",
    "correction_down",
)
UU, UD, DU, DD, COLD, CU, CD = range(7)
N_KINDS = len(MOVE_KINDS)
#: The four edges of the hysteresis window, one output of the edge network each.
EDGE_KINDS: tuple[str, ...] = (
    "heat_after_up",
    "heat_after_down",
    "cool_after_up",
    "cool_after_down",
)
HEAT_UP, HEAT_DOWN, COOL_UP, COOL_DOWN = range(4)
N_EDGES = len(EDGE_KINDS)

NetworkKind = Literal["generalised", "mlp"]


def _clip01(x: FloatArray) -> FloatArray:
    """``x`` clipped to [0, 1] (as ``np.clip``, at a fraction of its call overhead)."""
    return np.minimum(np.maximum(x, 0.0), 1.0)


def observer_constants(wire: WireConfig) -> dict[str, float]:
    """The observer's constants derived from a wire's datasheet values.

    ``time_constant_s`` = m c_p / (h A_s); ``resistance_drop`` r = 1 − R_M/R_A;
    ``latent_duty`` κ = m Δh / (m c_p ΔT₁) with ΔT₁ = V²/(R_A h A_s) the steady temperature
    rise of the hot wire per unit duty: the latent heat of a full transformation, in duty.
    """
    rise_per_duty = wire.voltage_v**2 / wire.resistance_austenite_ohm / wire.conductance_w_k
    return {
        "time_constant_s": wire.time_constant_s,
        "resistance_drop": 1.0 - wire.martensite_resistance_ratio,
        "latent_duty": wire.latent_heat_j / (wire.heat_capacity_j_k * rise_per_duty),
        "rise_per_duty_k": rise_per_duty,
    }


def observer_update(
    config: PWMConfig,
    z: FloatArray,
    duty: FloatArray,
    prev_angle_rad: FloatArray,
    angle_rad: FloatArray,
) -> FloatArray:
    """One control period of the thermal observer (module notes): z in duty units of a hot
    wire, i.e. (T_wire − T_ambient) / ΔT₁ with ΔT₁ from ``observer_constants``."""
    arrays = np.broadcast_arrays(
        *(np.asarray(v, dtype=np.float64) for v in (z, duty, prev_angle_rad, angle_rad))
    )
    z2, duty2, prev2, now2 = (np.ascontiguousarray(v).reshape(1, -1) for v in arrays)
    out = observer_array(z2, duty2, prev2, now2, *_observer_args(config))
    return out.reshape(arrays[0].shape)


def _observer_args(config: PWMConfig) -> tuple[float, float, float, float]:
    """(α = 1 − e^{−Δt/τ}, r, κ, θ_span rad): the observer's constants of ``config``."""
    alpha = 1.0 - math.exp(-config.control_period_s / config.time_constant_s)
    span = config.transformation_span_deg * DEG
    return alpha, config.resistance_drop, config.latent_duty, span


@dataclasses.dataclass(frozen=True)
class PWMConfig:
    """The two-duty PWM controller: its networks, its retuning and its thermal observer."""

    control_period_s: float = knob(0.02, "control period (s): 50 Hz, the camera's rate")
    move_duty: float = knob(
        1.0, "duty while moving up (0-1): 1 = Fig. 8's maximum speed, less = Fig. 9"
    )
    settle_s: float = knob(
        0.4,
        "wait after a pulse before the achieved angle is read (s): the joint lags the wire "
        "by ~50 ms and rings once",
    )
    max_angle_deg: float = knob(100.0, "upper end of the networks' angle range (deg): the limit")
    angle_knots: int = knob(
        11, "antecedent triangles per input of the timing network (10 deg apart over 0-100)"
    )
    drive_range: float = knob(
        0.4, "the timing network's u input spans [-drive_range, drive_range] (duty units)"
    )
    learning_rate: float = knob(0.2, "p of Eq. 10 for the timing network (per sample)")
    edge_knots: int = knob(6, "antecedent triangles over the angle in the edge network")
    edge_learning_rate: float = knob(0.15, "p of Eq. 10 for the edge network (per sample)")
    edge_common_mode: float = knob(
        1.0,
        "share of an edge's measured change applied to the other three edges at that angle "
        "(an ambient change moves all four)",
    )
    heat_edge_init: float = knob(
        0.42,
        "initial heating edge (duty units): (A_s - 20 C)/164 K at the datasheet's A_s = 88 C, "
        "rounded up for the lower stress of the rest pose",
    )
    cool_edge_init: float = knob(
        0.28, "initial cooling edge (duty units): (M_s - 20 C)/164 K at M_s = 72 C, less stress"
    )
    edge_global_share: float = knob(
        0.0,
        "share of an edge's measured change applied to that wire's edges at every angle "
        "(an ambient change shifts all edges by dT_amb/dT_1)",
    )
    hold_fraction: float = knob(
        0.5, "where in the hysteresis window the hold duty puts the wire (0 cool edge, 1 heat)"
    )
    onset_deg: float = knob(0.3, "angle change that marks the onset of a move (deg)")
    onset_lag: float = knob(
        0.015,
        "z change between the true onset and the tick it is seen (duty units): ~50 ms of "
        "joint lag at full heating",
    )
    normalise_by_drive: bool = knob(
        True,
        "the network gives the pulse's heat above the losses (duty s): the pulse length is "
        "that over the net drive, move duty/(1 - r xi) - heating edge up, the cooling edge "
        "down (the losses there); follows the ambient through the learned edges",
    )
    min_net_drive: float = knob(0.05, "floor of the net drive (duty units)")
    replan_at_onset: bool = knob(
        False,
        "when a move sets the joint in motion the wire is at its edge: ask the network again "
        "for the rest of the pulse (u measured there) and learn from both points",
    )
    drift_deg: float = knob(
        0.3, "creep or droop while holding that counts as an edge crossing (deg)"
    )
    reading_median_ticks: int = knob(
        1,
        "the controller uses the median of the last k angle readings (1: each reading as it "
        "is, the seed's exact angles); NOISY_SENSOR sets 3, with wider thresholds",
    )
    max_corrections: int = knob(
        0, "corrective moves per reference change (0: the seed's scheme, none)"
    )
    correction_tolerance_deg: float = knob(1.0, "error that triggers a correction (deg)")
    correction_delay_s: float = knob(1.0, "wait after settling before correcting (s)")
    cold_threshold: float = knob(
        0.03, "z below which a wire counts as cold (a start from rest, duty units)"
    )
    max_move_s: float = knob(4.0, "longest pulse the network may ask for (s)")
    time_constant_s: float = knob(
        1.74,
        "observer: wire thermal time constant m c_p/(h A_s) (s); Dynalloy F1140 data, "
        "see observer_constants()",
    )
    resistance_drop: float = knob(
        0.2, "observer: 1 - R_martensite/R_austenite (-); Dynalloy F1140: 80/100"
    )
    latent_duty: float = knob(
        0.177,
        "observer: latent heat of a full transformation in duty units (-); Dynalloy F1140 "
        "5.78 cal/g over 0.2 cal/(g C) x 164 K per unit duty",
    )
    transformation_span_deg: float = knob(
        105.0,
        "observer: joint angle of a full transformation (deg); 4 % of 0.2 m over a 4 mm "
        "moment arm is 115 deg, less the tendon and wire stretch (measured 105)",
    )
    network: NetworkKind = knob(  # noqa: RUF009 (a Literal alias, not a call)
        "generalised", "'generalised' (Eq. 1-10) or 'mlp' (the plain-MLP baseline)"
    )
    mlp_hidden: int = knob(30, "hidden tanh units of the timing MLP (mlp only)")
    mlp_edge_hidden: int = knob(8, "hidden tanh units of the edge MLP (mlp only)")
    mlp_learning_rate: float = knob(0.05, "SGD step size of the MLPs (mlp only)")
    seed: int = knob(0, "seed of the networks' initialisation")

    def __post_init__(self) -> None:
        owner = "PWMConfig"
        check_range(owner, "control_period_s", self.control_period_s, 1e-3, 1.0)
        check_range(owner, "move_duty", self.move_duty, 0.05, 1.0)
        check_range(owner, "settle_s", self.settle_s, 0.0, 10.0)
        check_range(owner, "max_angle_deg", self.max_angle_deg, 1.0, 180.0)
        for name in ("angle_knots", "edge_knots"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 2):
                raise UserError(f"{owner}: {name}={value!r} must be an integer of at least 2")
        check_range(owner, "drive_range", self.drive_range, 1e-3, 1.0)
        for name in ("learning_rate", "edge_learning_rate"):
            check_range(owner, name, getattr(self, name), 0.0, 0.33)
        check_range(owner, "edge_common_mode", self.edge_common_mode, 0.0, 1.0)
        check_range(owner, "edge_global_share", self.edge_global_share, 0.0, 1.0)
        check_range(owner, "heat_edge_init", self.heat_edge_init, 0.0, 1.0)
        check_range(owner, "cool_edge_init", self.cool_edge_init, 0.0, self.heat_edge_init)
        check_range(owner, "hold_fraction", self.hold_fraction, 0.0, 1.0)
        check_range(owner, "min_net_drive", self.min_net_drive, 1e-3, 1.0)
        check_range(owner, "onset_deg", self.onset_deg, 1e-3, 10.0)
        check_range(owner, "onset_lag", self.onset_lag, 0.0, 0.2)
        check_range(owner, "drift_deg", self.drift_deg, 1e-3, 10.0)
        check_range(owner, "reading_median_ticks", self.reading_median_ticks, 1, 50)
        check_range(owner, "max_corrections", self.max_corrections, 0, 10)
        check_range(owner, "correction_tolerance_deg", self.correction_tolerance_deg, 0.01, 90)
        check_range(owner, "correction_delay_s", self.correction_delay_s, 0.0, 60.0)
        check_range(owner, "cold_threshold", self.cold_threshold, 0.0, 1.0)
        check_range(owner, "max_move_s", self.max_move_s, 0.01, 60.0)
        check_range(owner, "time_constant_s", self.time_constant_s, 0.01, 100.0)
        check_range(owner, "resistance_drop", self.resistance_drop, 0.0, 0.9)
        check_range(owner, "latent_duty", self.latent_duty, 0.0, 1.0)
        check_range(owner, "transformation_span_deg", self.transformation_span_deg, 1.0, 360.0)
        check_choice(owner, "network", self.network, ("generalised", "mlp"))
        check_range(owner, "mlp_hidden", self.mlp_hidden, 1, 4096)
        check_range(owner, "mlp_edge_hidden", self.mlp_edge_hidden, 1, 4096)
        check_range(owner, "mlp_learning_rate", self.mlp_learning_rate, 0.0, 10.0)


# --------------------------------------------------------------------------- networks
class MLPNetwork(nn.Module):
    """Plain one-hidden-layer tanh MLP on inputs scaled to [−1, 1] (the baseline)."""

    def __init__(
        self, low: Sequence[float], high: Sequence[float], hidden: int, out: int, seed: int
    ):
        super().__init__()
        gen = torch.Generator().manual_seed(seed)
        self.register_buffer("low", torch.tensor(low, dtype=torch.float64))
        self.register_buffer("high", torch.tensor(high, dtype=torch.float64))
        self.hidden = nn.Linear(len(low), hidden, dtype=torch.float64)
        self.out = nn.Linear(hidden, out, dtype=torch.float64)
        with torch.no_grad():
            for p in self.parameters():
                p.copy_((torch.rand(p.shape, generator=gen, dtype=torch.float64) * 2 - 1) * 0.5)

    low: Tensor
    high: Tensor

    def forward(self, x: Tensor) -> Tensor:
        """(batch, in) -> (batch, out)."""
        scaled = 2.0 * (x - self.low) / (self.high - self.low) - 1.0
        return self.out(torch.tanh(self.hidden(scaled.clamp(-1.0, 1.0))))


def parameter_count(net: nn.Module) -> int:
    """Number of trainable parameters."""
    return int(sum(p.numel() for p in net.parameters() if p.requires_grad))


def _fit_prior(
    net: nn.Module, prior: nn.Module, low: Sequence[float], high: Sequence[float], seed: int
) -> None:
    """Fit ``net`` to the function of ``prior`` on random inputs (Adam, full batch)."""
    gen = torch.Generator().manual_seed(seed)
    lo, hi = torch.tensor(low, dtype=torch.float64), torch.tensor(high, dtype=torch.float64)
    x = lo + (hi - lo) * torch.rand(2048, len(low), generator=gen, dtype=torch.float64)
    with torch.no_grad():
        target = prior(x)
    opt = torch.optim.Adam(net.parameters(), lr=0.01)
    for _ in range(600):
        opt.zero_grad()
        loss = ((net(x) - target) ** 2).mean()
        loss.backward()
        opt.step()


def _train_columns(
    net: nn.Module,
    x: Tensor,
    targets: Tensor,
    weights: Tensor,
    *,
    rule: Literal["eq10", "sgd"],
    learning_rate: float,
) -> None:
    """One training step towards ``targets`` (batch, out) weighted per entry by ``weights``.

    The error of entry (b, j) counts with weight w_bj (0: not trained); "eq10" is the seed's
    explicit rule on the weighted error, "sgd" the same loss descended by autograd.
    """
    if rule == "eq10":
        assert isinstance(net, GeneralisedNetwork)
        with torch.no_grad():
            pred = net(x)
        eq10_update(net, x, pred + weights * (targets - pred), learning_rate)
        return
    net.zero_grad()
    loss = (weights * (net(x) - targets) ** 2).sum()
    loss.backward()
    with torch.no_grad():
        for p in net.parameters():
            if p.grad is not None:
                p.sub_(learning_rate * p.grad)


# --------------------------------------------------------------------------- controller
class Controller(Protocol):
    """What ``run_control`` drives: a reference setter and a 50 Hz duty law."""

    batch: int
    n_actuators: int

    def set_reference(self, reference_rad: ArrayLike, angles_rad: FloatArray) -> None:
        """New references (rad, broadcast to (batch, n_actuators))."""

    def step(self, angles_rad: FloatArray) -> FloatArray:
        """Duty (0–1) for the next control period from the measured angles (rad)."""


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
        self._fit_mlp_prior = fit_prior
        top = cfg.max_angle_deg * DEG
        setup = actuator_setup(
            batch, n_actuators, limits_rad, actuator_names, default_upper_rad=top
        )
        self.batch, self.n_actuators = batch, n_actuators
        self.shape, self.limits_rad, self.actuator_names = setup
        self.learning = True
        self._span = cfg.transformation_span_deg * DEG
        self.timing_low = (0.0, 0.0, -cfg.drive_range)
        self.timing_high = (top, top, cfg.drive_range)
        self.timing_network, self.edge_network = self._build_networks()
        self.rule: Literal["eq10", "sgd"] = "eq10" if cfg.network == "generalised" else "sgd"
        self._observer = _observer_args(cfg)
        # step()'s masks: settled, newly settled, creep, droop, onset (scratch, per tick)
        self._masks = np.zeros((5, batch, n_actuators), dtype=bool)
        self.reset()

    # -------------------------------------------------------------- networks
    def _prior_timing(self) -> GeneralisedNetwork:
        """The generalised timing network with its physical prior (see module notes)."""
        cfg = self.config
        n_out = N_KINDS * self.n_actuators
        net = GeneralisedNetwork(
            (3, n_out),
            input_low=list(self.timing_low),
            input_high=list(self.timing_high),
            knots=cfg.angle_knots,
            seed=cfg.seed,
        )
        top = cfg.max_angle_deg * DEG
        layer = net.layer(0)
        kn = layer.knots
        # Prior, s: an up move takes 0.6 s per 100 deg at full duty (Dynalloy: ~1 s for the
        # full stroke at the rated current) plus 2.4 s per unit of u below the heating
        # edge; a down move 1.2 s per 100 deg plus 5 s per unit of u above the cooling edge
        # (cooling at ~35 K/s near the edges versus heating at ~60 K/s).
        # With normalise_by_drive the network gives pulse x net drive: the prior times the
        # net drive at the initial edges and half transformation.
        drive_up = cfg.move_duty / (1.0 - 0.5 * cfg.resistance_drop) - cfg.heat_edge_init
        drive_down = cfg.cool_edge_init
        with torch.no_grad():
            b = torch.zeros_like(layer.consequents)
            for kind in range(N_KINDS):
                up = kind in (UU, UD, COLD, CU)
                d, rate = (1.0, 0.6 / top) if up else (-1.0, 1.2 / top)
                scale = (drive_up if up else drive_down) if cfg.normalise_by_drive else 1.0
                cols = [a * N_KINDS + kind for a in range(self.n_actuators)]
                b[0, cols, :] = scale * (-d * rate * kn[0] + (0.05 if up else 0.1))
                b[1, cols, :] = scale * d * rate * kn[1]
                b[2, cols, :] = scale * torch.clamp(-d * kn[2], min=0.0) * (2.4 if up else 5.0)
            layer.consequents.copy_(b)
        return net

    def _prior_edges(self) -> GeneralisedNetwork:
        cfg = self.config
        net = GeneralisedNetwork(
            (2, N_EDGES * self.n_actuators),
            input_low=[0.0, -1.0],
            input_high=[cfg.max_angle_deg * DEG, 1.0],
            knots=cfg.edge_knots,
            seed=cfg.seed + 100,
        )
        layer = net.layer(0)
        with torch.no_grad():
            b = torch.zeros_like(layer.consequents)
            for edge in range(N_EDGES):
                cols = [a * N_EDGES + edge for a in range(self.n_actuators)]
                b[0, cols, :] = (
                    cfg.heat_edge_init if edge in (HEAT_UP, HEAT_DOWN) else cfg.cool_edge_init
                )
            layer.consequents.copy_(b)
        return net

    def _build_networks(self) -> tuple[nn.Module, nn.Module]:
        cfg = self.config
        timing, edges = self._prior_timing(), self._prior_edges()
        if cfg.network == "generalised":
            return timing, edges
        # the MLP baseline starts from the same prior function, fitted by Adam
        mlp_t = MLPNetwork(
            self.timing_low, self.timing_high, cfg.mlp_hidden, N_KINDS * self.n_actuators, cfg.seed
        )
        if self._fit_mlp_prior:
            _fit_prior(mlp_t, timing, self.timing_low, self.timing_high, cfg.seed)
        edge_low, edge_high = (0.0, -1.0), (cfg.max_angle_deg * DEG, 1.0)
        mlp_e = MLPNetwork(
            edge_low, edge_high, cfg.mlp_edge_hidden, N_EDGES * self.n_actuators, cfg.seed + 100
        )
        if self._fit_mlp_prior:
            _fit_prior(mlp_e, edges, edge_low, edge_high, cfg.seed + 100)
        return mlp_t, mlp_e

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

    # -------------------------------------------------------------- evaluation helpers
    def _martensite_estimate(self, angle_rad: FloatArray) -> FloatArray:
        return 1.0 - _clip01(angle_rad / self._span)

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
        x = torch.as_tensor(np.stack([angle, np.zeros_like(angle)], axis=1))
        with torch.no_grad():
            out = self.edge_network(x).numpy().reshape(len(a), self.n_actuators, N_EDGES)
        return out[np.arange(len(a)), a]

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
        x = torch.as_tensor(np.stack([theta, ref, drive], axis=1))
        with torch.no_grad():
            out = self.timing_network(x).numpy()
        self.network_evaluations += len(b)
        rate = self._net_drive(up, theta, edges[np.arange(len(b)), edge])
        self.start_rate[b, a] = rate
        pulse = np.clip(
            out[np.arange(len(b)), a * N_KINDS + kind] / rate, 0.0, self.config.max_move_s
        )
        direction = np.where(up, 1, -1)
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
        self.hold_duty[b, a] = self._hold_for(b, a, ref, direction)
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
        col = a * N_KINDS + self.kind[b, a]
        drive = self.start_drive[b, a]
        pulse = self.pulse_s[b, a] * self.start_rate[b, a]  # the output: pulse x net drive
        replanned = np.isfinite(self.onset_drive[b, a])
        if replanned.any():
            br, ar = b[replanned], a[replanned]
            rest = (self.pulse_s[br, ar] - self.onset_pulse_s[br, ar]) * self.onset_rate[br, ar]
            b, a = np.concatenate([b, br]), np.concatenate([a, ar])
            col = np.concatenate([col, col[replanned]])
            drive = np.concatenate([drive, self.onset_drive[br, ar]])
            pulse = np.concatenate([pulse, rest])
        x = torch.as_tensor(np.stack([self.start_angle_rad[b, a], angles[b, a], drive], axis=1))
        n_out = N_KINDS * self.n_actuators
        targets = torch.zeros(len(b), n_out, dtype=torch.float64)
        weights = torch.zeros(len(b), n_out, dtype=torch.float64)
        counts = np.bincount(col, minlength=n_out)
        rows = torch.arange(len(b))
        targets[rows, col] = torch.as_tensor(pulse)
        # several samples for one output (hands, or start and onset) count as their average
        weights[rows, col] = torch.as_tensor(1.0 / counts[col])
        _train_columns(
            self.timing_network, x, targets, weights, rule=self.rule, learning_rate=self._rate()
        )

    def _rate(self, edges: bool = False) -> float:
        cfg = self.config
        if self.rule == "sgd":
            return cfg.mlp_learning_rate
        return cfg.edge_learning_rate if edges else cfg.learning_rate

    def _learn_edges(
        self,
        b: NDArray[np.int64],
        a: NDArray[np.int64],
        angle: FloatArray,
        edge: NDArray[np.int64],
        value: FloatArray,
    ) -> None:
        """Train the edge network: ``value`` for edge ``edge`` at ``angle``; the other three
        edges move by ``edge_common_mode`` of the same change."""
        if not self.learning or len(b) == 0:
            return
        n_out = N_EDGES * self.n_actuators
        x = torch.as_tensor(np.stack([angle, np.zeros_like(angle)], axis=1))
        rows = torch.arange(len(b))
        col = torch.as_tensor(a * N_EDGES + edge)
        counts = np.bincount(a, minlength=self.n_actuators)
        if self.config.edge_global_share > 0.0:
            # an ambient change moves every edge of a wire alike: that share of the mean
            # measured change shifts the actuator's edges at all angles first
            with torch.no_grad():
                change = (torch.as_tensor(value) - self.edge_network(x)[rows, col]).numpy()
            mean = np.bincount(a, weights=change, minlength=self.n_actuators)
            shift = self.config.edge_global_share * mean / np.maximum(counts, 1)
            self._shift_edges(np.repeat(shift, N_EDGES))
        with torch.no_grad():
            pred = self.edge_network(x)
        change = torch.as_tensor(value) - pred[rows, col]
        targets = pred.clone()
        weights = torch.zeros(len(b), n_out, dtype=torch.float64)
        per = torch.as_tensor(1.0 / counts[a])
        for e in range(N_EDGES):
            cols = torch.as_tensor(a * N_EDGES + e)
            targets[rows, cols] = pred[rows, cols] + self.config.edge_common_mode * change
            weights[rows, cols] = per
        targets[rows, col] = torch.as_tensor(value)
        _train_columns(
            self.edge_network,
            x,
            targets,
            weights,
            rule=self.rule,
            learning_rate=self._rate(edges=True),
        )

    def _shift_edges(self, shift: FloatArray) -> None:
        """Add ``shift`` (duty units, one per edge-network output) at every angle: the
        consequents of the constant second input (generalised) or the output bias (MLP)."""
        net = self.edge_network
        with torch.no_grad():
            delta = torch.as_tensor(shift)
            if isinstance(net, GeneralisedNetwork):
                # every consequent of the constant second input: its memberships sum to 1
                # (Ruspini), so each output moves by exactly ``shift``
                net.layer(0).consequents[1].add_(delta[:, None])
            else:
                assert isinstance(net, MLPNetwork)
                net.out.bias.add_(delta)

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
            b, a = np.nonzero(onset)
            kind = self.kind[b, a]
            edge = np.where(kind == COLD, HEAT_DOWN, self._edge_of(kind, self.start_arrival[b, a]))
            value = self.z[b, a] - cfg.onset_lag * self.direction[b, a]
            self._learn_edges(b, a, self.start_angle_rad[b, a], edge, value)
            self.onset_seen[b, a] = True
            if cfg.replan_at_onset:
                # the wire is at its edge now: the rest of the pulse from u measured here
                theta0 = self.start_angle_rad[b, a]
                drive = self.z[b, a] - self._edges_at(b, a, theta0)[np.arange(len(b)), edge]
                x = torch.as_tensor(np.stack([theta0, self.aim_rad[b, a], drive], axis=1))
                with torch.no_grad():
                    out = self.timing_network(x).numpy()
                self.network_evaluations += len(b)
                up = self.direction[b, a] > 0
                edge_now = self._edges_at(b, a, theta0)[np.arange(len(b)), edge]
                rate = self._net_drive(up, theta0, edge_now)
                rest = out[np.arange(len(b)), a * N_KINDS + kind] / rate
                self.onset_rate[b, a] = rate
                self.remaining_s[b, a] = np.clip(rest, 0.0, cfg.max_move_s)
                self.onset_drive[b, a] = drive
                self.onset_pulse_s[b, a] = self.pulse_s[b, a]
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
            cfg.move_duty,
            *self._observer,
        )
        return duty


# --------------------------------------------------------------------------- the loop
@dataclasses.dataclass(frozen=True)
class Segment:
    """Hold one reference (rad, broadcast to (batch, n_actuators)) for ``duration_s``."""

    duration_s: float
    reference_rad: float | FloatArray


@dataclasses.dataclass
class SegmentResult:
    """What happened during one segment (angles in rad, energy in J)."""

    reference_rad: FloatArray  # (batch, n_actuators)
    final_angle_rad: FloatArray  # (batch, n_actuators), at the end of the segment
    # (batch, n_actuators): when the angle last entered the band; NaN if outside at the end
    settling_s: FloatArray
    energy_j: FloatArray  # (batch,): electrical energy of all the hand's wires
    moves: FloatArray  # (batch, n_actuators): moves started (PWM controllers; else 0)
    ambient_c: float  # mean ambient during the segment (C)

    @property
    def error_deg(self) -> FloatArray:
        """Final angle − reference (deg)."""
        return np.degrees(self.final_angle_rad - self.reference_rad)


@dataclasses.dataclass
class ControlTrace:
    """Per-segment results and, when recorded, the 50 Hz series of hand 0."""

    segments: list[SegmentResult]
    time_s: FloatArray
    angle_rad: FloatArray  # (ticks, n_actuators)
    duty: FloatArray  # (ticks, n_actuators)
    reference_rad: FloatArray  # (ticks, n_actuators)
    ambient_c: FloatArray  # (ticks,)
    end_time_s: float
    # (ticks, n_actuators): what the controller saw (hand 0) at the start of each tick
    # (time_s - period), NaN readings replaced by the held last valid measurement
    measured_rad: FloatArray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))
    # (batch, n_actuators): ticks at which the measurement was missing (NaN) and held
    missing_ticks: FloatArray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))


#: ``measure(angles_true_rad (batch, n_actuators), t_s) -> angles seen (rad, NaN = missing)``
MeasureFn = Callable[[FloatArray, float], FloatArray]


def staircase(
    desired_deg: Sequence[float] = tuple(range(10, 100, 10)),
    *,
    step_s: float = 4.0,
    rest_s: float = 8.0,
) -> list[Segment]:
    """Fig. 11's protocol: rest (wires off), then each desired angle for ``step_s``."""
    if step_s <= 0 or rest_s < 0:
        raise UserError(f"step_s={step_s!r} must be > 0 and rest_s={rest_s!r} >= 0")
    out = [Segment(rest_s, 0.0)] if rest_s > 0 else []
    out.extend(Segment(step_s, math.radians(d)) for d in desired_deg)
    return out


def run_control(
    controller: Controller,
    hand: SMAHand,
    segments: Sequence[Segment],
    ambient_c: float | Callable[[float], float],
    *,
    start_time_s: float = 0.0,
    band_deg: float = 1.0,
    record: bool = False,
    measure: MeasureFn | None = None,
) -> ControlTrace:
    """Drive ``hand`` with ``controller`` through ``segments`` (thermal model at the hand's
    ``dt_s``, control at the controller's period).

    ``ambient_c``: a temperature (C) or a function of the scenario time (s, counted from
    ``start_time_s``), read once per control period. ``band_deg``: the settling band.

    ``measure(angles_true_rad, t_s)``: what the controller sees, called once per control
    period (and at each reference change) with the hand's true actuated angles (batch,
    n_actuators) and the scenario time t_s of that reading; it returns an array of the same
    shape (rad). A NaN entry means "no measurement" (e.g. a marker the camera lost): the
    controller is then given that actuator's last valid measurement (held; before any
    valid one, the true angle at the start of the run: the hand starts from a known pose).
    ``None`` (the default) is the ground truth. Errors, settling and energy in the result
    are always of the true angles.
    """
    period = float(getattr(getattr(controller, "config", None), "control_period_s", 0.02))
    dt = hand.config.wire.dt_s
    n_sub = round(period / dt)
    if n_sub < 1 or abs(n_sub * dt - period) > 1e-9:
        raise UserError(f"control period {period!r} s is not a whole number of {dt!r} s steps")
    if hand.batch != controller.batch or hand.n_actuators != controller.n_actuators:
        raise UserError("controller and hand differ in batch or number of actuators")
    ambient = ambient_c if callable(ambient_c) else (lambda _t, c=float(ambient_c): c)
    band = band_deg * DEG
    t = start_time_s
    results: list[SegmentResult] = []
    series: dict[str, list[object]] = {
        "t": [],
        "angle": [],
        "seen": [],
        "duty": [],
        "ref": [],
        "amb": [],
    }
    angles = hand.actuated_angles_rad
    held = angles.copy()  # the last valid measurement per actuator
    missing = np.zeros(angles.shape)

    def observe(true_rad: FloatArray, t_s: float) -> FloatArray:
        """The measured angles, NaN entries replaced by the held last valid ones."""
        nonlocal held
        if measure is None:
            return true_rad
        seen = np.asarray(measure(true_rad.copy(), t_s), dtype=np.float64)
        if seen.shape != true_rad.shape:
            raise UserError(
                f"measure returned shape {seen.shape}, expected {true_rad.shape} (batch, "
                "n_actuators)"
            )
        if bool(np.isinf(seen).any()):
            raise UserError("measure returned an infinite angle (use NaN for a missing one)")
        gone = np.isnan(seen)
        missing[gone] += 1
        held = np.where(gone, held, seen)
        return held.copy()

    for seg in segments:
        n_ticks = round(seg.duration_s / period)
        controller.set_reference(seg.reference_rad, observe(angles, t))
        ref = np.broadcast_to(np.asarray(seg.reference_rad, dtype=np.float64), angles.shape)
        energy0 = hand.wires.energy_j.sum(axis=1)
        moves0 = np.array(getattr(controller, "moves", np.zeros(angles.shape)), dtype=np.float64)
        last_out = np.zeros(angles.shape)  # time (from the segment start) of the last tick outside
        amb_sum = 0.0
        for k in range(n_ticks):
            amb = check_temperature("ambient_c", ambient(t))
            seen = observe(angles, t)
            duty = controller.step(seen)
            angles = hand.advance(duty, amb, n_sub)
            t += period
            amb_sum += amb if isinstance(amb, float) else float(np.mean(amb))
            outside = np.abs(angles - ref) > band
            last_out = np.where(outside, (k + 1) * period, last_out)
            if record:
                series["t"].append(t)
                series["angle"].append(angles[0].copy())
                series["seen"].append(seen[0].copy())
                series["duty"].append(np.asarray(duty)[0].copy())
                series["ref"].append(ref[0].copy())
                series["amb"].append(float(np.mean(amb)))
        settled = np.abs(angles - ref) <= band
        moves1 = np.array(getattr(controller, "moves", np.zeros(angles.shape)), dtype=np.float64)
        results.append(
            SegmentResult(
                reference_rad=np.array(ref),
                final_angle_rad=angles.copy(),
                settling_s=np.where(settled, last_out, np.nan),
                energy_j=hand.wires.energy_j.sum(axis=1) - energy0,
                moves=moves1 - moves0,
                ambient_c=amb_sum / max(n_ticks, 1),
            )
        )
    n_act = angles.shape[1]

    def stack(key: str, width: int) -> FloatArray:
        return np.array(series[key]) if series[key] else np.zeros((0, width))

    return ControlTrace(
        segments=results,
        time_s=np.array(series["t"]),
        angle_rad=stack("angle", n_act),
        duty=stack("duty", n_act),
        reference_rad=stack("ref", n_act),
        ambient_c=np.array(series["amb"]),
        end_time_s=t,
        measured_rad=stack("seen", n_act),
        missing_ticks=missing,
    )
