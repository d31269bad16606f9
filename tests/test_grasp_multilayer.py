"""The multiple-hidden-layer RPN that learns (``nets.ml_rpn``) and its new-class
experiment (``studies.grasp.new_class``): hand-computed updates, equal merits at the
start, a new class that keeps every weight, the seed-literal network's collapse against
``MLRPN`` on a toy world, the criterion's count, the mirrored new class, checkpoints."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
import torch

from neuromanip.nets.competitive import CompetitiveLayer
from neuromanip.nets.ml_rpn import MLRPN, Loss, MLRPNConfig
from neuromanip.nets.rpn import N_GRASP_ACTIONS, MultiLayerRPN, RPNConfig
from neuromanip.rl.grasp_policy import load_grasp_policy, save_grasp_policy
from neuromanip.studies.grasp.config import GraspStudyConfig
from neuromanip.studies.grasp.ground_truth import GroundTruth
from neuromanip.studies.grasp.multilayer import multilayer_study
from neuromanip.studies.grasp.new_class import first_reaching, meet_late
from neuromanip.studies.grasp.replay import REPLAY_DRAWS, Replay

A = N_GRASP_ACTIONS
PROTOTYPES = np.array([[0.29, 0.36], [0.14, 0.41], [0.07, 0.48]])


def _sigmoid(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z))


def test_one_update_of_the_action_head_by_hand() -> None:
    # H(x) = (0.5, -1) unscaled, one tanh hidden unit, output 3 wired to it with weight 1.
    cfg = MLRPNConfig(
        design="action_head",
        hidden=(1,),
        standardise=False,
        learning_rate=1.0,
        damping=0.25,
        epochs_per_iteration=1,
    )
    net = MLRPN(np.array([[0.5, -1.0]]), cfg)
    net.layers[0][0][:] = [[2.0], [0.5]]
    net.layers[1][0][0, 3] = 1.0
    h = math.tanh(0.5 * 2.0 - 1.0 * 0.5)  # 0.4621
    m = _sigmoid(h)
    assert net.merits(0)[3] == pytest.approx(m)
    assert net.merits(0)[0] == 0.5
    net.update(0, 3, -1.0)  # a slip: RC = M - 0.25, the output's error delta = M - RC = 0.25
    delta_h = 0.25 * 1.0 * (1.0 - h * h)  # back through W_o (before its step) and tanh
    np.testing.assert_allclose(net.layers[1][0][0], [0, 0, 0, 1.0 - 0.25 * h, 0, 0, 0, 0])
    np.testing.assert_allclose(net.layers[1][1], [0, 0, 0, -0.25, 0, 0, 0, 0])
    np.testing.assert_allclose(net.layers[0][0], [[2.0 - 0.5 * delta_h], [0.5 + delta_h]])
    np.testing.assert_allclose(net.layers[0][1], [-delta_h])
    assert delta_h == pytest.approx(0.196612, abs=1e-6)


def test_the_first_update_reaches_only_the_shared_output_layer() -> None:
    # The output layer starts at 0: hidden deltas are 0, so one epoch moves only W_o, b_o:
    # W_o = η β r h_L(a), b_o = η β r (RC = 0.5 + β r inside [0, 1], delta = -β r).
    cfg = MLRPNConfig(learning_rate=0.5, damping=0.4, epochs_per_iteration=1, hidden=(4, 3))
    net = MLRPN(PROTOTYPES, cfg, seed=3)
    hidden_before = [(w.copy(), b.copy()) for w, b in net.layers[:-1]]
    h_last = net.activations(net.inputs(1))[-2][5]
    net.update(1, 5, 1.0)
    for (w, b), (w0, b0) in zip(net.layers[:-1], hidden_before, strict=True):
        np.testing.assert_array_equal(w, w0)
        np.testing.assert_array_equal(b, b0)
    np.testing.assert_allclose(net.layers[-1][0][:, 0], 0.5 * 0.4 * h_last)
    np.testing.assert_allclose(net.layers[-1][1], [0.2])
    # Every action of every class moved by the same shared bias, 0.2, plus its code's overlap.
    codes = net.activations(net.inputs(0))[-2]
    np.testing.assert_allclose(
        net.merits(0), 1 / (1 + np.exp(-(0.2 * codes @ h_last + 0.2))), rtol=1e-12
    )


def test_squared_loss_and_clipping_of_rc() -> None:
    # M = 0.5: squared loss scales delta by M (1 - M) = 0.25; β r = 1.5 is clipped to RC = 1.
    cases: tuple[tuple[Loss, bool, float], ...] = (
        ("correction", True, 0.5),
        ("squared", True, 0.125),
        ("correction", False, 1.5),
    )
    for loss, clip, bias in cases:
        cfg = MLRPNConfig(
            loss=loss, clip_target=clip, damping=1.5, learning_rate=1.0, epochs_per_iteration=1
        )
        net = MLRPN(PROTOTYPES, cfg)
        net.update(0, 2, 1.0)
        assert net.layers[-1][1][0] == pytest.approx(bias), (loss, clip)


@pytest.mark.parametrize("design", ["action_input", "action_head"])
def test_equal_merits_at_start_and_a_new_class_keeps_every_weight(design: str) -> None:
    net = MLRPN(PROTOTYPES, MLRPNConfig(design=design), seed=1)  # type: ignore[arg-type]
    for c in range(3):
        np.testing.assert_allclose(net.merits(c), 0.5)
    rng = np.random.default_rng(0)
    for _ in range(20):
        c = int(rng.integers(3))
        net.update(c, net.select(c, rng), float(rng.choice([-1.0, 1.0])))
    before = net.state()
    merits = [net.merits(c) for c in range(3)]
    assert net.add_class(np.array([0.03, 0.61])) == 3 and net.n_classes == 4
    after = net.state()
    for key, value in before.items():
        if key != "prototypes":
            np.testing.assert_array_equal(after[key], value)
    for c in range(3):
        np.testing.assert_array_equal(net.merits(c), merits[c])
    assert net.merits(3).shape == (A,)


def _toy_reward(cls: int, action: int) -> float:
    """6 of 8 actions slip (r = -1), the two firmest hold (r = +1), as in the study's
    softest classes."""
    return 1.0 if action >= 6 else -1.0


def _learn(learner: Any, rng: np.random.Generator, iterations: int = 15) -> list[float]:
    """Each class in turn, ``iterations`` grasps; P(a holding action) after its last."""
    rates = []
    for c in range(3):
        for _ in range(iterations):
            a = learner.select(c, rng)
            learner.update(c, a, _toy_reward(c, a))
        rates.append(float(learner.probabilities(c)[6:].sum()))
    return rates


def test_the_seed_literal_network_collapses_and_mlrpn_learns() -> None:
    literal, ours = [], []
    for seed in range(4):
        old = MultiLayerRPN(PROTOTYPES, RPNConfig(), generator=torch.Generator().manual_seed(seed))
        literal.append(_learn(old, np.random.default_rng(seed)))
        # η = β = 5, RC unclipped: the sigmoid output saturates, every merit alike (0 or 1)
        assert all(np.ptp(old.merits(c)) < 1e-6 for c in range(3))
        new = MLRPN(PROTOTYPES, MLRPNConfig(), seed=seed)
        ours.append(_learn(new, np.random.default_rng(seed)))
    assert np.mean(literal) < 0.35  # near the uniform choice's 2 of 8
    assert np.mean(ours) > 0.95 and np.min(ours) > 0.85


def test_first_reaching_counts_the_criterion() -> None:
    curve = np.array(
        [
            [0.1, 0.98, 0.99],  # at 1
            [0.975, 0.5, 0.5],  # at 0: the level counts as reached
            [0.1, 0.2, 0.97],  # never
            [0.1, 0.2, 0.99],  # at 2
        ]
    )
    assert first_reaching(curve) == (1.5, 0.75)
    assert first_reaching(curve[2:3]) == (None, 0.0)


class _StubReplay:
    """What ``meet_late`` reads: the pools, the goals, and a grasp that records its action."""

    def __init__(self) -> None:
        self.pool = {0: np.array([0]), 1: np.array([1])}
        mask = np.zeros((2, A), dtype=bool)
        mask[:, 7] = True
        self.goals = {"paper": mask, "no_slip": mask, "optimal": mask}
        self.grasped: list[tuple[int, int]] = []

    def grasp_once(self, obj: int, action: int, rng: np.random.Generator, cost: float) -> float:
        self.grasped.append((obj, action))
        return 1.0


class _Always0:
    """Chooses action 0 with certainty; one class until ``add``."""

    def __init__(self) -> None:
        self.updates: list[tuple[int, int]] = []

    def probabilities(self, cls: int) -> np.ndarray:
        return np.eye(A)[0]

    def select(self, cls: int, rng: np.random.Generator) -> int:
        return 0

    def update(self, cls: int, action: int, reward: float) -> None:
        self.updates.append((cls, action))


@pytest.mark.parametrize("mirror", [False, True])
def test_meet_late_learns_the_others_then_the_held_class(mirror: bool) -> None:
    replay, learner = _StubReplay(), _Always0()
    curve = meet_late(
        learner,
        lambda: 1,
        cast(Replay, replay),
        held=1,
        others=[0],
        iterations=(3, 2),
        rng=np.random.default_rng(0),
        mirror=mirror,
    )
    # 3 grasps of class 0 (learner index 0), then 2 of the held class (index 1).
    assert learner.updates == [(0, 0)] * 3 + [(1, 0)] * 2
    held_action = 7 if mirror else 0  # mirrored: the learner's 0 is the hand's 7
    assert replay.grasped == [(0, 0)] * 3 + [(1, held_action)] * 2
    assert curve.shape == (3, 3)
    np.testing.assert_array_equal(curve, 1.0 if mirror else 0.0)


def test_an_mlrpn_policy_round_trips(tmp_path: Path) -> None:
    weight = torch.tensor(PROTOTYPES, dtype=torch.float64)
    cfg = dataclasses.replace(MLRPNConfig(), design="action_head", hidden=(5, 4))
    rpn = MLRPN(PROTOTYPES, cfg, seed=2)
    rng = np.random.default_rng(1)
    for _ in range(25):
        c = int(rng.integers(3))
        rpn.update(c, rpn.select(c, rng), float(rng.choice([-1.0, 1.0])))
    save_grasp_policy(tmp_path / "ml.safetensors", CompetitiveLayer.from_weight(weight), rpn)
    policy = load_grasp_policy(tmp_path / "ml.safetensors")
    assert isinstance(policy.rpn, MLRPN) and policy.rpn.config == cfg
    for c in range(3):
        np.testing.assert_array_equal(policy.rpn.probabilities(c), rpn.probabilities(c))


def _toy_replay(n_classes: int = 3) -> Replay:
    """A replayed world with one object per class, classified without error, where the
    two firmest actions hold (S = 0, r = +1) and the other six slip (S = 1, r = -1)."""
    holds = np.zeros((n_classes, A), dtype=bool)
    holds[:, 6:] = True
    slip = np.repeat((~holds).reshape(-1, 1).astype(np.float64), REPLAY_DRAWS, axis=1)
    optimal = np.zeros((n_classes, A), dtype=bool)
    optimal[:, 7] = True
    truth = GroundTruth(
        success_rate=holds.astype(np.float64),
        hold_rate=holds.astype(np.float64),
        grip_n=np.zeros((n_classes, A)),
        optimal=np.full(n_classes, 7),
        success_ok=holds,
        no_slip_ok=holds,
        results={},
        trial_slipped=(~holds).reshape(-1),
    )
    return Replay(
        seed=0,
        n_classes=n_classes,
        slip=slip,
        grip=np.zeros_like(slip),
        seen_class=np.repeat(np.arange(n_classes)[:, None], REPLAY_DRAWS, axis=1),
        trial_index={(o, a): np.array([o * A + a]) for o in range(n_classes) for a in range(A)},
        curl_index={o: np.array([o]) for o in range(n_classes)},
        truth=truth,
        pool={c: np.array([c]) for c in range(n_classes)},
        goals={"optimal": optimal, "no_slip": holds, "paper": holds, "paper_top": holds},
    )


def test_multilayer_study_writes_the_flat_keys_on_a_toy_world() -> None:
    replay = _toy_replay()
    config = GraspStudyConfig.smoke(rpn_runs=4)
    classified = RPNConfig(learning_rate=1.0, damping=0.1, selector="boltzmann")
    out = multilayer_study(replay, config, classified, PROTOTYPES, 0.5)
    assert out["classified_paper_optimum_rate_after_15"] == 0.5
    assert out["multilayer_design"] in ("action_input", "action_head")
    rate = out["multilayer_paper_optimum_rate_after_15"]
    assert out["multilayer_minus_classified_paper_optimum_rate"] == pytest.approx(rate - 0.5)
    assert rate > 0.9 and out["multilayer_within_goal_of_classified"] is True
    # The classified RPN's fresh set starts every action at 1/8: 2 holding actions of 8.
    assert out["new_class_classified_paper_optimum_at_start"] == pytest.approx(0.25)
    assert out["new_class_mirrored_classified_paper_optimum_at_start"] == pytest.approx(0.25)
    assert (
        out["classified_new_class_iterations"] is None
        or out["classified_new_class_iterations"] >= 1
    )
    # Every class holds with the same actions: the ML-RPN's kept weights already choose them.
    assert out["multilayer_new_class_iterations"] == 0.0
    assert out["new_class_multilayer_paper_optimum_at_start"] > 0.9
    # Mirrored, the kept weights point at actions that slip: the ML-RPN starts near 0.
    assert out["new_class_mirrored_multilayer_paper_optimum_at_start"] < 0.05
    assert out["new_class_runs"] == 1 and out["new_class_max_iterations"] == 15


# --- MLRPN's hand-written back-propagation against torch.autograd ---------------------


def _torch_reference_step(
    net: MLRPN, cls: int, action: int, reward: float, epochs: int
) -> tuple[list[tuple[torch.Tensor, torch.Tensor]], float]:
    """The same network rebuilt in torch (float64) from ``net.layers``, its input rebuilt
    from the prototypes, and ``epochs`` plain SGD steps (rate η) on the docstring's loss:
    ``correction`` the binary cross-entropy of σ(z) against the fixed RC (dL/dz = M − RC),
    ``squared`` ½ (RC − M)². Returns the stepped layers and RC."""
    cfg = net.config
    head = cfg.design == "action_head"
    protos = torch.tensor(net.prototypes, dtype=torch.float64)
    h = protos[cls]
    if cfg.standardise:
        spread = protos.std(dim=0, unbiased=False)
        h = (h - protos.mean(dim=0)) / torch.where(spread > 0, spread, torch.ones_like(spread))
    if head:
        x = h[None]
    else:
        onehot = torch.zeros(A, dtype=torch.float64)
        onehot[action] = cfg.action_scale
        x = torch.cat([h, onehot])[None]
    column = action if head else 0
    n = len(net.layers)
    layers = [
        (
            torch.tensor(w, dtype=torch.float64, requires_grad=True),
            torch.tensor(b, dtype=torch.float64, requires_grad=(i < n - 1 or cfg.output_bias)),
        )
        for i, (w, b) in enumerate(net.layers)
    ]
    act = torch.tanh if cfg.hidden_activation == "tanh" else torch.sigmoid

    def logit() -> torch.Tensor:
        out = x
        for w, b in layers[:-1]:
            out = act(out @ w + b)
        w, b = layers[-1]
        return (out @ w + b)[0, column]

    with torch.no_grad():
        target = float(torch.sigmoid(logit())) + cfg.damping * reward
    if cfg.clip_target:
        target = min(max(target, 0.0), 1.0)
    rc = torch.tensor(target, dtype=torch.float64)
    params = [p for layer in layers for p in layer if p.requires_grad]
    for _ in range(epochs):
        z = logit()
        if cfg.loss == "correction":
            loss = torch.nn.functional.binary_cross_entropy_with_logits(z, rc)
        else:
            loss = 0.5 * (rc - torch.sigmoid(z)) ** 2
        grads = torch.autograd.grad(loss, params)
        with torch.no_grad():
            for p, g in zip(params, grads, strict=True):
                p -= cfg.learning_rate * g
    return [(w.detach(), b.detach()) for w, b in layers], target


def _randomise_output_layer(net: MLRPN, rng: np.random.Generator) -> None:
    """Non-zero output weights and hidden biases, so that every layer's gradient is
    non-zero (from the zero start only W_o, b_o would move)."""
    for i, (w, b) in enumerate(net.layers):
        if i == len(net.layers) - 1:
            w[:] = rng.normal(0.0, 1.0, w.shape)
            b[:] = rng.normal(0.0, 0.3, b.shape) if net.config.output_bias else 0.0
        else:
            b[:] = rng.normal(0.0, 0.3, b.shape)


def _assert_layers_match(net: MLRPN, ref: list[tuple[torch.Tensor, torch.Tensor]]) -> None:
    for i, ((w, b), (tw, tb)) in enumerate(zip(net.layers, ref, strict=True)):
        np.testing.assert_allclose(w, tw.numpy(), rtol=0, atol=1e-12, err_msg=f"W{i}")
        np.testing.assert_allclose(b, tb.numpy(), rtol=0, atol=1e-12, err_msg=f"b{i}")


_DESIGNS = ("action_input", "action_head")
_ACTIVATIONS = ("tanh", "sigmoid")
_LOSSES = ("correction", "squared")


@pytest.mark.parametrize("loss", _LOSSES)
@pytest.mark.parametrize("activation", _ACTIVATIONS)
@pytest.mark.parametrize("design", _DESIGNS)
@pytest.mark.parametrize("hidden", [(6,), (5, 4), (4, 3, 5)])
def test_one_update_equals_one_torch_sgd_step(
    design: str, activation: str, loss: str, hidden: tuple[int, ...]
) -> None:
    torch.manual_seed(0)
    rng = np.random.default_rng(7)
    cfg = MLRPNConfig(
        design=design,  # type: ignore[arg-type]
        hidden_activation=activation,  # type: ignore[arg-type]
        loss=loss,  # type: ignore[arg-type]
        hidden=hidden,
        learning_rate=0.7,
        damping=0.3,
        epochs_per_iteration=1,
    )
    net = MLRPN(PROTOTYPES, cfg, seed=11)
    _randomise_output_layer(net, rng)
    before = [(w.copy(), b.copy()) for w, b in net.layers]
    for cls, action, reward in ((1, 5, -1.0), (2, 0, 1.0), (0, 3, 0.4)):
        ref, _ = _torch_reference_step(net, cls, action, reward, epochs=1)
        net.update(cls, action, reward)
        _assert_layers_match(net, ref)
    # The check is not vacuous: every layer moved.
    for (w, b), (w0, b0) in zip(net.layers, before, strict=True):
        assert np.abs(w - w0).max() > 1e-6 and np.abs(b - b0).max() > 1e-6


@pytest.mark.parametrize("loss", _LOSSES)
@pytest.mark.parametrize("design", _DESIGNS)
def test_the_first_update_from_the_zero_output_equals_torch(design: str, loss: str) -> None:
    # The constructor's own weights (output layer 0), unchanged.
    torch.manual_seed(0)
    cfg = MLRPNConfig(
        design=design,  # type: ignore[arg-type]
        loss=loss,  # type: ignore[arg-type]
        epochs_per_iteration=1,
    )
    net = MLRPN(PROTOTYPES, cfg, seed=4)
    ref, _ = _torch_reference_step(net, 2, 6, 1.0, epochs=1)
    net.update(2, 6, 1.0)
    _assert_layers_match(net, ref)


@pytest.mark.parametrize(
    ("loss", "output_bias", "clip", "reward"),
    [
        ("correction", False, True, -1.0),
        ("squared", False, True, 1.0),
        ("correction", True, True, 1.0),  # RC clipped at 1
        ("squared", True, True, -1.0),  # RC clipped at 0
        ("correction", True, False, 0.2),
        ("squared", True, False, -0.2),
    ],
)
@pytest.mark.parametrize("activation", _ACTIVATIONS)
@pytest.mark.parametrize("design", _DESIGNS)
def test_several_epochs_on_a_fixed_rc_equal_torch_sgd_steps(
    design: str, activation: str, loss: str, output_bias: bool, clip: bool, reward: float
) -> None:
    torch.manual_seed(0)
    rng = np.random.default_rng(3)
    cfg = MLRPNConfig(
        design=design,  # type: ignore[arg-type]
        hidden_activation=activation,  # type: ignore[arg-type]
        loss=loss,  # type: ignore[arg-type]
        hidden=(5, 4),
        learning_rate=0.4,
        damping=2.0 if clip else 0.5,
        epochs_per_iteration=4,
        output_bias=output_bias,
        clip_target=clip,
    )
    net = MLRPN(PROTOTYPES, cfg, seed=5)
    _randomise_output_layer(net, rng)
    ref, target = _torch_reference_step(net, 1, 2, reward, epochs=4)
    if clip:
        assert target in (0.0, 1.0)
    net.update(1, 2, reward)
    _assert_layers_match(net, ref)
    if not output_bias:
        np.testing.assert_array_equal(net.layers[-1][1], 0.0)
