"""DQN: ensemble = separate runs bit for bit, exact n-step returns, replay, exploration."""

import numpy as np
import pytest
import torch

from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble
from neuromanip.rl.dqn import DQNConfig, EnsembleDQN
from neuromanip.sim.planar_arm import ArmConfig

SMALL = {"envs_per_network": 4, "batch_size": 16, "width": 16}


def test_ensemble_is_bit_identical_to_separate_runs() -> None:
    arm = ArmConfig(n_joints=3, max_steps=20)
    ensemble = EnsembleDQN(arm, DQNConfig(networks=3, seed=5, **SMALL))
    singles = [EnsembleDQN(arm, DQNConfig(networks=1, seed=5 + m, **SMALL)) for m in range(3)]
    for _ in range(3):  # round 1 fills the replay, rounds 2-3 learn every step
        ensemble.run_round()
        for single in singles:
            single.run_round()
    assert ensemble.updates == 40
    for m, single in enumerate(singles):
        for key, value in single.online.state_dict().items():
            assert torch.equal(ensemble.online.state_dict()[key][m : m + 1], value), key
    np.testing.assert_array_equal(
        ensemble.validate(), np.concatenate([s.validate() for s in singles])
    )


def _same_rows(a: EnsembleDQN, rows_a: list[int], b: EnsembleDQN, rows_b: list[int]) -> None:
    """Online and target weights, Adam moments of ``a``'s rows equal ``b``'s, exactly."""
    for net in ("online", "target"):
        sa, sb = getattr(a, net).state_dict(), getattr(b, net).state_dict()
        for key in sa:
            assert torch.equal(sa[key][rows_a], sb[key][rows_b]), (net, key)
    for pa, pb in zip(a.online.parameters(), b.online.parameters(), strict=True):
        for moment in ("exp_avg", "exp_avg_sq"):
            assert torch.equal(
                a.optimizer.state[pa][moment][rows_a], b.optimizer.state[pb][moment][rows_b]
            )


def test_a_network_that_leaves_the_batch_changes_no_other_number() -> None:
    """Network 1 leaves after round 2: networks 0 and 2 then compute exactly what they do
    when every network stays (weights, targets, Adam moments, validation), the batch
    shrinks to two rows and its env steps stop where it left."""
    arm = ArmConfig(n_joints=3, max_steps=20)
    config = DQNConfig(networks=3, seed=5, **SMALL)
    every, leaving = EnsembleDQN(arm, config), EnsembleDQN(arm, config)
    for _ in range(2):
        every.run_round()
        leaving.run_round()
    leaving.retire([1])
    assert leaving.members == [0, 2] and leaving.online.members == 2
    assert leaving.arms.batch == 2 * SMALL["envs_per_network"]
    for _ in range(2):
        every.run_round()
        leaving.run_round()
    _same_rows(every, [0, 2], leaving, [0, 1])
    np.testing.assert_array_equal(every.validate()[[0, 2]], leaving.validate())
    assert leaving.env_steps_per_network() == [80, 40, 80]
    with pytest.raises(ValueError, match="at least one network must stay"):
        leaving.retire([0, 2])


def test_a_checkpoint_after_a_network_left_resumes_exactly() -> None:
    """Saved after network 0 left, loaded into a fresh learner of all three networks: the
    same rows leave, and the next round is the uninterrupted run's."""
    arm = ArmConfig(n_joints=3, max_steps=20)
    config = DQNConfig(networks=3, seed=5, **SMALL)
    a = EnsembleDQN(arm, config)
    for _ in range(2):
        a.run_round()
    a.retire([0])
    tensors, meta = a.state_tensors(), a.state_meta()
    b = EnsembleDQN(arm, config)
    b.load_state(tensors, meta)
    assert b.members == [1, 2] and b.retired_steps == {0: 40}
    a.run_round()
    b.run_round()
    _same_rows(a, [0, 1], b, [0, 1])


def test_n_step_returns_are_exact() -> None:
    arm = ArmConfig(n_joints=2, max_steps=4)
    agent = EnsembleDQN(arm, DQNConfig(networks=1, envs_per_network=1, n_step=3, gamma=0.5))
    obs = torch.arange(5.0)[:, None, None, None].expand(5, 1, 1, arm.obs_dim).clone()
    act = torch.ones(4, 1, 1, 2, dtype=torch.int64)
    rew = torch.tensor([1.1, 1.2, 1.3, 1.4], dtype=torch.float64)[:, None, None]
    agent._store(obs, act, rew)
    r = [(x - 1.0) * 10.0 for x in (1.1, 1.2, 1.3, 1.4)]  # learning reward (r − 1)·10
    expected = [
        r[0] + 0.5 * r[1] + 0.25 * r[2],
        r[1] + 0.5 * r[2] + 0.25 * r[3],
        r[2] + 0.5 * r[3],
        r[3],
    ]
    replay = agent.replay
    assert replay.size == 4
    np.testing.assert_allclose(replay.ret[0, :4].numpy(), expected, rtol=1e-6)
    np.testing.assert_allclose(replay.discount[0, :4].numpy(), [0.125, 0.125, 0.25, 0.5])
    np.testing.assert_array_equal(replay.next_obs[0, :4, 0].numpy(), [3.0, 4.0, 4.0, 4.0])


def test_softmax_exploration_follows_the_temperature() -> None:
    arm = ArmConfig(n_joints=2)
    agent = EnsembleDQN(arm, DQNConfig(networks=1, temperature_start=0.5, temperature_end=0.5))
    q = torch.tensor([0.0, 0.0, 0.5 * np.log(3.0), 0.0, 0.0, 0.0]).repeat(1, 20000, 1)
    acts = agent.explore_actions(q)
    share = (acts[0, :, 0] == 2).float().mean().item()
    assert abs(share - 0.6) < 0.015  # softmax: e^{ln 3}/(1 + 1 + 3) = 0.6
    assert abs((acts[0, :, 1] == 0).float().mean().item() - 1 / 3) < 0.015


def test_mlp_shapes_and_xavier_bounds() -> None:
    net = MLPEnsemble(8, [48] * 6, 9, seeds=[1, 2])
    out, hidden = net.forward_hidden(torch.zeros(2, 5, 8))
    assert out.shape == (2, 5, 9) and [h.shape[-1] for h in hidden] == [48] * 6
    bound = (6.0 / (8 + 48)) ** 0.5
    assert net.weight(0).abs().max() <= bound
    assert not torch.equal(net.weight(0)[0], net.weight(0)[1])
    again = MLPEnsemble(8, [48] * 6, 9, seeds=[2])
    assert torch.equal(again.weight(3)[0], net.weight(3)[1])


def test_explicit_widths_and_initial_state() -> None:
    arm = ArmConfig(n_joints=2)
    source = MLPEnsemble(arm.obs_dim, [7, 5, 3], 6, seeds=[11])
    config = DQNConfig(networks=1, hidden_widths=(7, 5, 3))
    agent = EnsembleDQN(arm, config, initial_state=source.state_dict())
    assert agent.online.widths == (7, 5, 3)
    for key, value in source.state_dict().items():
        assert torch.equal(agent.online.state_dict()[key], value)
        assert torch.equal(agent.target.state_dict()[key], value)


def test_config_checks_keep_their_messages() -> None:
    from neuromanip.rl.config import DQNConfig as LightDQNConfig

    assert LightDQNConfig is DQNConfig
    with pytest.raises(UserError, match=r"DQNConfig: gamma=1\.0 is outside the allowed range"):
        DQNConfig(gamma=1.0)
    with pytest.raises(UserError, match=r"temperature_end=2\.0 is outside the allowed range"):
        DQNConfig(temperature_end=2.0)
    with pytest.raises(UserError, match="--width: 50 is not allowed"):
        DQNConfig(width=50)
