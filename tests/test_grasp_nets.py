"""The three networks of Matsuoka 1995 and the bandit baselines: exact, hand-computed
updates, a tiny task each must learn, seeded determinism and state round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from neuromanip.errors import UserError
from neuromanip.nets.competitive import CompetitiveConfig, CompetitiveLayer
from neuromanip.nets.rpn import (
    N_GRASP_ACTIONS,
    ClassifiedRPN,
    MultiLayerRPN,
    RPNConfig,
    SoftmaxPolicyGradient,
    ThompsonSampling,
    reward_from_slip,
    select_proportional,
    selection_probabilities,
)
from neuromanip.nets.slip_mlp import SlipMLP, SlipNetConfig, train_adam, train_backprop

# --- competitive layer (hardness) --------------------------------------------------------


def test_competitive_updates_by_hand() -> None:
    layer = CompetitiveLayer.from_weight(torch.tensor([[0.0, 0.0], [1.0, 1.0]]))
    # x = (0.2, 0.4): distances 0.447 and 1.0 → neuron 0 wins; w0 += 0.5 (x − w0).
    assert layer.update(torch.tensor([0.2, 0.4]), 0.5) == 0
    torch.testing.assert_close(
        layer.weight, torch.tensor([[0.1, 0.2], [1.0, 1.0]], dtype=torch.float64)
    )
    # x = (0.9, 0.8): neuron 1 wins; w1 = (1, 1) + 0.5 ((0.9, 0.8) − (1, 1)) = (0.95, 0.9).
    assert layer.update(torch.tensor([0.9, 0.8]), 0.5) == 1
    torch.testing.assert_close(
        layer.weight, torch.tensor([[0.1, 0.2], [0.95, 0.9]], dtype=torch.float64)
    )
    assert layer(torch.tensor([[0.0, 0.1], [2.0, 2.0]])).tolist() == [0, 1]
    d = layer.distances(torch.tensor([[0.1, 0.2]]))
    assert d[0, 0] == 0.0 and d[0, 1] == pytest.approx(math.hypot(0.85, 0.7))


def test_competitive_layer_finds_three_clusters_and_accepts_a_new_neuron() -> None:
    rng = np.random.default_rng(0)
    centres = np.array([[0.1, 0.1], [0.5, 0.9], [0.9, 0.2]])
    x = torch.as_tensor(np.vstack([c + 0.01 * rng.standard_normal((10, 2)) for c in centres]))
    gen = torch.Generator().manual_seed(1)
    drawn = CompetitiveLayer(n_inputs=2, n_neurons=3)
    drawn.init_from_samples(x, gen)  # random initial weights are distinct training inputs
    assert all(any(torch.equal(w, row) for row in x) for w in drawn.weight)
    assert len({tuple(w.tolist()) for w in drawn.weight}) == 3
    # One neuron started in each cluster's region ends at its centre.
    layer = CompetitiveLayer.from_weight(torch.tensor([[0.3, 0.3], [0.5, 0.6], [0.7, 0.2]]))
    errors = layer.fit(x, epochs=100, learning_rate=0.1, generator=gen)
    assert errors[-1] < 0.02 < errors[0]
    np.testing.assert_allclose(layer.weight.numpy(), centres, atol=0.02)
    new = layer.add_neuron(torch.tensor([0.9, 0.9]))
    assert new == 3 and layer(torch.tensor([[0.88, 0.91]])).tolist() == [3]
    with pytest.raises(UserError, match="at least as many inputs"):
        CompetitiveLayer(n_inputs=2, n_neurons=40).init_from_samples(x, gen)


def test_competitive_training_is_seeded() -> None:
    x = torch.rand(20, 2, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    weights = []
    for _ in range(2):
        layer = CompetitiveLayer()
        gen = torch.Generator().manual_seed(4)
        layer.init_from_samples(x, gen)
        layer.fit(x, epochs=5, learning_rate=0.05, generator=gen)
        weights.append(layer.weight.clone())
    torch.testing.assert_close(weights[0], weights[1], rtol=0, atol=0)
    assert CompetitiveConfig().n_neurons == 6 and CompetitiveConfig().epochs == 500


# --- slip network (back-propagation) ------------------------------------------------------


def _zero_net(n_in: int = 1, hidden: tuple[int, ...] = (1, 1)) -> SlipMLP:
    net = SlipMLP(n_in, hidden)
    with torch.no_grad():
        for p in net.parameters():
            p.zero_()
    return net


def test_backprop_step_by_hand() -> None:
    """All-zero 1–1–1–1 net, x = 1, t = 1, η = 1: every unit outputs σ(0) = 0.5.

    Output δ3 = (0.5 − 1) 0.5 (1 − 0.5) = −0.125; ΔW3 = −η h2 δ3 = +0.0625, Δb3 = +0.125.
    δ2 = δ3 W3 (before the update, 0) σ' = 0, so the hidden layers do not move.
    """
    net = _zero_net()
    sse = net.backprop_step(torch.tensor([[1.0]]), torch.tensor([1.0]), 1.0)
    assert sse == pytest.approx(0.25)
    assert net.w(2).item() == pytest.approx(0.0625) and net.b(2).item() == pytest.approx(0.125)
    for layer in (0, 1):
        assert net.w(layer).item() == 0.0 and net.b(layer).item() == 0.0


def test_backprop_step_equals_gradient_descent_on_half_sse() -> None:
    gen = torch.Generator().manual_seed(0)
    net = SlipMLP(6, (6, 6), generator=gen)
    x = torch.randint(0, 2, (9, 6), generator=gen).double()
    t = torch.randint(0, 2, (9,), generator=gen).double()
    before = {k: v.detach().clone() for k, v in net.named_parameters()}
    loss = 0.5 * ((net(x) - t) ** 2).sum()
    grads = dict(zip(before, torch.autograd.grad(loss, list(net.parameters())), strict=True))
    net.backprop_step(x, t, 1.01)
    for name, param in net.named_parameters():
        torch.testing.assert_close(
            param.detach(), before[name] - 1.01 * grads[name], rtol=0, atol=1e-12
        )


def test_the_paper_network_learns_a_slip_table_to_sse_0006() -> None:
    # Six 2-level inputs (fingers at t and t + 0.28 s): contact lost → slip.
    x = torch.tensor(
        [
            [1, 1, 1, 1, 1, 1],
            [1, 1, 1, 0, 0, 0],
            [1, 1, 1, 0, 1, 1],
            [0, 1, 1, 0, 1, 1],
            [0, 0, 0, 0, 0, 0],
            [1, 1, 1, 0, 0, 1],
        ],
        dtype=torch.float64,
    )
    t = torch.tensor([0, 1, 1, 0, 1, 1], dtype=torch.float64)
    net = SlipMLP(6, (6, 6), generator=torch.Generator().manual_seed(3))
    run = train_backprop(net, x, t, SlipNetConfig(max_epochs=20000))
    assert run.converged_epoch is not None and run.sse[-1] <= 0.006
    assert net.sse(x, t) <= 0.006
    assert ((net(x) > 0.5).double() == t).all()


def test_slip_network_state_round_trip_and_seeding() -> None:
    a = SlipMLP(6, (6, 6), generator=torch.Generator().manual_seed(9))
    b = SlipMLP(6, (6, 6), generator=torch.Generator().manual_seed(9))
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        torch.testing.assert_close(pa, pb, rtol=0, atol=0)
    c = SlipMLP(6, (6, 6))
    c.load_state_dict(a.state_dict())
    x = torch.rand(4, 6, dtype=torch.float64)
    torch.testing.assert_close(a(x), c(x), rtol=0, atol=0)
    assert a.sizes == (6, 6, 6, 1)


def test_adam_detector_learns_a_threshold() -> None:
    gen = torch.Generator().manual_seed(0)
    x = torch.rand(200, 4, generator=gen, dtype=torch.float64)
    t = (x[:, 0] - x[:, 2] > 0.2).double()
    net = SlipMLP(4, (8,), generator=gen)
    losses = train_adam(net, x, t, epochs=400, learning_rate=0.03)
    assert losses[-1] < 0.2 * losses[0]
    assert ((net(x) > 0.5).double() == t).double().mean() > 0.95


# --- reinforced probability networks ------------------------------------------------------


def test_boltzmann_selector_by_hand() -> None:
    p = selection_probabilities(np.array([1.0, 0.5, 0.5]), "boltzmann", 0.5)
    e = np.exp([2.0, 1.0, 1.0])
    np.testing.assert_allclose(p, e / e.sum())
    np.testing.assert_allclose(selection_probabilities(np.full(8, 0.5), "boltzmann", 0.05), 1 / 8)
    with pytest.raises(UserError, match="selector"):
        RPNConfig(selector="greedy")


def test_reward_and_selector() -> None:
    assert reward_from_slip(0.0) == 1.0 and reward_from_slip(1.0) == -1.0
    assert reward_from_slip(0.25) == 0.5
    p = selection_probabilities(np.array([0.5, 0.25, 0.25, 0.0]))
    np.testing.assert_allclose(p, [0.5, 0.25, 0.25, 0.0])
    np.testing.assert_allclose(selection_probabilities(np.zeros(4)), 0.25)
    rng = np.random.default_rng(0)
    draws = np.bincount(
        [select_proportional(np.array([0.6, 0.3, 0.1]), rng) for _ in range(20000)], minlength=3
    )
    np.testing.assert_allclose(draws / 20000, [0.6, 0.3, 0.1], atol=0.015)


def sig(w: float) -> float:
    return 1.0 / (1.0 + math.exp(-w))


def test_classified_rpn_update_rule_by_hand() -> None:
    """Steps 6–7 with one epoch: RC = M + β r unclipped, Δw = η β r M (1 − M)."""
    rpn = ClassifiedRPN(3, RPNConfig(learning_rate=5.0, damping=1.0, epochs_per_iteration=1))
    np.testing.assert_allclose(rpn.probabilities(1), 1 / 8)  # equal probability at the start
    # Success (r = +1): M = 0.5, RC = 1.5, Δw = 5 · (1.5 − 0.5) · 0.25 = 1.25.
    rpn.update(1, 3, +1.0)
    assert rpn.weight[1, 3] == pytest.approx(1.25)
    # Slip (r = −1) on another action: RC = −0.5, Δw = −1.25.
    rpn.update(1, 5, -1.0)
    assert rpn.weight[1, 5] == pytest.approx(-1.25)
    # A second success: M = σ(1.25), RC = M + 1, Δw = 5 · 1 · M (1 − M).
    m = sig(1.25)
    rpn.update(1, 3, +1.0)
    assert rpn.weight[1, 3] == pytest.approx(1.25 + 5 * m * (1 - m))
    # Nothing else moved; other classes untouched.
    assert np.count_nonzero(rpn.weight) == 2 and not rpn.weight[[0, 2]].any()
    # Small β: RC = 0.5 + 0.1, Δw = 5 · 0.1 · 0.25 = 0.125.
    small = ClassifiedRPN(1, RPNConfig(learning_rate=5.0, damping=0.1, epochs_per_iteration=1))
    small.update(0, 0, 1.0)
    assert small.weight[0, 0] == pytest.approx(0.125)
    assert small.add_class() == 1 and small.weight.shape == (2, N_GRASP_ACTIONS)
    # The beyond-the-seed clip: RC = min(1.5, 1) = 1, Δw = 5 · 0.5 · 0.25 = 0.625.
    clipped = ClassifiedRPN(
        1, RPNConfig(learning_rate=5.0, damping=1.0, epochs_per_iteration=1, clip_target=True)
    )
    clipped.update(0, 0, 1.0)
    assert clipped.weight[0, 0] == pytest.approx(0.625)


def test_rpn_update_from_hand_set_weights() -> None:
    """Hand-set merits (0.5, 0.75, 0.25, …), the selector, and two epochs on a fixed RC."""
    rpn = ClassifiedRPN(1, RPNConfig(learning_rate=1.0, damping=2.0, epochs_per_iteration=2))
    rpn.weight[0, :3] = [0.0, math.log(3.0), -math.log(3.0)]
    np.testing.assert_allclose(rpn.merits(0)[:3], [0.5, 0.75, 0.25])
    # Proportional: Σ M = 0.5 + 0.75 + 0.25 + 5 · 0.5 = 4.
    np.testing.assert_allclose(rpn.probabilities(0)[:3], [0.125, 0.1875, 0.0625])
    # S(x) = 0.2 → r = 0.6 → RC = 0.75 + 2 · 0.6 = 1.95 for action 1.
    r = reward_from_slip(0.2)
    assert r == pytest.approx(0.6)
    rpn.update(0, 1, r)
    w1 = math.log(3.0) + 1.0 * (1.95 - 0.75) * 0.75 * 0.25  # epoch 1: + 0.225
    m1 = sig(w1)
    w2 = w1 + (1.95 - m1) * m1 * (1 - m1)  # epoch 2, same RC
    assert rpn.weight[0, 1] == pytest.approx(w2, rel=1e-12)
    assert rpn.weight[0, 0] == 0.0 and rpn.weight[0, 2] == pytest.approx(-math.log(3.0))


def test_one_epoch_sees_only_eta_times_beta_and_several_epochs_separate_them() -> None:
    """Why ``epochs_per_iteration`` > 1: Figure 7's (β 0.1, η 5) and (β 5, η 0.1) panels
    differ in the seed; with a single epoch the two give the same weights to the last bit."""

    def weights(eta: float, beta: float, epochs: int) -> np.ndarray:
        rpn = ClassifiedRPN(
            1,
            RPNConfig(
                learning_rate=eta, damping=beta, epochs_per_iteration=epochs, selector="boltzmann"
            ),
        )
        rng = np.random.default_rng(3)
        for _ in range(12):
            a = rpn.select(0, rng)
            rpn.update(0, a, 1.0 if a in (2, 6) else -1.0)
        return rpn.weight[0].copy()

    np.testing.assert_allclose(weights(5.0, 0.1, 1), weights(0.1, 5.0, 1), rtol=1e-12)
    left, middle = weights(5.0, 0.1, 10), weights(0.1, 5.0, 10)
    assert np.abs(left - middle).max() > 0.1
    # Small β: each iteration pulls M at most 0.1 towards RC, so weights stay small.
    assert np.abs(left).max() < np.abs(middle).max()


def test_two_actions_one_always_slips() -> None:
    """Two actions, a0 always slips (r = −1), a1 always holds (r = +1): η = β = 5, one
    epoch: once each has been tried, M = σ(∓6.25) and P(a1) = σ(6.25) = 0.99807 exactly
    (proportional); every seeded run is past 97.5 % as soon as it has tried both."""
    for seed in range(20):
        rpn = ClassifiedRPN(
            1, RPNConfig(learning_rate=5.0, damping=5.0, epochs_per_iteration=1), n_actions=2
        )
        rng = np.random.default_rng(seed)
        tried: set[int] = set()
        iterations = 0
        while len(tried) < 2:
            a = rpn.select(0, rng)
            rpn.update(0, a, 1.0 if a == 1 else -1.0)
            tried.add(a)
            iterations += 1
            assert iterations < 40
        p = rpn.probabilities(0)[1]
        assert p >= 0.975
        if iterations == 2:  # each tried exactly once
            assert p == pytest.approx(sig(6.25) / (sig(6.25) + sig(-6.25)), rel=1e-12)
            assert p == pytest.approx(0.998073, abs=1e-6)


@pytest.mark.parametrize(
    ("selector", "epochs", "within"), [("boltzmann", 10, 10), ("proportional", 10, 25)]
)
def test_classified_rpn_learns_the_only_rewarded_action(
    selector: str, epochs: int, within: int
) -> None:
    """One of 8 actions holds: P(it) ≥ 97.5 % within ``within`` grasps in every seeded run
    (proportional needs every slipping action tried once; Boltzmann does not)."""
    for seed in range(10):
        rpn = ClassifiedRPN(
            1,
            RPNConfig(
                learning_rate=5.0, damping=5.0, epochs_per_iteration=epochs, selector=selector
            ),
        )
        rng = np.random.default_rng(seed)
        for _ in range(within):
            a = rpn.select(0, rng)
            rpn.update(0, a, 1.0 if a == 6 else -1.0)
        assert rpn.probabilities(0)[6] >= 0.975, seed


def test_the_clip_makes_beta_above_one_inert() -> None:
    """With ``clip_target`` (not the seed) β = 1 and β = 5 give the same weights."""

    def weights(beta: float, clip: bool = True) -> np.ndarray:
        rpn = ClassifiedRPN(1, RPNConfig(learning_rate=5.0, damping=beta, clip_target=clip))
        for a, r in ((0, 1.0), (1, -1.0), (0, 1.0)):
            rpn.update(0, a, r)
        return rpn.weight[0]

    np.testing.assert_array_equal(weights(1.0), weights(5.0))
    assert weights(5.0)[0] > 0 > weights(5.0)[1]  # the updates did happen
    # The seed's unclipped RC: a larger β reinforces more strongly.
    assert weights(5.0, clip=False)[0] > weights(1.0, clip=False)[0] > weights(1.0)[0]


def test_multilayer_rpn_starts_equal_and_backpropagates_rc() -> None:
    prototypes = np.array([[0.1, 0.4], [0.05, 0.6]])
    ml = MultiLayerRPN(
        prototypes,
        RPNConfig(learning_rate=1.0, damping=1.0),
        generator=torch.Generator().manual_seed(0),
    )
    np.testing.assert_allclose(ml.merits(0), 0.5)
    np.testing.assert_allclose(ml.merits(1), 0.5)
    x = ml.inputs(0)
    assert x.shape == (8, 10) and x[3, 2 + 3] == 1 and x[3, :2].tolist() == [0.1, 0.4]
    before = ml.merits(0)[2]
    ml.update(0, 2, +1.0)
    assert ml.merits(0)[2] > before
    assert ml.add_class(np.array([0.3, 0.3])) == 2 and ml.merits(2).shape == (8,)
    # The update back-propagates ½ (RC − M)² on the chosen input row.
    ref = MultiLayerRPN(
        prototypes,
        RPNConfig(learning_rate=1.0, damping=1.0),
        generator=torch.Generator().manual_seed(0),
    )
    with torch.no_grad():
        m = float(ref.net(ref.inputs(0)[2:3])[0])
    for _ in range(
        RPNConfig().epochs_per_iteration
    ):  # ``epochs`` steps towards the fixed RC = M + β r
        ref.net.backprop_step(ref.inputs(0)[2:3], torch.tensor([m + 1.0]), 1.0)
    np.testing.assert_allclose(ml.merits(0), ref.merits(0), atol=1e-12)


# --- bandit baselines --------------------------------------------------------------------


def test_thompson_update_and_probabilities() -> None:
    ts = ThompsonSampling(2)
    np.testing.assert_allclose(ts.probabilities(0), 1 / 8, atol=1e-3)
    ts.update(0, 2, 0.5)  # s = (0.5 + 1) / 2 = 0.75
    assert ts.alpha[0, 2] == 1.75 and ts.beta[0, 2] == 1.25
    ts.alpha[1] = [1, 2, 3, 1, 1, 5, 1, 1]
    ts.beta[1] = [1, 1, 1, 2, 3, 1, 1, 1]
    rng = np.random.default_rng(0)
    draws = rng.beta(ts.alpha[1], ts.beta[1], size=(200000, 8)).argmax(axis=1)
    np.testing.assert_allclose(
        ts.probabilities(1), np.bincount(draws, minlength=8) / 200000, atol=0.005
    )


def test_softmax_policy_gradient_by_hand() -> None:
    pg = SoftmaxPolicyGradient(1, step=0.5)
    pg.update(0, 1, 1.0)  # the first reward is its own baseline: no change
    np.testing.assert_allclose(pg.preference[0], 0.0)
    assert pg.baseline[0] == 1.0
    pg.update(0, 2, -1.0)  # advantage −2, π uniform 1/8
    expected = np.full(8, -0.5 * -2.0 * (1 / 8))
    expected[2] = 0.5 * -2.0 * (1 - 1 / 8)
    np.testing.assert_allclose(pg.preference[0], expected)
    assert pg.baseline[0] == 0.0


@pytest.mark.parametrize("make", [lambda: ThompsonSampling(1), lambda: SoftmaxPolicyGradient(1)])
def test_bandits_learn_the_only_rewarded_action(make) -> None:  # type: ignore[no-untyped-def]
    learner = make()
    rng = np.random.default_rng(2)
    for _ in range(200):
        a = learner.select(0, rng)
        learner.update(0, a, 1.0 if a == 4 else -1.0)
    assert learner.probabilities(0)[4] > 0.9


def test_network_configs_declare_their_ranges() -> None:
    """The ranges live on the fields (nets.config) with the old one-line messages."""
    from neuromanip.nets.config import RPNConfig as LightRPNConfig

    assert LightRPNConfig is RPNConfig
    with pytest.raises(UserError, match=r"CompetitiveConfig: epochs=-1 is outside the allowed"):
        CompetitiveConfig(epochs=-1)
    with pytest.raises(UserError, match=r"SlipNetConfig: init_range=11\.0 is outside"):
        SlipNetConfig(init_range=11.0)
    with pytest.raises(UserError, match=r"RPNConfig: temperature=0\.0 is outside"):
        RPNConfig(temperature=0.0)
    with pytest.raises(ValueError, match="needs positive widths"):
        SlipNetConfig(hidden=(6, 0))
