"""Eq. 4 merging, pruning and layer folding (neuromanip.analysis.merge)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from neuromanip.analysis import (
    fold_layer,
    fold_layers,
    member_network,
    merge_member,
    prune_member,
)
from neuromanip.errors import UserError
from neuromanip.nets import MLPEnsemble


def set_member(net: MLPEnsemble, m: int, weights: list, biases: list) -> None:
    """Hand-set member m: weights (in, out) and biases (out,) per layer."""
    with torch.no_grad():
        for k, (w, b) in enumerate(zip(weights, biases, strict=True)):
            net.weight(k)[m] = torch.as_tensor(w, dtype=torch.float32)
            net.bias(k)[m, 0] = torch.as_tensor(b, dtype=torch.float32)


def outputs(net: MLPEnsemble, m: int, x: np.ndarray) -> np.ndarray:
    """Member m's outputs for inputs (B, in)."""
    xt = torch.as_tensor(x, dtype=torch.float32)[None].expand(net.members, -1, -1)
    with torch.no_grad():
        return net(xt)[m].numpy()


def params(net: MLPEnsemble, k: int) -> tuple[np.ndarray, np.ndarray]:
    return net.weight(k)[0].detach().numpy(), net.bias(k)[0, 0].detach().numpy()


def test_eq4_weights_by_hand() -> None:
    # z0 = relu(x), z1 = relu(2x) = 2·z0; y = 3·z0 + 5·z1 + 0.5 = 13·relu(x) + 0.5.
    net = MLPEnsemble(1, [2], 1, seeds=[0])
    set_member(net, 0, [[[1.0, 2.0]], [[3.0], [5.0]]], [[0.0, 0.0], [0.5]])
    merged = merge_member(net, 0, [[[0, 1]]], [[1.0, 2.0]])
    # γ = (1/3, 2/3). Eq. 4: incoming ω = 1 + 2 = 3; outgoing 3·(1/3) + 5·(2/3) = 13/3.
    assert merged.widths == (1,)
    w0, b0 = params(merged, 0)
    w1, b1 = params(merged, 1)
    np.testing.assert_allclose(w0, [[3.0]], rtol=1e-7)
    np.testing.assert_allclose(b0, [0.0])
    np.testing.assert_allclose(w1, [[13.0 / 3.0]], rtol=1e-7)
    np.testing.assert_allclose(b1, [0.5])
    x = np.linspace(-3, 3, 13)[:, None]
    np.testing.assert_allclose(outputs(merged, 0, x), 13 * np.maximum(x, 0) + 0.5, rtol=1e-6)


def test_silent_member_of_a_mixed_cluster_contributes_nothing() -> None:
    net = MLPEnsemble(1, [2], 1, seeds=[0])
    set_member(net, 0, [[[1.0, -4.0]], [[3.0], [7.0]]], [[0.0, 0.0], [0.0]])
    merged = merge_member(net, 0, [[[0, 1]]], [[2.0, 0.0]])  # neuron 1 never active
    np.testing.assert_allclose(params(merged, 0)[0], [[1.0]])
    np.testing.assert_allclose(params(merged, 1)[0], [[3.0]])


def test_exact_positive_multiples_merge_into_one_neuron_with_identical_outputs() -> None:
    net = MLPEnsemble(3, [4, 3], 2, seeds=[0, 5])
    with torch.no_grad():
        w0, b0 = net.weight(0)[1], net.bias(0)[1]
        b0[0] = torch.tensor([0.1, -0.2, 0.0, 0.3])
        w0[:, 2] = 3.0 * w0[:, 0]  # neuron 2 = 3 × neuron 0 on every input
        b0[0, 2] = 3.0 * b0[0, 0]
        w_in = w0.numpy().copy()
        w_out = net.weight(1)[1].numpy().copy()
    x = np.random.default_rng(1).normal(size=(50, 3))
    merged = merge_member(net, 1, [[[0, 2], [1], [3]], [[0], [1], [2]]], [[1, 1, 3, 1], [1] * 3])
    assert merged.widths == (3, 3)
    np.testing.assert_allclose(outputs(merged, 0, x * 7), outputs(net, 1, x * 7), atol=1e-5)
    # Eq. 4 by hand: incoming ω = w_0 + w_2 = 4·w_0; outgoing γ-weighted: (w_0· + 3 w_2·)/4.
    np.testing.assert_allclose(params(merged, 0)[0][:, 0], 4 * w_in[:, 0], rtol=1e-6)
    np.testing.assert_allclose(params(merged, 1)[0][0], (w_out[0] + 3 * w_out[2]) / 4, rtol=1e-6)


def test_prune_merges_multiples_found_by_the_pipeline() -> None:
    net = MLPEnsemble(3, [6, 5], 2, seeds=[2])
    with torch.no_grad():
        net.weight(0)[0][:, 4] = 2.0 * net.weight(0)[0][:, 1]  # exact in floating point
    obs = np.random.default_rng(2).normal(size=(10, 12, 3))
    result = prune_member(net, 0, obs, 0.0)
    assert result.widths_before == (6, 5)
    assert result.widths_after == (5, 5)
    assert [c.tolist() for c in result.segmentation[0]] == [[0], [1, 4], [2], [3], [5]]
    x = np.random.default_rng(3).normal(size=(200, 3)) * 10
    np.testing.assert_allclose(outputs(result.net, 0, x), outputs(net, 0, x), atol=1e-4)


def test_tau_zero_removes_only_silent_neurons_and_keeps_outputs_on_any_input() -> None:
    net = MLPEnsemble(3, [6, 5, 4], 2, seeds=[0, 1])
    with torch.no_grad():
        for layer, neuron in [(0, 1), (0, 4), (1, 2), (2, 0)]:
            net.weight(layer)[1][:, neuron] = 0.0  # no input reaches it ...
            net.bias(layer)[1, 0, neuron] = -0.5  # ... and it never fires
    rng = np.random.default_rng(4)
    obs = rng.normal(size=(8, 20, 3))
    result = prune_member(net, 1, obs, 0.0)
    assert result.widths_after == (4, 4, 3)
    assert [c.tolist() for c in result.segmentation[0]] == [[0], [1, 4], [2], [3], [5]]
    np.testing.assert_array_equal(result.maxima[0][[1, 4]], [0.0, 0.0])
    for scale in (1.0, 100.0):  # inputs far outside the recorded ones
        x = rng.normal(size=(300, 3)) * scale
        np.testing.assert_allclose(
            outputs(result.net, 0, x), outputs(net, 1, x), rtol=1e-5, atol=1e-5 * scale
        )


def test_all_silent_layer_keeps_one_zero_neuron() -> None:
    net = MLPEnsemble(2, [3, 2], 1, seeds=[0])
    with torch.no_grad():
        net.weight(1)[0].zero_()
        net.bias(1)[0].fill_(-1.0)
        net.bias(2)[0].fill_(0.25)
    result = prune_member(net, 0, np.ones((2, 3, 2)), 0.3)
    assert result.widths_after[1] == 1
    x = np.random.default_rng(5).normal(size=(20, 2))
    np.testing.assert_allclose(outputs(result.net, 0, x), 0.25)


def test_merge_rejects_a_non_partition() -> None:
    net = MLPEnsemble(2, [3], 1, seeds=[0])
    with pytest.raises(UserError, match="partition the 3 neurons"):
        merge_member(net, 0, [[[0, 1], [1, 2]]], [[1.0, 1.0, 1.0]])
    with pytest.raises(UserError, match="maxima must have shape"):
        merge_member(net, 0, [[[0, 1, 2]]], [[1.0, 1.0]])
    with pytest.raises(UserError, match="member 3 out of range"):
        merge_member(net, 3, [[[0, 1, 2]]], [[1.0, 1.0, 1.0]])
    with pytest.raises(UserError, match="tau must be"):
        prune_member(net, 0, np.ones((1, 2, 2)), 1.5)


def test_fold_of_a_never_clipping_layer_is_exact_on_any_input() -> None:
    rng = np.random.default_rng(6)
    net = MLPEnsemble(3, [4, 5], 2, seeds=[0])
    with torch.no_grad():
        net.weight(1)[0] = torch.as_tensor(rng.random((4, 5)), dtype=torch.float32)
        net.bias(1)[0].fill_(0.1)  # inputs ≥ 0, weights ≥ 0, bias > 0: ReLU is identity
    fold = fold_layer(net, 0, 1, rng.normal(size=(40, 3)))
    assert fold.net.widths == (4,)
    assert fold.clipped_fraction == 0.0
    assert fold.max_abs_error < 1e-5
    x = rng.normal(size=(100, 3)) * 50
    np.testing.assert_allclose(outputs(fold.net, 0, x), outputs(net, 0, x), rtol=1e-5, atol=1e-3)


def test_fold_error_by_hand() -> None:
    # y = relu(x); on x ∈ {−1, 2} the gate is identity (mass 4 ≥ 1): y_fold = x.
    net = MLPEnsemble(1, [1], 1, seeds=[0])
    set_member(net, 0, [[[1.0]], [[1.0]]], [[0.0], [0.0]])
    fold = fold_layer(net, 0, 0, np.array([[-1.0], [2.0]]))
    assert fold.net.widths == ()
    assert fold.clipped_fraction == 0.5
    assert fold.max_abs_error == pytest.approx(1.0)
    assert fold.rel_error == pytest.approx(0.5)  # ‖(−1, 0)‖ / ‖(0, 2)‖


def test_fold_layers_greedy_removes_linear_layers_only() -> None:
    rng = np.random.default_rng(7)
    net = MLPEnsemble(2, [6, 5, 4], 1, seeds=[3])
    with torch.no_grad():
        for layer in (1, 2):  # layers 1 and 2 never clip; layer 0 does
            net.weight(layer)[0] = torch.as_tensor(rng.random(net.weight(layer)[0].shape))
            net.bias(layer)[0].fill_(0.2)
    obs = rng.normal(size=(5, 20, 2))
    steps = fold_layers(net, 0, obs, max_rel_error=1e-5)
    assert len(steps) == 2
    assert steps[-1].net.widths == (6,)  # layer 0 clips and stays
    assert all(s.clipped_fraction == 0.0 for s in steps)
    assert steps[-1].rel_error < 1e-5
    np.testing.assert_allclose(
        outputs(steps[-1].net, 0, obs.reshape(-1, 2)),
        outputs(member_network(net, 0), 0, obs.reshape(-1, 2)),
        rtol=1e-5,
        atol=1e-5,
    )


def test_refit_of_an_exact_merge_keeps_the_function() -> None:
    """Where Eq. 4 is exact (neuron 2 = 3 × neuron 0), the least-squares refit finds the
    same function again on the samples and off them."""
    from neuromanip.analysis.refit import refit_member

    net = MLPEnsemble(3, [4, 3], 2, seeds=[7])
    with torch.no_grad():
        w0, b0 = net.weight(0)[0], net.bias(0)[0]
        b0[0] = torch.tensor([0.1, -0.2, 0.0, 0.3])
        w0[:, 2] = 3.0 * w0[:, 0]
        b0[0, 2] = 3.0 * b0[0, 0]
    segmentation = [[[0, 2], [1], [3]], [[0], [1], [2]]]
    maxima = [[1, 1, 3, 1], [1] * 3]
    merged = merge_member(net, 0, segmentation, maxima)
    x = np.random.default_rng(4).normal(size=(400, 3))
    refit = refit_member(net, 0, merged, segmentation, maxima, x)
    assert refit.widths == merged.widths == (3, 3)
    np.testing.assert_array_equal(params(refit, 0)[0], params(merged, 0)[0])  # layer 0 kept
    probe = np.random.default_rng(5).normal(size=(100, 3)) * 3
    np.testing.assert_allclose(outputs(refit, 0, probe), outputs(net, 0, probe), atol=1e-4)


def test_refit_recovers_most_of_what_a_coarse_merge_loses() -> None:
    """A τ = 0.5 cut of a random 3-layer network: on its sample inputs the refit's output
    error is a small fraction of Eq. 4's (each later layer re-solved by least squares)."""
    from neuromanip.analysis.refit import refit_member

    net = MLPEnsemble(4, [24, 24, 24], 3, seeds=[11])
    obs = np.random.default_rng(6).normal(size=(40, 30, 4))
    result = prune_member(net, 0, obs, 0.5, criterion="eq3")
    assert sum(result.widths_after) < sum(result.widths_before)
    refit = refit_member(net, 0, result.net, result.segmentation, result.maxima, obs)
    x = obs.reshape(-1, 4)
    target = outputs(net, 0, x)
    eq4_mse = float(np.mean((outputs(result.net, 0, x) - target) ** 2))
    refit_mse = float(np.mean((outputs(refit, 0, x) - target) ** 2))
    assert refit_mse < 0.25 * eq4_mse, (refit_mse, eq4_mse)
