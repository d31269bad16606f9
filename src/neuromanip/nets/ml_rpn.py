"""Multiple-hidden-layer RPN that learns (Matsuoka 1995, section 2.3, Figure 6).

Figure 6: one network for every hardness class, H(x) "fed with the action vector"
through hidden layers, M(a_j) = RPN(H(x), a_j) (step 1); a new hardness class gets "only
synaptic weight adjustment ... for the existing neurons". The seed-literal network
(``rpn.MultiLayerRPN``: sigmoid hidden layers, a sigmoid output, ½ (RC − M)² back-
propagated) collapses on the grasp task: it is measured in ``studies/grasp/multilayer.py``
and the causes are

* the shared output unit takes the gradient. Its weights start at 0 (equal merits), so
  the first updates reach only the output layer, whose bias and weights every action
  shares, and the 8 actions' codes in the last sigmoid hidden layer are alike (mean
  cosine 0.97 on the study's prototypes: 97 % of their squared norm is the part common
  to all actions, because H(x) and the biases dominate a one-hot input). A punished
  action pulls every merit down by nearly the same amount; with 6 or 7 of 8 actions
  slipping the merits drift down together (the softest class, the classified RPN's
  η = 1, β = 0.1: all 8 from 0.5 to 0.05–0.08 in 15 grasps, hidden-layer gradients
  15–20 times smaller than the output layer's) and the selector sees no contrast.
* the sigmoid output saturates. RC = M + β r is below 0 after a slip, ½ (RC − M)²
  drives M towards 0 and its gradient (RC − M) M (1 − M) vanishes: no later reward can
  lift any action again (with η = β = 5, after the first slip every merit reads 0.000
  and every gradient 0).

``MLRPN`` keeps the seed's fixed parts (r = −2 S(x) + 1, RC = M(a) + β r of the chosen
action, back-propagation, one grasp per iteration, a stochastic selector on M) and
chooses the parts the seed leaves open (``MLRPNConfig``):

``design``
    ``"action_input"`` (Figure 6 as written): the inputs are [H(x), a(1) … a(8)] (one-hot
    action), one output M. ``"action_head"``: the inputs are H(x), one output per action
    (M(a_j) the j-th), every hidden weight shared by the actions and the classes.
``hidden_activation``
    ``"tanh"``: centred hidden codes, so the 8 actions' codes point different ways and an
    update of the output weights does not move every action alike; ``"sigmoid"`` as the
    seed-literal network.
``loss``
    ``"correction"``: the output's error signal is the correction itself,
    δ = M − RC (the cross-entropy gradient for a sigmoid output): it does not vanish as
    M saturates; ``"squared"``: ½ (RC − M)², δ = (M − RC) M (1 − M) (the seed-literal).
``clip_target``
    RC clipped to [0, 1], the sigmoid's range (beyond the seed): a slip's target is
    M − β ≥ 0 and the output is not driven past what it can reach (unclipped, a slip
    sends the action's z far negative and, through the shared weights, the others too).
``action_scale``
    the one-hot action inputs' amplitude (8): the action, not H(x), then sets most of
    each row's first-layer input (the 8 rows' mean cosine 0.003 instead of 0.16), so the
    codes differ by action (last-layer cosine −0.02).
``standardise``
    H(x) is the class's prototype (its competitive neuron's weights, 2 numbers), centred
    and scaled by the known classes' mean and spread (fixed at construction): the six
    prototypes lie within 0.3 of each other, too close for the first layer otherwise.
``output_bias``
    whether the output has a bias (a shared one, in ``action_input``).

Back-propagation of one grasp (``update``), for ``epochs_per_iteration`` epochs on the
fixed RC (step 7), on the chosen action's row x only:
    forward:  h_0 = x, h_l = f(h_{l−1} W_l + b_l), z = h_L W_o + b_o, M = σ(z)
    output:   δ_o = M − RC (``correction``) or (M − RC) M (1 − M) (``squared``);
              in ``action_head`` only the chosen action's output has an error
    hidden:   δ_l = (δ_{l+1} W_{l+1}ᵀ) ⊙ f′(h_l),  f′ = 1 − h² (tanh), h (1 − h) (sigmoid)
    update:   W_l ← W_l − η h_{l−1}ᵀ δ_l,  b_l ← b_l − η δ_l   (output: W_o, b_o, δ_o)

Weights: hidden W_l uniform in ±``init_range`` / √fan_in, hidden biases 0, the output
layer 0 (every action M = 0.5 in every class: "equal probability of being chosen").
NumPy, not torch: one row per update, where torch's per-call overhead would dominate.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Literal

import numpy as np

from neuromanip.config import Knobs, knob
from neuromanip.nets.rpn import N_GRASP_ACTIONS, Selector, draw, selection_probabilities

Design = Literal["action_input", "action_head"]
Activation = Literal["tanh", "sigmoid"]
Loss = Literal["correction", "squared"]


@dataclasses.dataclass(frozen=True)
class MLRPNConfig(Knobs):
    """Shape and learning constants of the multiple-hidden-layer RPN (``MLRPN``)."""

    design: Design = knob(  # noqa: RUF009 (a Literal alias, not a call)
        "action_input", "action_input: [H(x), one-hot a] -> M (Fig. 6); action_head: H(x) -> 8 M"
    )
    hidden: tuple[int, ...] = knob((16, 16), "hidden layer widths", range=(1, 4096))
    hidden_activation: Activation = knob(  # noqa: RUF009
        "tanh", "hidden nonlinearity: tanh (centred codes) or sigmoid (seed-literal)"
    )
    loss: Loss = knob(  # noqa: RUF009
        "correction", "output error: correction (delta = M - RC) or squared (0.5 (RC - M)^2)"
    )
    learning_rate: float = knob(0.3, "eta: back-propagation rate", range=(0.0, 1000.0))
    damping: float = knob(1.0, "beta: the damping constant of RC = M + beta r", range=(0.0, 1000.0))
    epochs_per_iteration: int = knob(
        10, "back-propagation epochs on one iteration's fixed RC", range=(1, 10**5)
    )
    clip_target: bool = knob(True, "clip RC to the sigmoid's range [0, 1]")
    selector: Selector = knob(  # noqa: RUF009
        "boltzmann", "stochastic action selector: proportional (M / sum M) or boltzmann"
    )
    temperature: float = knob(0.05, "Boltzmann temperature T (merit units)", range=(1e-4, 100.0))
    init_range: float = knob(
        2.0, "hidden weights uniform in +-init_range / sqrt(fan_in)", range=(0.0, 100.0)
    )
    standardise: bool = knob(True, "centre and scale H(x) by the known classes' prototypes")
    output_bias: bool = knob(True, "the output unit(s) have a bias")
    action_scale: float = knob(
        8.0, "amplitude of the one-hot action inputs (action_input design)", range=(0.0, 100.0)
    )


def _act(x: np.ndarray, kind: str) -> np.ndarray:
    return np.tanh(x) if kind == "tanh" else 1.0 / (1.0 + np.exp(-x))


def _act_slope(h: np.ndarray, kind: str) -> np.ndarray:
    """f′ from the unit's output h."""
    return 1.0 - h * h if kind == "tanh" else h * (1.0 - h)


class MLRPN:
    """Figure 6: one network for every hardness class; ``layers`` [(W, b), …, (W_o, b_o)]."""

    def __init__(
        self, prototypes: np.ndarray, config: MLRPNConfig | None = None, *, seed: int = 0
    ) -> None:
        self.config = config or MLRPNConfig()
        self.prototypes = np.asarray(prototypes, dtype=np.float64).copy()
        if self.config.standardise:
            self.centre = self.prototypes.mean(axis=0)
            spread = self.prototypes.std(axis=0)
            self.scale = np.where(spread > 0, spread, 1.0)
        else:
            self.centre = np.zeros(self.prototypes.shape[1])
            self.scale = np.ones(self.prototypes.shape[1])
        head = self.config.design == "action_head"
        n_in = self.prototypes.shape[1] + (0 if head else N_GRASP_ACTIONS)
        n_out = N_GRASP_ACTIONS if head else 1
        rng = np.random.default_rng(seed)
        sizes = (n_in, *self.config.hidden)
        self.layers: list[tuple[np.ndarray, np.ndarray]] = []
        for fan_in, fan_out in itertools.pairwise(sizes):
            bound = self.config.init_range / math.sqrt(fan_in)
            self.layers.append((rng.uniform(-bound, bound, (fan_in, fan_out)), np.zeros(fan_out)))
        self.layers.append((np.zeros((sizes[-1], n_out)), np.zeros(n_out)))

    @property
    def n_classes(self) -> int:
        """Known hardness classes (prototypes)."""
        return int(self.prototypes.shape[0])

    def inputs(self, cls: int) -> np.ndarray:
        """The input rows of class ``cls``: (8, 2 + 8) [H(x), a(j)] or (1, 2) [H(x)]."""
        h = (self.prototypes[cls] - self.centre) / self.scale
        if self.config.design == "action_head":
            return h[None]
        return np.concatenate(
            [
                np.repeat(h[None], N_GRASP_ACTIONS, axis=0),
                self.config.action_scale * np.eye(N_GRASP_ACTIONS),
            ],
            axis=1,
        )

    def activations(self, x: np.ndarray) -> list[np.ndarray]:
        """[x, h_1, …, h_L, M]: the input, every hidden layer's output and the merits."""
        kind = self.config.hidden_activation
        out = [x]
        for w, b in self.layers[:-1]:
            out.append(_act(out[-1] @ w + b, kind))
        w, b = self.layers[-1]
        out.append(1.0 / (1.0 + np.exp(-(out[-1] @ w + b))))
        return out

    def merits(self, cls: int) -> np.ndarray:
        """Step 1: M(a_j) = RPN(H(x), a_j) for the 8 actions of class ``cls``."""
        m = self.activations(self.inputs(cls))[-1]
        return (m[0] if self.config.design == "action_head" else m[:, 0]).copy()

    def probabilities(self, cls: int) -> np.ndarray:
        """The selector's probabilities over the 8 actions."""
        cfg = self.config
        return selection_probabilities(self.merits(cls), cfg.selector, cfg.temperature)

    def select(self, cls: int, rng: np.random.Generator) -> int:
        """Step 2: a ← SAS(M(A))."""
        return draw(self.probabilities(cls), rng)

    def backprop_step(self, x: np.ndarray, column: int, target: float) -> float:
        """One back-propagation epoch on row ``x`` towards M = ``target`` on output
        ``column``; returns M before the step."""
        cfg = self.config
        acts = self.activations(x)
        m = float(acts[-1][0, column])
        delta = np.zeros_like(acts[-1])
        delta[0, column] = m - target
        if cfg.loss == "squared":
            delta[0, column] *= m * (1.0 - m)
        for layer in reversed(range(len(self.layers))):
            w, b = self.layers[layer]
            below = acts[layer]
            grad_w = below.T @ delta
            grad_b = delta.sum(axis=0)
            if layer > 0:
                delta = (delta @ w.T) * _act_slope(below, cfg.hidden_activation)
            w -= cfg.learning_rate * grad_w
            if layer < len(self.layers) - 1 or cfg.output_bias:
                b -= cfg.learning_rate * grad_b
        return m

    def update(self, cls: int, action: int, reward: float) -> None:
        """Steps 6–7: RC = M(a) + β r (step 6) on the chosen action, back-propagated
        ``epochs_per_iteration`` times with RC held fixed."""
        cfg = self.config
        head = cfg.design == "action_head"
        x = self.inputs(cls)[0:1] if head else self.inputs(cls)[action : action + 1]
        column = action if head else 0
        m = float(self.activations(x)[-1][0, column])
        # Step 6: RC = M(a) + β r (r = −2 S(x) + 1 from step 5).
        target = m + cfg.damping * float(reward)
        if cfg.clip_target:
            target = min(max(target, 0.0), 1.0)
        for _ in range(cfg.epochs_per_iteration):
            self.backprop_step(x, column, target)

    def add_class(self, prototype: np.ndarray) -> int:
        """A new hardness class: only its prototype is new, every weight is kept (the
        standardisation too); returns its index."""
        self.prototypes = np.vstack([self.prototypes, np.asarray(prototype, dtype=np.float64)])
        return self.n_classes - 1

    def state(self) -> dict[str, np.ndarray]:
        """Every array the network is made of (for checkpoints)."""
        out = {"prototypes": self.prototypes, "centre": self.centre, "scale": self.scale}
        for i, (w, b) in enumerate(self.layers):
            out[f"w{i}"], out[f"b{i}"] = w, b
        return {k: v.copy() for k, v in out.items()}

    def load_state(self, state: dict[str, np.ndarray]) -> None:
        """Arrays from ``state`` (shapes must match this network's layers)."""
        self.prototypes = np.asarray(state["prototypes"], dtype=np.float64).copy()
        self.centre = np.asarray(state["centre"], dtype=np.float64).copy()
        self.scale = np.asarray(state["scale"], dtype=np.float64).copy()
        layers = []
        for i, (w, b) in enumerate(self.layers):
            nw = np.asarray(state[f"w{i}"], dtype=np.float64)
            nb = np.asarray(state[f"b{i}"], dtype=np.float64)
            if nw.shape != w.shape or nb.shape != b.shape:
                raise ValueError(f"layer {i}: shape {nw.shape} for {w.shape}")
            layers.append((nw.copy(), nb.copy()))
        self.layers = layers
