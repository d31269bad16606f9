"""Torch networks: batched MLP ensembles, generalised (fuzzy-neuron) networks, the grasping
networks (competitive hardness layer, slip network, reinforced probability networks) and
the PWM controller's MLP baseline; their configurations live in ``nets.config`` (light)."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "competitive": ["CompetitiveLayer"],
        "config": ["CompetitiveConfig", "GeneralisedNetConfig", "RPNConfig", "SlipNetConfig"],
        "generalised": ["GeneralisedLayer", "GeneralisedNetwork", "eq10_update"],
        "mlp": ["MLPEnsemble"],
        "rpn": ["ClassifiedRPN", "MultiLayerRPN"],
        "ml_rpn": ["MLRPN", "MLRPNConfig"],
        "slip_mlp": ["SlipMLP", "train_adam", "train_backprop"],
        "tanh_mlp": ["MLPNetwork"],
    },
)
