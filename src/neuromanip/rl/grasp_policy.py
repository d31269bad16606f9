"""Grasp policies: the hardness network and a grasping action network (RPN) saved together,
loaded as a callable for ``neuromanip/Grasp-v0`` (obs -> ``Discrete(8)`` action).

The policy is the paper's loop (Matsuoka 1995, section 2, steps 1–2) without learning:
H(x) ← the winning neuron of the competitive layer on the observation's two curl
features (obs[0] = Δt / 35, obs[1] = F_max / 127, the same scaling as the study's
``features_of``), then the RPN's merits M(a_j) of class H(x). Called without a generator
it is greedy (the action of largest selection probability, the first on ties); with one
it draws like the RPN's stochastic action selector (``rpn.select``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from neuromanip.errors import UserError
from neuromanip.nets.competitive import CompetitiveLayer
from neuromanip.nets.ml_rpn import MLRPN, MLRPNConfig
from neuromanip.nets.rpn import ClassifiedRPN, MultiLayerRPN, RPNConfig
from neuromanip.rl.config_json import config_from_json
from neuromanip.rl.kinds import GRASP_POLICY_KIND
from neuromanip.runs import load_checkpoint, save_checkpoint, to_jsonable

FEATURES = 2
"""Observation entries the hardness network reads: the scaled (Δt, F_max)."""

RPN = ClassifiedRPN | MultiLayerRPN | MLRPN


class GraspPolicy:
    """Hardness class, then the RPN's choice: a callable on Grasp-v0 observations."""

    def __init__(self, hardness: CompetitiveLayer, rpn: RPN) -> None:
        if rpn.n_classes != hardness.n_neurons:
            raise ValueError(
                f"the RPN knows {rpn.n_classes} classes, the hardness network has "
                f"{hardness.n_neurons} neurons"
            )
        self.hardness = hardness
        self.rpn = rpn

    def hardness_class(self, obs: np.ndarray) -> int:
        """Step 1's H(x): the winning neuron on the observation's curl features."""
        x = np.asarray(obs, dtype=np.float64).reshape(-1)
        if x.shape[0] < FEATURES:
            raise ValueError(f"observation has {x.shape[0]} values, expected at least 2")
        return int(self.hardness(torch.as_tensor(x[None, :FEATURES]))[0])

    def probabilities(self, obs: np.ndarray) -> np.ndarray:
        """The selector's probabilities of the 8 grasp actions for this observation."""
        return self.rpn.probabilities(self.hardness_class(obs))

    def __call__(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.int64:
        """The grasp action: greedy, or drawn by the stochastic selector with ``rng``."""
        cls = self.hardness_class(obs)
        if rng is not None:
            return np.int64(self.rpn.select(cls, rng))
        return np.int64(np.argmax(self.rpn.probabilities(cls)))


def save_grasp_policy(path: str | Path, hardness: CompetitiveLayer, rpn: RPN) -> None:
    """Write the hardness layer and a classified or multiple-hidden-layer RPN (the
    seed-literal ``MultiLayerRPN`` or ``MLRPN``) as one ``grasp-policy`` checkpoint."""
    GraspPolicy(hardness, rpn)  # the shapes fit
    tensors = {"hardness.weight": hardness.weight.detach().clone()}
    meta: dict[str, Any] = {"rpn_config": to_jsonable(rpn.config)}
    if isinstance(rpn, ClassifiedRPN):
        meta["rpn"] = "classified"
        tensors["rpn.weight"] = torch.as_tensor(rpn.weight.copy())
    elif isinstance(rpn, MLRPN):
        meta["rpn"] = "ml_rpn"
        tensors.update({f"rpn.ml.{k}": torch.as_tensor(v) for k, v in rpn.state().items()})
    else:
        meta["rpn"] = "multilayer"
        tensors["rpn.prototypes"] = torch.as_tensor(rpn.prototypes.copy())
        tensors.update(
            {f"rpn.net.{k}": v.detach().clone() for k, v in rpn.net.state_dict().items()}
        )
    save_checkpoint(path, tensors, meta, kind=GRASP_POLICY_KIND)


def _ml_rpn(tensors: dict[str, torch.Tensor], meta: dict[str, Any], source: str) -> MLRPN:
    config = config_from_json(MLRPNConfig, meta["rpn_config"], source=source)
    state = {k[len("rpn.ml.") :]: v.numpy() for k, v in tensors.items() if k.startswith("rpn.ml.")}
    net = MLRPN(state["prototypes"], config)
    net.load_state(state)
    return net


def _rpn(tensors: dict[str, torch.Tensor], meta: dict[str, Any], source: str) -> RPN:
    if meta["rpn"] == "ml_rpn":
        return _ml_rpn(tensors, meta, source)
    config = config_from_json(RPNConfig, meta["rpn_config"], source=source)
    if meta["rpn"] == "classified":
        weight = tensors["rpn.weight"].numpy().astype(np.float64)
        classified = ClassifiedRPN(weight.shape[0], config, n_actions=weight.shape[1])
        classified.weight = weight.copy()
        return classified
    if meta["rpn"] != "multilayer":
        raise KeyError(f"rpn {meta['rpn']!r}")
    prototypes = tensors["rpn.prototypes"].numpy()
    multi = MultiLayerRPN(prototypes, config)
    state = {k[len("rpn.net.") :]: v for k, v in tensors.items() if k.startswith("rpn.net.")}
    multi.net.load_state_dict(state)
    return multi


def load_grasp_policy(path: str | Path) -> GraspPolicy:
    """The ``GraspPolicy`` saved by ``save_grasp_policy``."""
    tensors, meta = load_checkpoint(path, kind=GRASP_POLICY_KIND)
    try:
        hardness = CompetitiveLayer.from_weight(tensors["hardness.weight"])
        return GraspPolicy(hardness, _rpn(tensors, meta, f"checkpoint {str(path)!r}"))
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise UserError(f"checkpoint: {str(path)!r} is damaged ({exc})") from None
