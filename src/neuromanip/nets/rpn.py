"""Grasping Action Network: reinforced probability networks (RPN), the stochastic action
selector, and contextual-bandit baselines (Matsuoka 1995, section 2 and 2.3).

The loop (section 2, steps 1–8); one iteration is one pass, i.e. one grasp:
    1. H(x) ← the hardness class; M(a_j) ← RPN(H(x), a_j) for each of the 8 actions.
    2. a ← SAS(M(A)): the stochastic action selector draws a with P(a) = M(a) / Σ M
       (``selector="proportional"``, the default) or with the Boltzmann distribution
       exp(M(a)/T) / Σ exp(M/T) (``"boltzmann"``, the stochastic selector of Lin 1992,
       which the seed lists). The seed names the selector but not its rule.
    3–4. The hand grasps with a; the slip network reads the sensors: S(x).
    5. r = −2 S(x) + 1                                   (slip → −1, firm grasp → +1)
    6. RC = M(A) + β r on the chosen action (β the "damping constant"), M elsewhere; RC
       is not clipped (the seed does not; ``clip_target`` is a beyond-the-seed option).
    7. Back-propagate RC: ``epochs_per_iteration`` steps of gradient descent on
       ½ (RC − M)² of the chosen action's output with learning rate η, RC held fixed
       during the iteration.
    8. Repeat.

Values the seed leaves open (documented here, configurable in ``RPNConfig``)
    ``epochs_per_iteration`` = 10. The seed says the classified RPN's "number of epochs can be quite
    small". With a single step the sigmoid update is Δw = η β r M (1 − M): η and β act
    only through their product, and Figure 7's left (β = 0.1, η = 5) and middle (β = 5,
    η = 0.1) panels, which the seed describes differently (the first "never gets
    trained", the second learns "quickly and correctly"), would be identical. With
    several epochs on a fixed RC, β sets how far M is pulled (towards M + β r) and η how
    fast, the roles the seed gives them. 10 is small beside the slip network's hundreds.
    ``selector`` = proportional (the merit as a probability, "Reinforced Probability
    Network"); the Boltzmann selector is reported beside it by the study.
    Defaults η = β = 5 are Figure 7's values (the study sweeps both).

With the proportional selector the merits of untried actions stay at 0.5, so P(best)
= M_best / Σ M needs every other action tried and punished before it nears 1; the
Boltzmann selector concentrates on the first well-rewarded action (tests/test_grasp_nets.py).

Classified RPN (Figure 5): one two-layer set per hardness class; the inputs are one
neuron per action (a(1) … a(8), one-hot) and one sigmoid output, M(a_j) = σ(w_{H,j}).
Weights start at 0 (every action M = 0.5, "equal probability of being chosen"). Only
the chosen action's synapse changes: Δw = η (RC − M) M (1 − M) per epoch. A new hardness
class gets a new set, from scratch.

Multiple-hidden-layer RPN (Figure 6): one network over [H(x), a(1) … a(8)], where H(x)
is the class's prototype (its competitive neuron's weights, 2 numbers), two hidden
sigmoid layers of 8, a sigmoid output; back-propagation through all layers. The output
layer starts at zero, so every action starts at M = 0.5 in every class; a new class is
just a new prototype, and the network's existing weights give it a head start. This
seed-literal network collapses on the grasp task (every merit alike, near 0 or 1);
``nets/ml_rpn.py`` measures why and holds ``MLRPN``, the multiple-hidden-layer RPN that
learns.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import torch
from scipy import special

from neuromanip.nets.config import RPNConfig as RPNConfig
from neuromanip.nets.config import Selector as Selector
from neuromanip.nets.slip_mlp import SlipMLP

N_GRASP_ACTIONS = 8


def reward_from_slip(slip_probability: float) -> float:
    """Step 5: r = −2 S(x) + 1."""
    return -2.0 * float(slip_probability) + 1.0


def correction(merit: float, reward: float, config: RPNConfig) -> float:
    """Step 6: the reinforced correction RC = M(a) + β r of the chosen action (clipped to
    [0, 1] only with ``clip_target``, which the seed does not do)."""
    target = float(merit) + config.damping * float(reward)
    if config.clip_target:
        target = min(max(target, 0.0), 1.0)
    return target


def draw(probabilities: np.ndarray, rng: np.random.Generator) -> int:
    """Draw an index with the given probabilities (roulette wheel, one uniform number)."""
    cumulative = np.cumsum(probabilities)
    index = np.searchsorted(cumulative, rng.random() * cumulative[-1], side="right")
    return int(min(index, len(cumulative) - 1))


def select_proportional(merits: np.ndarray, rng: np.random.Generator) -> int:
    """Stochastic action selector: draw a with probability M(a) / Σ M."""
    return draw(selection_probabilities(merits), rng)


def selection_probabilities(
    merits: np.ndarray,
    selector: Selector | str = "proportional",
    temperature: float = 0.05,
) -> np.ndarray:
    """The stochastic action selector's distribution over actions.

    ``proportional``: P(a) = M(a) / Σ M (uniform when every merit is 0).
    ``boltzmann``: P(a) = exp(M(a)/T) / Σ exp(M/T), the selector of Lin (1992, cited by
    the seed) with temperature T. Both give equal probabilities to equal merits.
    """
    m = np.asarray(merits, dtype=np.float64)
    if selector == "boltzmann":
        z = (m - m.max()) / temperature
        e = np.exp(z)
        return e / e.sum()
    m = np.clip(m, 0.0, None)
    total = m.sum()
    return np.full(len(m), 1.0 / len(m)) if total <= 0 else m / total


class GraspLearner(Protocol):
    """What the study's loop needs from a learner (RPNs and bandits alike)."""

    def probabilities(self, cls: int) -> np.ndarray:
        """Selection probability of each action in hardness class ``cls``."""
        ...

    def select(self, cls: int, rng: np.random.Generator) -> int:
        """Draw an action for class ``cls``."""
        ...

    def update(self, cls: int, action: int, reward: float) -> None:
        """Learn from one grasp's reward."""
        ...


class ClassifiedRPN:
    """Figure 5: one set of 8 action synapses per hardness class (``weight`` (classes, 8)).

    A lookup table of synapses, kept as a NumPy array: the learning loop touches one
    synapse per grasp, for which torch's per-call overhead would dominate.
    """

    def __init__(
        self, n_classes: int, config: RPNConfig | None = None, *, n_actions: int = N_GRASP_ACTIONS
    ) -> None:
        self.config = config or RPNConfig()
        self.weight = np.zeros((n_classes, n_actions))

    @property
    def n_classes(self) -> int:
        """Hardness classes with a set."""
        return int(self.weight.shape[0])

    def merits(self, cls: int) -> np.ndarray:
        """Step 1: M(a_j) = σ(w_{cls, j}) for every action."""
        return 1.0 / (1.0 + np.exp(-self.weight[cls]))

    def probabilities(self, cls: int) -> np.ndarray:
        """The selector's probabilities over the 8 actions."""
        return selection_probabilities(
            self.merits(cls), self.config.selector, self.config.temperature
        )

    def select(self, cls: int, rng: np.random.Generator) -> int:
        """Step 2: a ← SAS(M(A))."""
        return draw(self.probabilities(cls), rng)

    def update(self, cls: int, action: int, reward: float) -> None:
        """Steps 6–7 on the chosen action's synapse."""
        cfg = self.config
        w = float(self.weight[cls, action])
        # Step 6: the reinforced correction RC = M(A) + β r, fixed for this iteration.
        target = correction(1.0 / (1.0 + math.exp(-w)), reward, cfg)
        # Step 7: back-propagate ½ (RC − M)² through the sigmoid, ``epochs_per_iteration`` times:
        # Δw = η (RC − M) M (1 − M), M recomputed after every epoch.
        for _ in range(cfg.epochs_per_iteration):
            m = 1.0 / (1.0 + math.exp(-w))
            w += cfg.learning_rate * (target - m) * m * (1.0 - m)
        self.weight[cls, action] = w

    def add_class(self) -> int:
        """A new hardness class gets an untrained set (equal merits); returns its index."""
        self.weight = np.vstack([self.weight, np.zeros((1, self.weight.shape[1]))])
        return self.n_classes - 1


class MultiLayerRPN:
    """Figure 6 read literally: one network over [H(x) prototype, one-hot action] → M
    (it collapses; ``ml_rpn.MLRPN`` learns)."""

    def __init__(
        self,
        prototypes: np.ndarray,
        config: RPNConfig | None = None,
        *,
        generator: torch.Generator | None = None,
    ) -> None:
        self.config = config or RPNConfig()
        self.prototypes = np.asarray(prototypes, dtype=np.float64).copy()
        dim = self.prototypes.shape[1] + N_GRASP_ACTIONS
        self.net = SlipMLP(
            dim, self.config.hidden, generator=generator, init_range=self.config.init_range
        )
        with torch.no_grad():  # equal merits at the start: the output layer is zero
            last = self.net.n_layers - 1
            self.net.w(last).zero_()
            self.net.b(last).zero_()

    @property
    def n_classes(self) -> int:
        """Known hardness classes (prototypes)."""
        return int(self.prototypes.shape[0])

    def inputs(self, cls: int) -> torch.Tensor:
        """The 8 input rows [H(x), a(j)] of class ``cls``, shape (8, 2 + 8)."""
        h = np.repeat(self.prototypes[cls][None], N_GRASP_ACTIONS, axis=0)
        return torch.as_tensor(np.concatenate([h, np.eye(N_GRASP_ACTIONS)], axis=1))

    def merits(self, cls: int) -> np.ndarray:
        """M(a_j) for the 8 actions of class ``cls``."""
        with torch.no_grad():
            return self.net(self.inputs(cls)).numpy().copy()

    def probabilities(self, cls: int) -> np.ndarray:
        """The selector's probabilities over the 8 actions."""
        return selection_probabilities(
            self.merits(cls), self.config.selector, self.config.temperature
        )

    def select(self, cls: int, rng: np.random.Generator) -> int:
        """a ← SAS(M(A))."""
        return draw(self.probabilities(cls), rng)

    def update(self, cls: int, action: int, reward: float) -> None:
        """RC on the chosen action, back-propagated through every layer."""
        cfg = self.config
        x = self.inputs(cls)[action : action + 1]
        with torch.no_grad():
            m = float(self.net(x)[0])
        target = torch.tensor([correction(m, reward, cfg)], dtype=torch.float64)
        for _ in range(cfg.epochs_per_iteration):
            self.net.backprop_step(x, target, cfg.learning_rate)

    def add_class(self, prototype: np.ndarray) -> int:
        """A new hardness class: only its prototype is new; returns its index."""
        self.prototypes = np.vstack([self.prototypes, np.asarray(prototype, dtype=np.float64)])
        return self.n_classes - 1


# --- contextual-bandit baselines (beyond the paper) ------------------------------------


class ThompsonSampling:
    """Beta–Bernoulli Thompson sampling per class on the success s = (r + 1) / 2 ∈ [0, 1].

    Each (class, action) keeps Beta(α, β), from Beta(1, 1); a grasp with reward r adds
    s to α and 1 − s to β (the fractional update of Agrawal and Goyal 2012).
    """

    GRID = 512
    """Midpoint-rule cells for the selection probabilities."""

    def __init__(self, n_classes: int) -> None:
        self.alpha = np.ones((n_classes, N_GRASP_ACTIONS))
        self.beta = np.ones((n_classes, N_GRASP_ACTIONS))

    def probabilities(self, cls: int) -> np.ndarray:
        """P(action a has the largest draw) = ∫ f_a(x) Π_{b≠a} F_b(x) dx, by quadrature."""
        x = (np.arange(self.GRID) + 0.5) / self.GRID
        a = self.alpha[cls][:, None]
        b = self.beta[cls][:, None]
        cdf = np.clip(special.betainc(a, b, x[None]), 1e-300, 1.0)
        log_pdf = (a - 1) * np.log(x) + (b - 1) * np.log1p(-x) - special.betaln(a, b)
        log_cdf = np.log(cdf)
        others = log_cdf.sum(axis=0)[None] - log_cdf
        p = np.exp(log_pdf + others).sum(axis=1) / self.GRID
        return p / p.sum()

    def select(self, cls: int, rng: np.random.Generator) -> int:
        """Draw θ ~ Beta per action and take the best."""
        return int(np.argmax(rng.beta(self.alpha[cls], self.beta[cls])))

    def update(self, cls: int, action: int, reward: float) -> None:
        """Fractional Bernoulli update with s = (r + 1) / 2."""
        s = min(max((reward + 1.0) / 2.0, 0.0), 1.0)
        self.alpha[cls, action] += s
        self.beta[cls, action] += 1.0 - s


class SoftmaxPolicyGradient:
    """Gradient bandit (Sutton and Barto 2018, sec. 2.8): softmax over preferences H,
    H_a ← H_a + α (r − r̄)(1[a = A] − π_a), r̄ the mean of the class's earlier rewards."""

    def __init__(self, n_classes: int, *, step: float = 0.5) -> None:
        self.preference = np.zeros((n_classes, N_GRASP_ACTIONS))
        self.baseline = np.zeros(n_classes)
        self.count = np.zeros(n_classes)
        self.step = step

    def probabilities(self, cls: int) -> np.ndarray:
        """π = softmax(H)."""
        h = self.preference[cls] - self.preference[cls].max()
        e = np.exp(h)
        return e / e.sum()

    def select(self, cls: int, rng: np.random.Generator) -> int:
        """Draw from π."""
        return draw(self.probabilities(cls), rng)

    def update(self, cls: int, action: int, reward: float) -> None:
        """Policy-gradient step; the baseline is the mean of the class's earlier rewards
        (R̄_1 = R_1, so the first grasp of a class does not move its preferences)."""
        pi = self.probabilities(cls)
        baseline = reward if self.count[cls] == 0 else self.baseline[cls]
        one_hot = np.zeros(N_GRASP_ACTIONS)
        one_hot[action] = 1.0
        self.preference[cls] += self.step * (reward - baseline) * (one_hot - pi)
        self.count[cls] += 1
        self.baseline[cls] += (reward - self.baseline[cls]) / self.count[cls]
