"""The DQN and ensemble-training parameters (``DQNConfig``); light: no torch, so the CLI
can show their knobs. ``rl.dqn`` re-exports it."""

from __future__ import annotations

import dataclasses
import re

from neuromanip.config import Knobs, check_range, knob
from neuromanip.errors import UserError

ALLOWED_WIDTHS = (16, 32, 48, 64, 128, 256, 512)

#: Device names a configuration may hold (availability is checked where training starts,
#: ``nets.mlp.resolve_device``).
DEVICE_FORMAT = re.compile(r"cpu|cuda(:[0-9]+)?")


def check_network(width: int, hidden_widths: tuple[int, ...], device: object) -> None:
    """The checks every reach learner's configuration makes of its network and device:
    an allowed width, per-layer widths 1 to 4096, a device name cpu, cuda or cuda:N."""
    if width not in ALLOWED_WIDTHS:
        allowed = ", ".join(str(w) for w in ALLOWED_WIDTHS)
        raise UserError(f"--width: {width!r} is not allowed; choose one of {allowed}")
    if any(not (1 <= int(w) <= 4096) for w in hidden_widths):
        raise UserError(f"hidden_widths: {hidden_widths!r}; each must be 1 to 4096")
    if not (isinstance(device, str) and DEVICE_FORMAT.fullmatch(device)):
        raise UserError(f"--device: {device!r} is not allowed; use cpu, cuda or cuda:N")


def hidden_widths_of(width: int, layers: int, explicit: tuple[int, ...]) -> tuple[int, ...]:
    """The hidden widths: ``explicit`` when given, else ``layers`` layers of ``width``."""
    if explicit:
        return tuple(int(w) for w in explicit)
    return (width,) * layers


@dataclasses.dataclass(frozen=True)
class DQNConfig(Knobs):
    """DQN and ensemble-training parameters."""

    width: int = knob(48, "neurons in each of the six hidden layers (paper: 48-512)")
    hidden_layers: int = knob(6, "fully connected ReLU hidden layers (paper: 6)", range=(1, 32))
    hidden_widths: tuple[int, ...] = knob(
        (), "explicit per-layer widths (e.g. of a pruned network); overrides width and layers"
    )
    networks: int = knob(1, "independent networks M trained together (paper: 20)")
    seed: int = knob(0, "base seed; network m uses seed + m for everything it draws")
    envs_per_network: int = knob(32, "arms each network steps in parallel", range=(1, 4096))
    gamma: float = knob(0.95, "discount per 50 ms control step", range=(0.0, 0.9999))
    n_step: int = knob(3, "steps summed in each TD return", range=(1, 60))
    learning_rate: float = knob(1e-3, "Adam step size")
    batch_size: int = knob(256, "replay transitions per gradient step and network")
    buffer_size: int = knob(100_000, "replay capacity per network (transitions)")
    target_tau: float = knob(
        0.005, "Polyak factor of the target network per update", range=(0.0, 1.0)
    )
    temperature_start: float = knob(1.0, "initial softmax temperature (scaled Q units)")
    temperature_end: float = knob(0.02, "final softmax temperature")
    temperature_decay_steps: int = knob(
        6000, "control steps per arm over which the temperature decays to its end value"
    )
    reward_shift: float = knob(1.0, "learning reward is (r - shift) * scale")
    reward_scale: float = knob(10.0, "learning reward is (r - shift) * scale")
    learning_starts_rounds: int = knob(
        1,
        "rounds whose transitions fill the replay memory before the first update",
        range=(1, 1000),
    )
    validate_every: int = knob(2, "rounds (each: one episode per arm) between validations")
    confirm_pass: bool = knob(
        True,
        "a pass counts only when a confirmation test on 300 goals never used before also "
        "reaches the pass mark (False: the first pass of the paper's test counts)",
    )
    budget_episodes: int = knob(
        200_000, "training episodes per network before giving up on validation"
    )
    retire_passed: bool = knob(
        True,
        "a network that has passed leaves the batch (its rows no longer computed); the "
        "others compute exactly what they would have (False: every network to the end)",
    )
    torch_threads: int = knob(
        1,
        "torch intra-op threads while training; these small matrices run fastest on one "
        "(measured: 24 us vs 1 ms per layer with two threads on a loaded 2-core machine)",
    )
    device: str = knob(
        "cpu",
        "device the networks, optimiser, replay memory and per-step tensors live on: cpu, "
        "cuda or cuda:N (the arm simulator stays on the CPU)",
    )

    def check(self) -> None:
        """The allowed widths, counts and per-layer widths; the temperature decays; the
        device name's format (cpu, cuda, cuda:N)."""
        check_network(self.width, self.hidden_widths, self.device)
        if not (1 <= self.networks <= 256):
            raise UserError(f"--networks: {self.networks!r} is not allowed; use 1 to 256")
        if not (1 <= self.budget_episodes <= 100_000_000):
            raise UserError(
                f"--budget-episodes: {self.budget_episodes!r} is not allowed; use 1 to 100000000"
            )
        check_range(
            "DQNConfig", "temperature_end", self.temperature_end, 1e-6, self.temperature_start
        )

    @property
    def widths(self) -> tuple[int, ...]:
        """Hidden widths of the network."""
        return hidden_widths_of(self.width, self.hidden_layers, self.hidden_widths)

    def member_seed(self, m: int) -> int:
        """Seed of network ``m``."""
        return self.seed + m
