"""The PWM controller's two networks and the physical prior they start from.

``timing`` maps (start angle rad, target angle rad, u) to the pulse length (s) — times the
net drive when ``normalise_by_drive`` (duty·s) — for each (actuator, kind of move): column
``actuator * N_KINDS + kind``. ``edges`` maps (angle rad, 0) to the four hysteresis edges
(duty units) of each actuator: column ``actuator * N_EDGES + edge``. The generalised
networks get the prior as their consequents; the MLP baseline (``nets.tanh_mlp``) is fitted
to the same prior function by Adam (``fit_prior``).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from neuromanip.control.pwm.config import (
    COLD,
    CU,
    DEG,
    HEAT_DOWN,
    HEAT_UP,
    N_EDGES,
    N_KINDS,
    UD,
    UU,
    PWMConfig,
)
from neuromanip.nets.generalised import GeneralisedNetwork
from neuromanip.nets.tanh_mlp import MLPNetwork as MLPNetwork


def parameter_count(net: nn.Module) -> int:
    """Number of trainable parameters."""
    return int(sum(p.numel() for p in net.parameters() if p.requires_grad))


def timing_bounds(cfg: PWMConfig) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The timing network's input range: (start angle rad, target angle rad, u)."""
    top = cfg.max_angle_deg * DEG
    return (0.0, 0.0, -cfg.drive_range), (top, top, cfg.drive_range)


def prior_timing(cfg: PWMConfig, n_actuators: int) -> GeneralisedNetwork:
    """The generalised timing network with its physical prior (the numbers: below)."""
    low, high = timing_bounds(cfg)
    n_out = N_KINDS * n_actuators
    net = GeneralisedNetwork(
        (3, n_out),
        input_low=list(low),
        input_high=list(high),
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
            cols = [a * N_KINDS + kind for a in range(n_actuators)]
            b[0, cols, :] = scale * (-d * rate * kn[0] + (0.05 if up else 0.1))
            b[1, cols, :] = scale * d * rate * kn[1]
            b[2, cols, :] = scale * torch.clamp(-d * kn[2], min=0.0) * (2.4 if up else 5.0)
        layer.consequents.copy_(b)
    return net


def onset_seconds_per_rad(cfg: PWMConfig) -> float:
    """The onset scheme's prior speed: seconds per rad of the rest of a move at the approach
    drive. Heat arrives at approach_drive/τ (duty units per s) and a full transformation
    (transformation_span_deg) takes the A_s..A_f width plus the latent heat (duty units)."""
    z_per_rad = (cfg.transformation_width + cfg.latent_duty) / (cfg.transformation_span_deg * DEG)
    return z_per_rad * cfg.time_constant_s / cfg.approach_drive


def prior_timing_onset(cfg: PWMConfig, n_actuators: int) -> GeneralisedNetwork:
    """The one-layer timing network of the onset scheme with its prior: the rest of a move
    from the angle at its onset to the target takes |target − onset angle| ×
    ``onset_seconds_per_rad`` at the approach drive (flat in u)."""
    low, high = timing_bounds(cfg)
    net = GeneralisedNetwork(
        (3, N_KINDS * n_actuators),
        input_low=list(low),
        input_high=list(high),
        knots=cfg.angle_knots,
        seed=cfg.seed,
    )
    layer = net.layer(0)
    kn = layer.knots
    rate = onset_seconds_per_rad(cfg)
    with torch.no_grad():
        b = torch.zeros_like(layer.consequents)
        if cfg.physical_prior:
            for kind in range(N_KINDS):
                d = 1.0 if kind in (UU, UD, COLD, CU) else -1.0
                cols = [a * N_KINDS + kind for a in range(n_actuators)]
                b[0, cols, :] = -d * rate * kn[0]
                b[1, cols, :] = d * rate * kn[1]
        layer.consequents.copy_(b)
    return net


def multilayer_timing(
    cfg: PWMConfig, n_actuators: int, prior: nn.Module, *, fit: bool = True
) -> GeneralisedNetwork:
    """The seed's multi-layer generalised network (Figs. 7 and 10: 3 inputs ->
    ``timing_hidden`` generalised neurons -> the outputs), fitted to the one-layer prior's
    function by Adam when ``physical_prior`` and ``fit`` (else its seeded start)."""
    low, high = timing_bounds(cfg)
    net = GeneralisedNetwork(
        (3, cfg.timing_hidden, N_KINDS * n_actuators),
        input_low=list(low),
        input_high=list(high),
        knots=(cfg.angle_knots, 7),
        out_low=0.0,
        out_high=1.0,
        seed=cfg.seed,
    )
    if cfg.physical_prior and fit:
        fit_prior(net, prior, low, high, cfg.seed)
    return net


def prior_edges(cfg: PWMConfig, n_actuators: int) -> GeneralisedNetwork:
    """The generalised edge network at the initial edges (flat in the angle)."""
    net = GeneralisedNetwork(
        (2, N_EDGES * n_actuators),
        input_low=[0.0, -1.0],
        input_high=[cfg.max_angle_deg * DEG, 1.0],
        knots=cfg.edge_knots,
        seed=cfg.seed + 100,
    )
    layer = net.layer(0)
    with torch.no_grad():
        b = torch.zeros_like(layer.consequents)
        for edge in range(N_EDGES):
            cols = [a * N_EDGES + edge for a in range(n_actuators)]
            b[0, cols, :] = (
                cfg.heat_edge_init if edge in (HEAT_UP, HEAT_DOWN) else cfg.cool_edge_init
            )
        layer.consequents.copy_(b)
    return net


def fit_prior(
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


def build_networks(
    cfg: PWMConfig, n_actuators: int, *, fit_mlp_prior: bool = True
) -> tuple[nn.Module, nn.Module]:
    """(timing, edges) networks of ``cfg.network``, both starting from the prior;
    ``fit_mlp_prior=False`` leaves the MLP baseline's and the multi-layer timing network
    at their seeded start (for networks loaded next)."""
    onset = cfg.move_scheme == "onset"
    timing = prior_timing_onset(cfg, n_actuators) if onset else prior_timing(cfg, n_actuators)
    if not onset and not cfg.physical_prior:
        with torch.no_grad():
            timing.layer(0).consequents.zero_()
    edges = prior_edges(cfg, n_actuators)
    if cfg.network == "generalised":
        if cfg.timing_hidden:
            return multilayer_timing(cfg, n_actuators, timing, fit=fit_mlp_prior), edges
        return timing, edges
    # the MLP baseline starts from the same prior function, fitted by Adam
    timing_low, timing_high = timing_bounds(cfg)
    mlp_t = MLPNetwork(timing_low, timing_high, cfg.mlp_hidden, N_KINDS * n_actuators, cfg.seed)
    if fit_mlp_prior:
        fit_prior(mlp_t, timing, timing_low, timing_high, cfg.seed)
    edge_low, edge_high = (0.0, -1.0), (cfg.max_angle_deg * DEG, 1.0)
    mlp_e = MLPNetwork(
        edge_low, edge_high, cfg.mlp_edge_hidden, N_EDGES * n_actuators, cfg.seed + 100
    )
    if fit_mlp_prior:
        fit_prior(mlp_e, edges, edge_low, edge_high, cfg.seed + 100)
    return mlp_t, mlp_e
