"""Generalised (fuzzy-neuron) neural networks (seed 002, sections 3–4, Eq. 1–10).

A classical neuron is a nonlinear function of a linear combination of its inputs; a
generalised neuron is a linear combination of nonlinear functions of its inputs, one
function per input and neuron, each given by fuzzy rules:

    Y_j = Σ_i Σ_t A_{i,t}(X_i) · B_{i,j,t}                                        (Eq. 1, 2)

* ``A_{i,t}`` — the t-th antecedent set of input i: triangles on a strictly increasing knot
  vector k_{i,0} < … < k_{i,K−1} forming a Ruspini partition (at any x in range the
  memberships are non-negative and sum to 1; at most two adjacent ones are non-zero).
* ``B_{i,j,t}`` — singleton consequents ("weights"): ``GeneralisedLayer.consequents``,
  shape (in_features, out_features, K). With triangles the centre of gravity of the fired
  singletons is linear interpolation, so each f_ij(x) = Σ_t A_{i,t}(x) B_{i,j,t} is the
  piecewise-linear curve through (k_{i,t}, B_{i,j,t}) (Fig. 5).
* Inputs outside [k_{i,0}, k_{i,K−1}] are clamped to the range: the curve continues flat,
  the output there equals the output at the nearest end, and its input derivative is 0.
  Hidden layers' antecedents cover a fixed range (default [−1, 1]); initial consequents keep
  every hidden output inside it.

Training (section 4). With the error h_j = d_j − Y_j and loss h² = Σ_j h_j² (Eq. 4–5), the
chain rule gives the explicit rule, layer by layer from the output back:

    h_i^(n−1) = Σ_j h_j^(n) · Σ_t A'_{i,t}(X_i) · B_{i,j,t}^(n)                      (Eq. 9)
    B_{i,j,t}^(n) ← B_{i,j,t}^(n) + 2 p h_j^(n) A_{i,t}(X_i)                          (Eq. 10)

(the seed prints A_{i,j} in Eq. 10 and drops the prime in Eq. 6; A_{i,t} and A' are meant).
``eq10_update`` implements this rule as written; it is exactly one step of plain gradient
descent with learning rate p on ``squared_error`` (the sum over outputs and batch), which is
what torch autograd computes (tests/test_generalised_net.py checks the two agree at
float64). A' is the slope of the active triangle: −1/Δ and +1/Δ on the segment containing
x (at a knot, the segment to its right; at the upper end, the last one), 0 when clamped.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor, nn

from neuromanip.errors import UserError
from neuromanip.nets.config import GeneralisedNetConfig as GeneralisedNetConfig


def uniform_knots(
    low: float | Sequence[float],
    high: float | Sequence[float],
    n_knots: int,
    *,
    n_inputs: int = 1,
    dtype: torch.dtype = torch.float64,
) -> Tensor:
    """Equally spaced knots from ``low`` to ``high`` (per input), shape (n_inputs, n_knots)."""
    if not (isinstance(n_knots, int) and n_knots >= 2):
        raise UserError(f"n_knots={n_knots!r} must be an integer of at least 2")
    lo = torch.as_tensor(low, dtype=dtype).reshape(-1).expand(n_inputs)
    hi = torch.as_tensor(high, dtype=dtype).reshape(-1).expand(n_inputs)
    steps = torch.linspace(0.0, 1.0, n_knots, dtype=dtype)
    knots = lo[:, None] + (hi - lo)[:, None] * steps[None, :]
    knots[:, -1] = hi  # exact upper end
    return check_knots(knots)


def check_knots(knots: Tensor) -> Tensor:
    """``knots`` (n_inputs, K) if finite, K ≥ 2 and strictly increasing; else ``UserError``."""
    if knots.dim() != 2 or knots.shape[1] < 2:
        raise UserError(f"knots must have shape (n_inputs, K >= 2), got {tuple(knots.shape)}")
    if not bool(torch.isfinite(knots).all()):
        raise UserError("knots must be finite numbers")
    gaps = knots[:, 1:] - knots[:, :-1]
    if not bool((gaps > 0).all()):
        i, t = (int(v) for v in torch.nonzero(gaps <= 0)[0])
        raise UserError(
            f"knot vector of input {i} is not strictly increasing: knot {t} = "
            f"{float(knots[i, t])!r}, knot {t + 1} = {float(knots[i, t + 1])!r}"
        )
    return knots


class GeneralisedLayer(nn.Module):
    """``out_features`` generalised neurons over ``in_features`` inputs (Eq. 1, Fig. 10).

    ``knots``: an int K (K equally spaced knots from ``low`` to ``high``, per input), one
    knot vector for every input, or a (in_features, K) tensor of per-input knot vectors.
    Initial consequents: B_{i,j,t} = (m + r c_ij u_t)/in_features with u_t ∈ [−1, 1] the
    knot's relative position, c_ij ~ U(−1, 1) from ``seed``; every output then starts
    inside [m − r, m + r] = [``out_low``, ``out_high``] (linear curves, no clamping).
    """

    consequents: nn.Parameter
    knots: Tensor

    def __init__(
        self,
        in_features: int,
        out_features: int,
        *,
        knots: int | Sequence[float] | Tensor = 5,
        low: float | Sequence[float] = -1.0,
        high: float | Sequence[float] = 1.0,
        out_low: float = -1.0,
        out_high: float = 1.0,
        seed: int = 0,
        dtype: torch.dtype = torch.float64,
    ) -> None:
        super().__init__()
        if in_features < 1 or out_features < 1:
            raise UserError(
                f"a generalised layer needs at least one input and one output, got "
                f"{in_features} -> {out_features}"
            )
        self.in_features, self.out_features = in_features, out_features
        if isinstance(knots, int):
            kv = uniform_knots(low, high, knots, n_inputs=in_features, dtype=dtype)
        else:
            kv = torch.as_tensor(knots, dtype=dtype)
            if kv.dim() == 1:
                kv = kv[None, :].expand(in_features, -1)
            if kv.shape[0] != in_features:
                raise UserError(f"knots has {kv.shape[0]} rows for {in_features} inputs")
            kv = check_knots(kv.clone())
        self.register_buffer("knots", kv.contiguous())
        self.n_knots = int(kv.shape[1])
        if not out_low < out_high:
            raise UserError(f"out_low={out_low!r} must be below out_high={out_high!r}")
        centre, half = 0.5 * (out_low + out_high), 0.5 * (out_high - out_low)
        gen = torch.Generator().manual_seed(int(seed))
        c = torch.rand(in_features, out_features, generator=gen, dtype=dtype) * 2.0 - 1.0
        span = kv[:, -1:] - kv[:, :1]
        u = (2.0 * (kv - kv[:, :1]) / span - 1.0)[:, None, :]  # (in, 1, K) in [−1, 1]
        init = (centre + half * c[:, :, None] * u) / in_features
        self.consequents = nn.Parameter(init)

    @property
    def low(self) -> Tensor:
        """Lower end of each input's range, shape (in_features,)."""
        return self.knots[:, 0]

    @property
    def high(self) -> Tensor:
        """Upper end of each input's range, shape (in_features,)."""
        return self.knots[:, -1]

    def _check_input(self, x: Tensor) -> None:
        if x.dim() != 2 or x.shape[1] != self.in_features:
            raise UserError(
                f"input must have shape (batch, {self.in_features}), got {tuple(x.shape)}"
            )
        if bool(torch.isnan(x).any()):
            raise UserError("input contains NaN")

    def segments(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Active segment of every input: (s, w, inside), each (batch, in_features).

        x is clamped to [k_0, k_{K−1}]; s is the segment with k_s ≤ x < k_{s+1} (the last
        one at the upper end), w = (x − k_s)/(k_{s+1} − k_s) ∈ [0, 1] (differentiable in
        x), inside is True where x was within range (False where clamped).
        """
        self._check_input(x)
        low, high = self.low, self.high
        inside = (x >= low) & (x <= high)
        xc = torch.clamp(x, min=low, max=high)
        xt = xc.t().contiguous()  # (in, batch), as searchsorted wants per-row sequences
        s = torch.searchsorted(self.knots, xt.detach(), right=True) - 1
        s = s.clamp(0, self.n_knots - 2)
        k_lo = torch.gather(self.knots, 1, s)
        k_hi = torch.gather(self.knots, 1, s + 1)
        w = (xt - k_lo) / (k_hi - k_lo)
        return s.t(), w.t(), inside

    def memberships(self, x: Tensor) -> Tensor:
        """A_{i,t}(x_i): the Ruspini partition's membership values, (batch, in, K)."""
        s, w, _ = self.segments(x)
        zeros = torch.zeros(*x.shape, self.n_knots, dtype=w.dtype, device=w.device)
        a = zeros.scatter(2, s[..., None], (1.0 - w)[..., None])
        return a.scatter(2, (s + 1)[..., None], w[..., None])

    def membership_slopes(self, x: Tensor) -> Tensor:
        """A'_{i,t}(x_i) = dA_{i,t}/dx_i (the prime of Eq. 9), (batch, in, K); 0 if clamped."""
        s, _, inside = self.segments(x)
        width = torch.gather(self.knots, 1, (s + 1).t()) - torch.gather(self.knots, 1, s.t())
        slope = inside.to(width.dtype) / width.t()
        zeros = torch.zeros(*x.shape, self.n_knots, dtype=slope.dtype, device=slope.device)
        a = zeros.scatter(2, s[..., None], -slope[..., None])
        return a.scatter(2, (s + 1)[..., None], slope[..., None])

    def forward(self, x: Tensor) -> Tensor:
        """Eq. 1: Y_j = Σ_i Σ_t A_{i,t}(X_i) B_{i,j,t}; (batch, in) -> (batch, out)."""
        return torch.einsum("bit,ijt->bj", self.memberships(x), self.consequents)

    def input_gradient(self, x: Tensor) -> Tensor:
        """∂Y_j/∂X_i = Σ_t A'_{i,t}(X_i) B_{i,j,t} (Eq. 6, 9), shape (batch, in, out)."""
        return torch.einsum("bit,ijt->bij", self.membership_slopes(x), self.consequents)

    def extra_repr(self) -> str:
        return f"in_features={self.in_features}, out_features={self.out_features}, K={self.n_knots}"


class GeneralisedNetwork(nn.Module):
    """Layers of generalised neurons (Fig. 7), sizes ``(n_in, h_1, …, n_out)``.

    Layer 0's antecedents span ``input_low``…``input_high`` (per input); later layers'
    span ``hidden_low``…``hidden_high``. ``knots`` is one int for every layer or one per
    layer. Layer l is seeded with ``seed + l``. Outputs of the last layer start in
    [``out_low``, ``out_high``].
    """

    def __init__(
        self,
        sizes: Sequence[int],
        *,
        input_low: float | Sequence[float] = -1.0,
        input_high: float | Sequence[float] = 1.0,
        knots: int | Sequence[int] = 7,
        hidden_low: float = -1.0,
        hidden_high: float = 1.0,
        out_low: float = -1.0,
        out_high: float = 1.0,
        seed: int = 0,
        dtype: torch.dtype = torch.float64,
    ) -> None:
        super().__init__()
        sizes = tuple(int(s) for s in sizes)
        if len(sizes) < 2 or min(sizes) < 1:
            raise UserError(f"sizes={sizes!r}: need at least inputs and outputs, all positive")
        n_layers = len(sizes) - 1
        per_layer = [knots] * n_layers if isinstance(knots, int) else list(knots)
        if len(per_layer) != n_layers:
            raise UserError(f"knots: {len(per_layer)} values for {n_layers} layers")
        self.sizes = sizes
        layers = []
        for layer in range(n_layers):
            last = layer == n_layers - 1
            layers.append(
                GeneralisedLayer(
                    sizes[layer],
                    sizes[layer + 1],
                    knots=per_layer[layer],
                    low=input_low if layer == 0 else hidden_low,
                    high=input_high if layer == 0 else hidden_high,
                    out_low=out_low if last else hidden_low,
                    out_high=out_high if last else hidden_high,
                    seed=seed + layer,
                    dtype=dtype,
                )
            )
        self.layers = nn.ModuleList(layers)

    @classmethod
    def from_config(
        cls,
        config: GeneralisedNetConfig,
        *,
        in_features: int,
        out_features: int,
        input_low: float | Sequence[float],
        input_high: float | Sequence[float],
        out_low: float = -1.0,
        out_high: float = 1.0,
    ) -> GeneralisedNetwork:
        """The network a ``GeneralisedNetConfig`` describes, for the given inputs/outputs."""
        return cls(
            (in_features, *config.hidden, out_features),
            input_low=input_low,
            input_high=input_high,
            knots=config.knots,
            hidden_low=config.hidden_low,
            hidden_high=config.hidden_high,
            out_low=out_low,
            out_high=out_high,
            seed=config.seed,
        )

    def layer(self, index: int) -> GeneralisedLayer:
        """Layer ``index`` (typed access to ``self.layers``)."""
        layer = self.layers[index]
        assert isinstance(layer, GeneralisedLayer)
        return layer

    @property
    def n_layers(self) -> int:
        """Number of generalised layers."""
        return len(self.layers)

    def activations(self, x: Tensor) -> list[Tensor]:
        """[X^(0) = x, X^(1), …, Y]: the input of every layer and the network output."""
        outs = [x]
        for layer in self.layers:
            outs.append(layer(outs[-1]))
        return outs

    def forward(self, x: Tensor) -> Tensor:
        """Eq. 1 layer after layer (Eq. 2 for the first): (batch, n_in) -> (batch, n_out)."""
        for layer in self.layers:
            x = layer(x)
        return x


def squared_error(output: Tensor, target: Tensor) -> Tensor:
    """h² = Σ (d − Y)² over outputs and batch (Eq. 4–5): the loss Eq. 10 descends."""
    return ((target - output) ** 2).sum()


@torch.no_grad()
def eq10_update(net: GeneralisedNetwork, x: Tensor, target: Tensor, learning_rate: float) -> Tensor:
    """One step of the seed's explicit back-propagation rule, in place; returns h² before it.

    For a batch the per-sample corrections of Eq. 10 are summed (one gradient step on the
    summed squared error). The errors are propagated with the weights before the step.
    """
    acts = net.activations(x)
    # Eq. 5: output error h_j = d_j − Y_j
    h = target - acts[-1]
    loss = (h**2).sum()
    updates = []
    for n in reversed(range(net.n_layers)):
        layer = net.layer(n)
        inputs = acts[n]
        # Eq. 9: error of the layer below, h_i^(n−1) = Σ_j h_j^(n) Σ_t A'_{i,t}(X_i) B_{i,j,t}
        h_below = torch.einsum("bj,bij->bi", h, layer.input_gradient(inputs)) if n else None
        # Eq. 10: ΔB_{i,j,t} = 2 p h_j A_{i,t}(X_i), summed over the batch
        updates.append(
            (layer, 2.0 * learning_rate * torch.einsum("bj,bit->ijt", h, layer.memberships(inputs)))
        )
        if h_below is not None:
            h = h_below
    for layer, delta in updates:
        layer.consequents.add_(delta)
    return loss


def evaluate_numpy(net: GeneralisedNetwork, x: np.ndarray) -> np.ndarray:
    """Eq. 1–2 layer after layer in numpy, for inference at small batches (a controller's
    few wires per event; no autograd): (batch, n_in) float64 -> (batch, n_out). The same
    piecewise-linear curves as ``forward`` (inputs clamped to each layer's range), summed
    in another order: equal to it within rounding (tests/test_generalised_net.py)."""
    out = np.asarray(x, dtype=np.float64)
    if out.ndim != 2 or out.shape[1] != net.sizes[0]:
        raise UserError(f"input must have shape (batch, {net.sizes[0]}), got {out.shape}")
    if bool(np.isnan(out).any()):
        raise UserError("input contains NaN")
    for n in range(net.n_layers):
        layer = net.layer(n)
        knots = layer.knots.detach().numpy()
        b = layer.consequents.detach().numpy()  # (in, out, K)
        y = np.zeros((out.shape[0], b.shape[1]))
        for i in range(knots.shape[0]):
            k = knots[i]
            xi = np.minimum(np.maximum(out[:, i], k[0]), k[-1])
            seg = np.clip(np.searchsorted(k, xi, side="right") - 1, 0, len(k) - 2)
            w = (xi - k[seg]) / (k[seg + 1] - k[seg])
            # Eq. 1: A_{i,s} = 1 − w and A_{i,s+1} = w, the only two non-zero memberships
            y += (1.0 - w)[:, None] * b[i][:, seg].T + w[:, None] * b[i][:, seg + 1].T
        out = y
    return out
