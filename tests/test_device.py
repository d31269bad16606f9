"""Devices: training, validation, checkpoints and the analysis on a named torch device.

On the CPU: device "cpu" gives exactly the numbers from before devices existed, bad
devices are refused in one line, checkpoints hold CPU tensors and round-trip, and the
analysis' torch path (the one a GPU runs) agrees with the numpy one. With CUDA present,
training, validation, checkpoints across devices and the analysis run on it too.
"""

import hashlib
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from neuromanip.analysis import distance
from neuromanip.analysis.distance import activation_distance
from neuromanip.analysis.recording import episode_activations, record_activations
from neuromanip.analysis.sampling import sample_episode_observations
from neuromanip.cli import app
from neuromanip.errors import UserError
from neuromanip.nets.mlp import MLPEnsemble, resolve_device
from neuromanip.publish import cpu_model
from neuromanip.rl.dqn import DQNConfig, EnsembleDQN
from neuromanip.rl.validation import device_of, run_greedy_episodes
from neuromanip.runs import load_checkpoint, save_checkpoint
from neuromanip.sim.planar_arm import ArmConfig

CUDA = torch.cuda.is_available()
needs_cuda = pytest.mark.skipif(not CUDA, reason="no CUDA device here")
DEVICES = ["cpu", pytest.param("cuda", marks=needs_cuda)]

ARM = ArmConfig(n_joints=3, max_steps=20)
TINY = {"networks": 2, "seed": 3, "envs_per_network": 4, "batch_size": 16, "width": 16}

# Digests of the tiny run and analysis below, made with the code from before devices
# (main a41bd6d) on this kind of machine; floating point differs between CPUs, so the
# exact comparison is skipped elsewhere (as the smoke snapshot is).
BEFORE_MADE_ON = {"cpu_model": "AMD EPYC", "numpy": "2.4.6", "torch": "2.13.0+cpu"}
BEFORE = {
    "state": "d940111e77d24a75",
    "loss": "0x1.0e55a80000000p+4",
    "validate": [0, 0],
    "confirm": [0, 0],
    "obs": "e7863437cd8a5830",
    "acts": "c29d86e1ef42cf6d",
    "distance": "d269db3166edb98e",
}


def digest(tensors: dict[str, torch.Tensor]) -> str:
    """A short hash of named tensors (names and bytes)."""
    h = hashlib.sha256()
    for k in sorted(tensors):
        h.update(k.encode())
        h.update(tensors[k].detach().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


def tiny_agent(device: str = "cpu", **overrides: object) -> EnsembleDQN:
    return EnsembleDQN(ARM, DQNConfig(**{**TINY, "device": device, **overrides}))


def test_cpu_numbers_are_those_from_before_devices() -> None:
    here = {"cpu_model": cpu_model(), "numpy": np.__version__, "torch": torch.__version__}
    if here != BEFORE_MADE_ON:
        pytest.skip(f"digests made with {BEFORE_MADE_ON}; here {here}")
    agent = tiny_agent("cpu")
    for _ in range(3):
        agent.run_round()
    now = {
        "state": digest(agent.state_tensors()),
        "loss": float(agent.last_loss).hex(),
        "validate": agent.validate().tolist(),
        "confirm": agent.confirm().tolist(),
    }
    net = MLPEnsemble(8, [16, 12], 9, seeds=[1, 2])
    obs = sample_episode_observations(net, n_joints=3, episodes=5, seed=0, device="cpu")
    layers = record_activations(net, obs, device="cpu")
    acts = episode_activations([a[0] for a in layers])
    d = activation_distance(acts, device="cpu")
    per_layer = activation_distance(acts, layerwise=True, layer_sizes=[16, 12], device="cpu")
    now["obs"] = hashlib.sha256(obs.tobytes()).hexdigest()[:16]
    now["acts"] = hashlib.sha256(b"".join(a.tobytes() for a in layers)).hexdigest()[:16]
    joined = d.tobytes() + b"".join(x.tobytes() for x in per_layer)
    now["distance"] = hashlib.sha256(joined).hexdigest()[:16]
    assert now == BEFORE


@pytest.mark.parametrize(
    "device", ["gpu", "CUDA", "cuda:x", "cuda:", "", "meta", "mps", torch.device("meta"), 0]
)
def test_bad_devices_are_refused_in_one_line(device: object) -> None:
    with pytest.raises(UserError, match=r"^--device: .* is not allowed; use cpu") as info:
        DQNConfig(device=device)  # type: ignore[arg-type]
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("device", ["gpu", "meta", torch.device("meta"), "xla"])
def test_the_analysis_refuses_bad_devices_in_one_line(device: object) -> None:
    net = MLPEnsemble(8, [4], 9, seeds=[0])
    obs = np.zeros((1, 2, 8))
    acts = [np.ones((3, 4))]
    calls = [
        lambda: resolve_device(device),  # type: ignore[arg-type]
        lambda: record_activations(net, obs, device=device),  # type: ignore[arg-type]
        lambda: activation_distance(acts, device=device),  # type: ignore[arg-type]
        lambda: sample_episode_observations(net, episodes=1, device=device),  # type: ignore[arg-type]
    ]
    for call in calls:
        with pytest.raises(UserError, match=r"device: .* is not allowed; use cpu") as info:
            call()
        assert "\n" not in str(info.value)


@pytest.mark.skipif(CUDA, reason="CUDA is available here")
def test_cuda_is_refused_in_one_line_where_there_is_none(tmp_path: Path) -> None:
    expected = (
        "error: --device: 'cuda' is not available here (torch.cuda.is_available() is False); "
        "use cpu"
    )
    out = tmp_path / "run"
    for extra in (["--device", "cuda"], ["--set", "device=cuda"]):
        result = CliRunner().invoke(app, ["reach", "train", "--out", str(out), *extra])
        assert result.exit_code == 2
        assert result.output.strip() == expected
        assert "Traceback" not in result.output
    with pytest.raises(UserError, match="is not available here"):
        tiny_agent("cuda:0")
    with pytest.raises(UserError, match="is not available here"):
        activation_distance([np.ones((3, 2))], device="cuda")
    assert not out.exists()


@pytest.mark.parametrize("device", DEVICES)
def test_checkpoints_hold_cpu_tensors_and_round_trip(device: str, tmp_path: Path) -> None:
    agent = tiny_agent(device)
    for _ in range(2):
        agent.run_round()
    tensors = agent.state_tensors()
    assert {t.device.type for t in tensors.values()} == {"cpu"}
    assert {t.device.type for t in agent.online.member_state(1).values()} == {"cpu"}
    save_checkpoint(tmp_path / "c.safetensors", tensors, agent.state_meta(), kind="t")
    loaded, meta = load_checkpoint(tmp_path / "c.safetensors", kind="t")
    resumed = tiny_agent(device)
    resumed.load_state(loaded, meta)
    assert digest(resumed.state_tensors()) == digest(tensors)
    assert resumed.online.device.type == device
    agent.run_round()
    resumed.run_round()
    assert digest(resumed.state_tensors()) == digest(agent.state_tensors())
    assert resumed.last_loss == agent.last_loss
    np.testing.assert_array_equal(resumed.validate(), agent.validate())


def test_validation_runs_a_q_function_where_its_weights_are() -> None:
    net = MLPEnsemble(ARM.obs_dim, [8], 9, seeds=[4])
    assert device_of(net) == net.device == torch.device("cpu")
    assert device_of(net.forward) == torch.device("cpu")
    assert device_of(lambda obs: obs) == torch.device("cpu")
    seen: list[torch.device] = []

    def q_function(obs: torch.Tensor) -> torch.Tensor:
        seen.append(obs.device)
        return net(obs)

    rngs = [np.random.default_rng(1)]
    plain = run_greedy_episodes(net, ARM, rngs, 7)
    named = run_greedy_episodes(q_function, ARM, [np.random.default_rng(1)], 7, device="cpu")
    assert isinstance(plain, np.ndarray) and plain.shape == (1, 7)
    np.testing.assert_array_equal(plain, named)
    assert set(seen) == {torch.device("cpu")} and len(seen) == ARM.max_steps


def episodes_for_distance() -> list[np.ndarray]:
    """Episodes of several lengths with a duplicate, a scaled copy and a silent neuron."""
    rng = np.random.default_rng(7)
    out = []
    for steps in (5, 5, 5, 9, 9, 3):
        ep = rng.random((steps, 10)) * (rng.random(10) > 0.2)
        ep[:, 3] = ep[:, 1]  # duplicate: distance 0
        ep[:, 4] = 2.0 * ep[:, 1]  # positive multiple: distance 0
        ep[:, 9] = 0.0  # silent
        out.append(ep.astype(np.float32))
    return out


@pytest.mark.parametrize("elements", [2**24, 150])  # one chunk per length; 1-episode chunks
def test_the_torch_distance_path_agrees_with_numpy(
    monkeypatch: pytest.MonkeyPatch, elements: int
) -> None:
    """The Gram computation a GPU runs (torch float64), here on the CPU: the numpy
    result within rounding, with its exact zeros and silent-neuron convention."""
    monkeypatch.setattr(distance, "_DEVICE_ELEMENTS", elements)
    episodes = episodes_for_distance()
    reference = activation_distance(episodes)
    z = np.max([ep.max(axis=0) for ep in episodes], axis=0).astype(np.float64)
    inv_z = np.divide(1.0, z, out=np.zeros(10), where=z > 0)
    [whole] = distance._device_distances(episodes, inv_z, [(0, 10)], torch.device("cpu"))
    np.testing.assert_allclose(whole, reference, rtol=0, atol=1e-12)
    assert whole[1, 3] == whole[1, 4] == whole[3, 4] == 0.0
    assert np.array_equal(whole, whole.T) and not np.diag(whole).any()
    sizes = [4, 6]
    per_layer = activation_distance(episodes, layerwise=True, layer_sizes=sizes)
    blocks = [(0, 4), (4, 10)]
    on_torch = distance._device_distances(episodes, inv_z, blocks, torch.device("cpu"))
    for got, want in zip(on_torch, per_layer, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # torch.device("cpu") takes the numpy path itself: the same numbers exactly.
    np.testing.assert_array_equal(
        activation_distance(episodes, device=torch.device("cpu")), reference
    )


# -- on a CUDA device (skipped without one) ---------------------------------------------


@needs_cuda
def test_training_on_cuda_matches_the_cpu_within_tolerance() -> None:
    """Same seeds, same draws (CPU generators): rounding differs, the learning does not."""
    cpu, gpu = tiny_agent("cpu", envs_per_network=32), tiny_agent("cuda", envs_per_network=32)
    assert gpu.online.device.type == "cuda" and gpu.replay.obs.device.type == "cuda"
    for key, value in cpu.online.state_dict().items():  # the same Xavier initialisation
        assert torch.equal(gpu.online.state_dict()[key].cpu(), value), key
    obs = torch.rand(2, 64, ARM.obs_dim)
    with torch.no_grad():
        q_cpu = cpu.online(obs)
        q_gpu = gpu.online(obs.cuda()).cpu()
    torch.testing.assert_close(q_gpu, q_cpu, rtol=1e-5, atol=1e-5)
    cpu_rewards, gpu_rewards = [], []
    for _ in range(4):
        cpu_rewards.append(cpu.run_round()["train_final_reward"])
        gpu_rewards.append(gpu.run_round()["train_final_reward"])
    assert abs(np.mean(cpu_rewards) - np.mean(gpu_rewards)) < 0.05
    assert np.isfinite(gpu.last_loss) and abs(gpu.last_loss - cpu.last_loss) < 0.5 * abs(
        cpu.last_loss
    )
    assert np.abs(gpu.validate() - cpu.validate()).max() <= 15
    # Validation of identical weights: the same goals, greedy rewards equal but for
    # rounding (an argmax may flip on a near tie).
    gpu.online.load_state_dict(cpu.online.state_dict())
    r_cpu = cpu.final_rewards(stream=2, index=0)
    r_gpu = gpu.final_rewards(stream=2, index=0)
    assert np.mean(np.abs(r_cpu - r_gpu) > 1e-4) <= 0.02


@needs_cuda
def test_a_run_saved_on_one_device_resumes_on_the_other(tmp_path: Path) -> None:
    for saved_on, resumed_on in (("cuda", "cpu"), ("cpu", "cuda")):
        agent = tiny_agent(saved_on)
        for _ in range(2):
            agent.run_round()
        path = tmp_path / f"{saved_on}.safetensors"
        save_checkpoint(path, agent.state_tensors(), agent.state_meta(), kind="t")
        tensors, meta = load_checkpoint(path, kind="t")
        other = tiny_agent(resumed_on)
        other.load_state(tensors, meta)
        assert other.online.device.type == resumed_on
        assert digest(other.state_tensors()) == digest(agent.state_tensors())
        for p in other.online.parameters():
            assert other.optimizer.state[p]["exp_avg"].device == p.device
        other.run_round()
        assert np.isfinite(other.last_loss)


@needs_cuda
def test_the_analysis_on_cuda_matches_the_cpu() -> None:
    net = MLPEnsemble(8, [16, 12], 9, seeds=[1, 2])
    on_cuda = MLPEnsemble(8, [16, 12], 9, seeds=[1, 2]).cuda()
    obs = sample_episode_observations(net, n_joints=3, episodes=5, seed=0)
    obs_gpu = sample_episode_observations(on_cuda, n_joints=3, episodes=5, seed=0, device="cuda")
    assert np.mean(obs_gpu != obs) <= 0.02  # a greedy argmax may flip on a near tie
    cpu_layers = record_activations(net, obs)
    gpu_layers = record_activations(net, obs, device="cuda")
    from_cuda_net = record_activations(on_cuda, obs)  # weights on cuda, computed on the CPU
    for a, b in zip(cpu_layers, from_cuda_net, strict=True):
        np.testing.assert_array_equal(b, a)
    for a, b in zip(cpu_layers, gpu_layers, strict=True):
        assert isinstance(b, np.ndarray)
        np.testing.assert_allclose(b, a, rtol=1e-5, atol=1e-6)
    episodes = episodes_for_distance()
    on_gpu = activation_distance(episodes, device="cuda")
    np.testing.assert_allclose(on_gpu, activation_distance(episodes), rtol=0, atol=1e-10)
    assert on_gpu[1, 3] == 0.0


@needs_cuda
def test_reach_train_runs_on_cuda(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["reach", "train", "--joints", "2", "--width", "16", "--out", str(out), "--quiet"]
    args += ["--budget-episodes", "8", "--device", "cuda", "--transfer-episodes", "0"]
    args += ["--set", "envs_per_network=4", "--set", "batch_size=16", "--set", "validate_every=1"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (out / "results.json").exists()
