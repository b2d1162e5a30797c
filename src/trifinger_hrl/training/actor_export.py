"""The deterministic actor of a trained SB3 SAC model as a ``NumpyActor``
(``planner.numpy_actor``: the formula, and the ``.npz`` the robot loads without torch)."""

from __future__ import annotations

import numpy as np

from trifinger_hrl.planner.numpy_actor import InvalidModelError, NumpyActor

_TORCH_ACTIVATIONS = {"ReLU": "relu", "Tanh": "tanh"}  # torch.nn class name → σ


def export_actor(model) -> NumpyActor:
    """The deterministic actor of an SB3 ``SAC`` model (this function imports torch).

    Raises:
        InvalidModelError: for an actor that the formula of ``planner.numpy_actor`` does
            not describe (gSDE, a features extractor other than flatten, an activation
            other than ReLU or tanh) or one that does not fit the planner.
    """
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from torch import nn

    actor = model.policy.actor
    modules = list(actor.latent_pi)
    linears, activations = modules[0::2], modules[1::2]
    if not (
        not actor.use_sde
        and type(actor.features_extractor) is FlattenExtractor
        and actor.activation_fn.__name__ in _TORCH_ACTIVATIONS
        and len(linears) == len(activations)
        and all(isinstance(m, nn.Linear) and m.bias is not None for m in linears)
        and all(type(m) is actor.activation_fn for m in activations)
    ):
        raise InvalidModelError(
            "only a flatten → MLP (ReLU or tanh) → tanh actor without gSDE can be exported"
        )

    def numpy(tensor) -> np.ndarray:
        return tensor.detach().cpu().numpy().copy()

    return NumpyActor(
        hidden_layers=tuple((numpy(m.weight), numpy(m.bias)) for m in linears),
        activation=_TORCH_ACTIVATIONS[actor.activation_fn.__name__],
        mu_weight=numpy(actor.mu.weight),
        mu_bias=numpy(actor.mu.bias),
        action_low=model.action_space.low.copy(),
        action_high=model.action_space.high.copy(),
        observation_low=model.observation_space.low.copy(),
        observation_high=model.observation_space.high.copy(),
    )
