"""Generalised (fuzzy-neuron) networks: Ruspini partition, piecewise linearity, clamping,
Eq. 10 against autograd, a small learning task, save/load and bad input."""

import copy
import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from neuromanip.errors import UserError
from neuromanip.nets.generalised import (
    GeneralisedLayer,
    GeneralisedNetConfig,
    GeneralisedNetwork,
    eq10_update,
    squared_error,
    uniform_knots,
)

F64 = torch.float64


@st.composite
def knot_vectors(draw: st.DrawFn) -> list[float]:
    """Strictly increasing knot vectors of 2–9 knots with gaps of at least 1e-3."""
    start = draw(st.floats(-100.0, 100.0))
    gaps = draw(st.lists(st.floats(1e-3, 10.0), min_size=1, max_size=8))
    knots = [start]
    for gap in gaps:
        knots.append(knots[-1] + gap)
    return knots


def _random_layer(knots: list[float], n_in: int, n_out: int, seed: int) -> GeneralisedLayer:
    layer = GeneralisedLayer(n_in, n_out, knots=knots)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        layer.consequents.copy_(torch.randn(layer.consequents.shape, generator=gen, dtype=F64))
    return layer


@settings(max_examples=60, deadline=None)
@given(knot_vectors(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20))
def test_partition_sums_to_one_everywhere_in_range(knots: list[float], where: list[float]) -> None:
    layer = GeneralisedLayer(1, 1, knots=knots)
    x = torch.tensor([[knots[0] + f * (knots[-1] - knots[0])] for f in where], dtype=F64)
    a = layer.memberships(x)[:, 0, :]
    torch.testing.assert_close(a.sum(dim=1), torch.ones(len(where), dtype=F64), rtol=0, atol=1e-12)
    assert bool((a >= 0).all())
    # at most two non-zero memberships, and they are neighbours
    nonzero = a > 0
    assert int(nonzero.sum(dim=1).max()) <= 2
    for row in nonzero:
        idx = torch.nonzero(row).flatten()
        assert idx.numel() == 0 or int(idx.max() - idx.min()) <= 1


@settings(max_examples=40, deadline=None)
@given(knot_vectors())
def test_membership_is_one_at_its_own_knot(knots: list[float]) -> None:
    layer = GeneralisedLayer(1, 1, knots=knots)
    a = layer.memberships(torch.tensor(knots, dtype=F64)[:, None])[:, 0, :]
    torch.testing.assert_close(a, torch.eye(len(knots), dtype=F64), rtol=0, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(knot_vectors(), st.integers(0, 10_000), st.floats(0.0, 1.0), st.integers(0, 2))
def test_single_layer_is_piecewise_linear_between_knots(
    knots: list[float], seed: int, frac: float, which: int
) -> None:
    # Between adjacent knots the output is the linear interpolation of the knot outputs;
    # the midpoint gives their mean. Other inputs are held fixed.
    layer = _random_layer(knots, 3, 2, seed)
    gen = torch.Generator().manual_seed(seed + 1)
    base = knots[0] + torch.rand(1, 3, generator=gen, dtype=F64) * (knots[-1] - knots[0])
    t = seed % (len(knots) - 1)
    lo, hi = knots[t], knots[t + 1]

    def at(value: float) -> torch.Tensor:
        x = base.clone()
        x[0, which] = value
        return layer(x).detach()

    y_lo, y_hi = at(lo), at(hi)
    # rounding of x inside a narrow segment far from 0 moves w by ~eps |x| / (hi − lo)
    scale = 1.0 + float(y_lo.abs().max() + y_hi.abs().max())
    tol = 8 * 2.2e-16 * scale * (1.0 + max(abs(lo), abs(hi)) / (hi - lo))
    torch.testing.assert_close(at(0.5 * (lo + hi)), 0.5 * (y_lo + y_hi), rtol=0, atol=tol)
    x_frac = lo + frac * (hi - lo)
    lam = (x_frac - lo) / (hi - lo)
    expected = (1 - lam) * y_lo + lam * y_hi
    torch.testing.assert_close(at(x_frac), expected, rtol=0, atol=tol)


@settings(max_examples=50, deadline=None)
@given(knot_vectors(), st.floats(1e-6, 1e6), st.booleans(), st.integers(0, 10_000))
def test_out_of_range_inputs_are_clamped(
    knots: list[float], beyond: float, above: bool, seed: int
) -> None:
    net = GeneralisedNetwork(
        (2, 3, 1), input_low=knots[0], input_high=knots[-1], knots=[len(knots), 4], seed=seed
    )
    edge = knots[-1] if above else knots[0]
    inside = torch.tensor([[edge, 0.5 * (knots[0] + knots[-1])]], dtype=F64)
    outside = inside.clone()
    outside[0, 0] += beyond if above else -beyond
    assert torch.equal(net(outside), net(inside))
    # and no gradient flows through a clamped input
    x = outside.clone().requires_grad_(True)
    net(x).sum().backward()
    assert x.grad is not None and float(x.grad[0, 0]) == 0.0


def test_output_at_knots_is_the_sum_of_consequents() -> None:
    # hand-set consequents: Y_j(k_{0,t0}, k_{1,t1}) = B_{0,j,t0} + B_{1,j,t1}, exactly
    layer = GeneralisedLayer(2, 2, knots=[0.0, 1.0, 3.0])
    b = torch.tensor(
        [[[1.0, 2.0, 4.0], [0.5, -1.0, 0.0]], [[10.0, 20.0, 30.0], [-3.0, 3.0, 6.0]]], dtype=F64
    )
    with torch.no_grad():
        layer.consequents.copy_(b)
    x = torch.tensor([[0.0, 3.0], [1.0, 0.0], [2.0, 0.5]], dtype=F64)
    expected = torch.tensor(
        [[1.0 + 30.0, 0.5 + 6.0], [2.0 + 10.0, -1.0 - 3.0], [3.0 + 15.0, -0.5 + 0.0]], dtype=F64
    )
    assert torch.equal(layer(x), expected)
    # Eq. 6: ∂Y_j/∂X_i is the slope of the active segment: at x = (2, 0.5) input 0 is on
    # [1, 3] (slopes (4 − 2)/2 and (0 + 1)/2), input 1 on [0, 1] (slopes 10 and 6)
    grad = layer.input_gradient(x)
    assert torch.equal(grad[2], torch.tensor([[1.0, 0.5], [10.0, 6.0]], dtype=F64))


def test_input_gradient_equals_autograd() -> None:
    layer = _random_layer([-1.0, -0.2, 0.3, 1.0], 3, 4, seed=7)
    x = torch.rand(6, 3, generator=torch.Generator().manual_seed(8), dtype=F64) * 2 - 1
    x.requires_grad_(True)
    jac = torch.autograd.functional.jacobian(lambda v: layer(v), x)  # (6, 4, 6, 3)
    ours = layer.input_gradient(x.detach())  # (6, 3, 4)
    diag = torch.stack([jac[b, :, b, :].t() for b in range(6)])
    torch.testing.assert_close(ours, diag, rtol=0, atol=1e-14)


@pytest.mark.parametrize("sizes", [(1, 1), (2, 3), (2, 4, 3), (3, 5, 4, 2)])
def test_eq10_update_equals_an_autograd_sgd_step(sizes: tuple[int, ...]) -> None:
    torch.manual_seed(0)
    net = GeneralisedNetwork(sizes, input_low=-2.0, input_high=2.0, knots=5, seed=3)
    gen = torch.Generator().manual_seed(1)
    x = torch.rand(7, sizes[0], generator=gen, dtype=F64) * 4.6 - 2.3  # some clamped
    target = torch.randn(7, sizes[-1], generator=gen, dtype=F64)
    lr = 0.05
    explicit = copy.deepcopy(net)
    loss_explicit = eq10_update(explicit, x, target, lr)
    # autograd: plain gradient descent on the summed squared error
    opt = torch.optim.SGD(net.parameters(), lr=lr)
    opt.zero_grad()
    loss = squared_error(net(x), target)
    loss.backward()
    opt.step()
    assert float(loss_explicit) == pytest.approx(float(loss.detach()), rel=1e-14)
    for a, b in zip(net.parameters(), explicit.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-14)
    # and the step changed something
    assert not torch.equal(net.layer(0).consequents, GeneralisedNetwork(
        sizes, input_low=-2.0, input_high=2.0, knots=5, seed=3
    ).layer(0).consequents)  # fmt: skip


def test_learns_a_nonlinear_function_online_with_eq10() -> None:
    # One neuron, one input, 17 knots on [0, 1]: per-sample Eq. 10 fits sin(2πx) to the
    # accuracy of piecewise-linear interpolation (max error h²/8·max|f''| = 0.0096).
    net = GeneralisedNetwork((1, 1), input_low=0.0, input_high=1.0, knots=17, seed=0)
    gen = torch.Generator().manual_seed(0)
    for _ in range(3000):
        x = torch.rand(1, 1, generator=gen, dtype=F64)
        eq10_update(net, x, torch.sin(2 * math.pi * x), 0.25)
    grid = torch.linspace(0.0, 1.0, 501, dtype=F64)[:, None]
    with torch.no_grad():
        err = (net(grid) - torch.sin(2 * math.pi * grid)).abs()
    assert float(err.max()) < 0.02  # measured 0.016
    assert float(err.pow(2).mean().sqrt()) < 0.01  # measured 0.0045


def test_two_layer_network_learns_a_nonlinear_function() -> None:
    # Fig. 7 shape 1-6-1, 7 knots per input: y = sin(2πx) on [0, 1], Adam, seeded.
    net = GeneralisedNetwork((1, 6, 1), input_low=0.0, input_high=1.0, knots=7, seed=0)
    x = torch.linspace(0.0, 1.0, 201, dtype=F64)[:, None]
    y = torch.sin(2 * math.pi * x)
    opt = torch.optim.Adam(net.parameters(), lr=0.02)
    for _ in range(800):
        opt.zero_grad()
        loss = squared_error(net(x), y) / x.shape[0]
        loss.backward()
        opt.step()
    with torch.no_grad():
        rms = float((net(x) - y).pow(2).mean().sqrt())
    assert rms < 0.01, rms  # measured 0.0029


def test_initial_hidden_outputs_stay_inside_the_hidden_range() -> None:
    net = GeneralisedNetwork((4, 16, 16, 2), input_low=-1.0, input_high=1.0, knots=5, seed=2)
    x = torch.rand(256, 4, generator=torch.Generator().manual_seed(0), dtype=F64) * 2 - 1
    with torch.no_grad():
        hidden_layers = net.activations(x)[1:-1]
    for hidden in hidden_layers:
        assert float(hidden.abs().max()) < 1.0


def test_seeded_init_and_state_dict_round_trip() -> None:
    cfg = GeneralisedNetConfig(hidden=(5,), knots=6, seed=11)
    a = GeneralisedNetwork.from_config(
        cfg, in_features=2, out_features=3, input_low=0, input_high=2
    )
    b = GeneralisedNetwork.from_config(
        cfg, in_features=2, out_features=3, input_low=0, input_high=2
    )
    c = GeneralisedNetwork((2, 5, 3), input_low=0.0, input_high=2.0, knots=6, seed=12)
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)
    assert not torch.equal(a.layer(0).consequents, c.layer(0).consequents)
    c.load_state_dict(a.state_dict())  # knots travel as buffers
    x = torch.rand(9, 2, generator=torch.Generator().manual_seed(5), dtype=F64) * 2
    assert torch.equal(a(x), c(x))
    assert torch.equal(c.layer(0).knots, uniform_knots(0.0, 2.0, 6, n_inputs=2))


def test_per_input_ranges() -> None:
    layer = GeneralisedLayer(2, 1, knots=3, low=[0.0, -10.0], high=[1.0, 10.0])
    assert layer.knots.tolist() == [[0.0, 0.5, 1.0], [-10.0, 0.0, 10.0]]


def test_bad_input_is_refused() -> None:
    with pytest.raises(UserError, match="strictly increasing"):
        GeneralisedLayer(1, 1, knots=[0.0, 1.0, 1.0])
    with pytest.raises(UserError, match="strictly increasing"):
        GeneralisedLayer(1, 1, knots=[0.0, 2.0, 1.0])
    with pytest.raises(UserError, match="finite"):
        GeneralisedLayer(1, 1, knots=[0.0, float("nan"), 1.0])
    with pytest.raises(UserError, match="at least 2"):
        GeneralisedLayer(1, 1, knots=1)
    with pytest.raises(UserError, match="strictly increasing"):
        GeneralisedLayer(1, 1, knots=3, low=1.0, high=1.0)
    layer = GeneralisedLayer(2, 1)
    with pytest.raises(UserError, match="NaN"):
        layer(torch.tensor([[0.0, float("nan")]], dtype=F64))
    with pytest.raises(UserError, match="shape"):
        layer(torch.zeros(3, dtype=F64))
    with pytest.raises(UserError, match="knots"):
        GeneralisedNetwork((1, 2, 1), knots=[3, 3, 3])
    with pytest.raises(UserError, match="hidden"):
        GeneralisedNetConfig(hidden=(0,))


@pytest.mark.parametrize("sizes", [(3, 5), (2, 4, 3)])
def test_evaluate_numpy_equals_forward_within_rounding(sizes: tuple[int, ...]) -> None:
    from neuromanip.nets.generalised import evaluate_numpy

    net = GeneralisedNetwork(sizes, input_low=-1.0, input_high=2.0, knots=5, seed=7)
    with torch.no_grad():
        for layer in net.layers:
            layer.consequents.normal_(generator=torch.Generator().manual_seed(1))
    x = torch.linspace(-1.5, 2.5, 41, dtype=torch.float64)[:, None].repeat(1, sizes[0])
    x[:, 0] = x[:, 0].flip(0)  # clamped below and above, knots hit exactly
    with torch.no_grad():
        expected = net(x).numpy()
    np.testing.assert_allclose(evaluate_numpy(net, x.numpy()), expected, rtol=0, atol=1e-12)
    with pytest.raises(UserError, match="contains NaN"):
        evaluate_numpy(net, np.full((1, sizes[0]), np.nan))
    with pytest.raises(UserError, match="must have shape"):
        evaluate_numpy(net, np.zeros((2, sizes[0] + 1)))
