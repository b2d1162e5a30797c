"""The SAC planner's deterministic actor in numpy, so that the robot needs no torch.

SB3's ``SAC.predict(o, deterministic=True)`` computes (``stable_baselines3.sac.policies``)

    h₀ = float32(o)                          ``preprocess_obs``; the flatten extractor is
                                             the identity on a 1-D box
    h_k = σ(W_k h_{k−1} + b_k), k = 1…K      ``latent_pi``, σ = ReLU or tanh
    u = tanh(W_μ h_K + b_μ)                  mode of the squashed Gaussian (``log_std``
                                             only sets its spread, so it is not kept)
    a = low + (u + 1) ⊙ (high − low) / 2     ``unscale_action`` to the action-space bounds

``NumpyActor`` evaluates the same in float64 from the float32 weights; SB3 computes in
float32, so the two differ by its rounding (up to 1.5e-6 on the shipped models). The
``.npz`` also records what the numbers mean (observation bounds, action bounds,
``LEARNED_ACTION_SCALE``) and a format version; ``load`` refuses a file that does not mean
what this code's planner means. ``training.actor_export`` makes one from an SB3 model.
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from trifinger_hrl.atomic import atomic_path
from trifinger_hrl.errors import TrifingerHrlError
from trifinger_hrl.planner.contact_space import ACTION_DIM, LEARNED_ACTION_SCALE
from trifinger_hrl.planner.observation import OBS_DIM, OBS_HIGH, OBS_LOW

FORMAT_VERSION = 1
ACTIVATIONS = {"relu": lambda z: np.maximum(z, 0.0), "tanh": np.tanh}


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise InvalidModelError(message)


class InvalidModelError(TrifingerHrlError, ValueError):
    """A planner checkpoint that cannot be loaded or does not fit the planner's spaces."""


@dataclass(frozen=True, eq=False)
class NumpyActor:
    """SAC's deterministic actor: ``actor(o)`` equals ``SAC.predict(o, deterministic=True)``.

    Raises:
        InvalidModelError: for shapes that do not chain, non-finite numbers, or a meaning
            (dimensions, bounds, action scale) other than this code's planner's.
    """

    hidden_layers: tuple[tuple[np.ndarray, np.ndarray], ...]  # (W_k, b_k), k = 1…K:
    # shapes (n_k, n_{k−1}) and (n_k,), n₀ = observation_dim
    activation: str  # σ, a key of ACTIVATIONS
    mu_weight: np.ndarray  # W_μ, shape (action_dim, n_K)
    mu_bias: np.ndarray  # b_μ, shape (action_dim,)
    action_low: np.ndarray  # action-space bounds of the trained model
    action_high: np.ndarray
    observation_low: np.ndarray  # observation bounds of the trained model (OBS_LOW/HIGH)
    observation_high: np.ndarray
    learned_action_scale: float = LEARNED_ACTION_SCALE  # planner action → contact space
    format_version: ClassVar[int] = FORMAT_VERSION  # of the .npz that ``save`` writes

    @property
    def observation_dim(self) -> int:
        return self.observation_low.size

    @property
    def action_dim(self) -> int:
        return self.action_low.size

    def __post_init__(self) -> None:
        _check(
            self.activation in ACTIVATIONS,
            f"unknown activation {self.activation!r}; known: {', '.join(ACTIVATIONS)}",
        )
        n_obs, n_act = self.observation_dim, self.action_dim
        for name in ("observation_low", "observation_high", "action_low", "action_high"):
            shape = getattr(self, name).shape
            expected = (n_obs,) if name.startswith("observation") else (n_act,)
            _check(shape == expected, f"{name} has shape {shape}, expected {expected}")
        n_in = n_obs
        for k, (weight, bias) in enumerate(self._layers()):
            name = "mu" if k == len(self.hidden_layers) else f"hidden layer {k}"
            _check(
                weight.ndim == 2 and weight.shape[1] == n_in and bias.shape == weight.shape[:1],
                f"{name} has weight {weight.shape} and bias {bias.shape} after {n_in} inputs",
            )
            n_in = weight.shape[0]
        _check(n_in == n_act, f"mu gives {n_in} actions but the action bounds have {n_act}")
        numbers = [array for layer in self._layers() for array in layer]
        numbers += [self.action_low, self.action_high, self.observation_low, self.observation_high]
        _check(
            all(np.issubdtype(a.dtype, np.floating) and np.all(np.isfinite(a)) for a in numbers),
            "weights and bounds must be finite floating-point numbers",
        )
        _check(
            (n_obs, n_act) == (OBS_DIM, ACTION_DIM),
            f"observation_dim {n_obs} and action_dim {n_act}; "
            f"this code's planner has {OBS_DIM} and {ACTION_DIM}",
        )
        _check(
            np.array_equal(self.observation_low, OBS_LOW)
            and np.array_equal(self.observation_high, OBS_HIGH),
            "observation bounds differ from this code's OBS_LOW/OBS_HIGH",
        )
        _check(
            np.all(self.action_low == -1.0) and np.all(self.action_high == 1.0),
            "action bounds differ from this code's [-1, 1]",
        )
        _check(
            self.learned_action_scale == LEARNED_ACTION_SCALE,
            f"learned_action_scale {self.learned_action_scale}; "
            f"this code's LEARNED_ACTION_SCALE is {LEARNED_ACTION_SCALE}",
        )

    def _layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [*self.hidden_layers, (self.mu_weight, self.mu_bias)]

    def features(self, observation: np.ndarray) -> np.ndarray:
        """The last hidden layer ``h_K`` (float64) for observation(s) ``(..., observation_dim)``."""
        h = np.asarray(observation, dtype=np.float32).astype(np.float64)
        sigma = ACTIVATIONS[self.activation]
        for weight, bias in self.hidden_layers:
            h = sigma(h @ weight.T + bias)
        return h

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """Action(s) ``a`` (float64) for observation(s) of shape ``(..., observation_dim)``."""
        squashed = np.tanh(self.features(observation) @ self.mu_weight.T + self.mu_bias)
        return self.action_low + (squashed + 1.0) * (self.action_high - self.action_low) / 2

    def arrays(self) -> dict[str, np.ndarray]:
        """The ``.npz`` content, one array per key."""
        hidden = {}
        for k, (weight, bias) in enumerate(self.hidden_layers):
            hidden |= {f"hidden_weight_{k}": weight, f"hidden_bias_{k}": bias}
        return {
            "format_version": np.array(self.format_version),
            "activation": np.array(self.activation),
            **hidden,
            "mu_weight": self.mu_weight,
            "mu_bias": self.mu_bias,
            "action_low": self.action_low,
            "action_high": self.action_high,
            "observation_low": self.observation_low,
            "observation_high": self.observation_high,
            "learned_action_scale": np.array(self.learned_action_scale),
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> NumpyActor:
        """The actor of an ``.npz`` content (see ``arrays``), checked."""
        _check("format_version" in arrays, "lacks format_version")
        version = _scalar(arrays, "format_version", "iu", "integer")
        _check(
            version == FORMAT_VERSION,
            f"format version {version}; this code reads {FORMAT_VERSION}",
        )
        n_hidden = sum(key.startswith("hidden_weight_") for key in arrays)
        hidden = [f"hidden_{part}_{k}" for k in range(n_hidden) for part in ("weight", "bias")]
        required = ["activation", *hidden, "mu_weight", "mu_bias", "action_low", "action_high"]
        required += ["observation_low", "observation_high", "learned_action_scale"]
        missing = [key for key in required if key not in arrays]
        _check(not missing, f"lacks {', '.join(missing)}")
        return cls(
            hidden_layers=tuple(
                (arrays[f"hidden_weight_{k}"], arrays[f"hidden_bias_{k}"]) for k in range(n_hidden)
            ),
            activation=_scalar(arrays, "activation", "U", "string"),
            mu_weight=arrays["mu_weight"],
            mu_bias=arrays["mu_bias"],
            action_low=arrays["action_low"],
            action_high=arrays["action_high"],
            observation_low=arrays["observation_low"],
            observation_high=arrays["observation_high"],
            learned_action_scale=_scalar(arrays, "learned_action_scale", "f", "float"),
        )

    def save(self, path: str | Path) -> Path:
        """Write the ``.npz`` at ``path``, atomically (a unique temporary file, then a rename)."""
        path = Path(path)
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez(tmp, **self.arrays())
        return path

    @classmethod
    def load(cls, path: str | Path) -> NumpyActor:
        """Read an actor written by ``save`` (numpy only, no pickled objects).

        Raises:
            InvalidModelError: for a missing file, one that is not an ``.npz``, a missing key,
                a wrong shape, an unknown format version or a meaning other than the code's.
        """
        path = Path(path)
        _check(path.is_file(), f"planner actor {path} does not exist")
        unreadable = (OSError, ValueError, EOFError, zipfile.BadZipFile)
        try:
            data = np.load(path, allow_pickle=False)
        except unreadable:
            data = None
        _check(isinstance(data, np.lib.npyio.NpzFile), f"planner actor {path} is not an .npz file")
        try:
            with data:
                arrays = {key: data[key] for key in data.files}
        except unreadable as err:  # a corrupt member, or one holding pickled objects
            raise InvalidModelError(f"planner actor {path} cannot be read: {err}") from None
        try:
            return cls.from_arrays(arrays)
        except InvalidModelError as err:
            raise InvalidModelError(f"planner actor {path}: {err}") from None


def _scalar(arrays: Mapping[str, np.ndarray], key: str, kinds: str, what: str):
    """``arrays[key]`` as a Python scalar; its numpy dtype kind must be one of ``kinds``."""
    value = arrays[key]
    _check(
        value.shape == () and value.dtype.kind in kinds,
        f"{key} must be a single {what}, got {value.dtype} of shape {value.shape}",
    )
    return value.item()
