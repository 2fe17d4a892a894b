"""Shared pieces of the off-policy and cloning baselines: observation scaling and pickle-free storage.

- :class:`ObsScaler` / :class:`ScaleObservation`: the observation mapped affinely from its ``Box``
  bounds to ``[-1, 1]`` (the LasaDraw observation mixes mm, mm/s and a phase, spanning 0..300; fixed
  bounds need no running statistics that drift during training or must be stored). The scaler is
  part of the agent: training wraps the env with it (outermost, so the shaping wrappers still read
  raw positions), ``predict`` applies it to raw observations.
- :func:`save_torch_state` / :func:`load_torch_state`: a ``state_dict`` written atomically with
  ``torch.save`` and read back with ``torch.load(weights_only=True)``, which refuses anything but
  tensors and plain containers: loading a saved agent cannot run code.
- :func:`write_json` / :func:`read_json`: atomic JSON, and a reader that names the file it rejects.
- :class:`SpacesEnv`: an environment with only the two spaces, so a saved model can be rebuilt
  without PyBullet.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

from rds_gym import validation
from rds_gym.persistence import atomic_write_bytes

ACTIVATIONS: dict[str, type[torch.nn.Module]] = {
    "ReLU": torch.nn.ReLU,
    "Tanh": torch.nn.Tanh,
    "ELU": torch.nn.ELU,
    "LeakyReLU": torch.nn.LeakyReLU,
    "GELU": torch.nn.GELU,
}
"""Activation functions a saved policy may name (``policy_kwargs["activation_fn"]``)."""


@dataclass(frozen=True)
class ObsScaler:
    """``2 (obs - low) / (high - low) - 1``: a ``Box``'s bounds mapped to ``[-1, 1]``."""

    low: np.ndarray
    high: np.ndarray

    @classmethod
    def of_space(cls, space: gym.Space) -> ObsScaler:
        """The scaler of a bounded ``Box`` (``ValueError`` for anything else)."""
        if not isinstance(space, spaces.Box):
            raise ValueError(f"observation scaling needs a Box observation space, got {space!r}")
        low, high = np.asarray(space.low, dtype=np.float64), np.asarray(space.high, dtype=np.float64)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high > low)):
            raise ValueError(f"observation scaling needs finite bounds with high > low, got {space!r}")
        return cls(low, high)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float64)
        return (2.0 * (x - self.low) / (self.high - self.low) - 1.0).astype(np.float32)

    def to_config(self) -> dict[str, list[float]]:
        """JSON form (``from_config`` inverts it)."""
        return {"low": self.low.tolist(), "high": self.high.tolist()}

    @classmethod
    def from_config(cls, cfg: Any) -> ObsScaler:
        """The scaler saved by :meth:`to_config`."""
        if not isinstance(cfg, dict) or set(cfg) != {"low", "high"}:
            raise ValueError(f"observation scaler must be {{'low': [...], 'high': [...]}}, got {cfg!r}")
        low = validation.finite_array("scaler low", cfg["low"], ndim=1)
        high = validation.finite_array("scaler high", cfg["high"], ndim=1)
        if low.shape != high.shape or not np.all(high > low):
            raise ValueError("observation scaler needs low and high of one shape with high > low")
        return cls(low, high)


class ScaleObservation(gym.ObservationWrapper):
    """The observation through :class:`ObsScaler` (bounds of the wrapped env's space), space ``[-1, 1]``."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.scaler = ObsScaler.of_space(env.observation_space)
        shape = env.observation_space.shape
        self.observation_space = spaces.Box(-1.0, 1.0, shape=shape, dtype=np.float32)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return np.clip(self.scaler(observation), -1.0, 1.0)


class SpacesEnv(gym.Env):
    """An environment that only has spaces: what SB3 needs to rebuild a policy from its weights."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space = observation_space
        self.action_space = action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        raise RuntimeError("SpacesEnv only describes spaces; it cannot be reset")

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        raise RuntimeError("SpacesEnv only describes spaces; it cannot be stepped")


def box_to_config(space: gym.Space) -> dict[str, Any]:
    """A ``Box`` as JSON (``low``, ``high``)."""
    if not isinstance(space, spaces.Box):
        raise ValueError(f"only Box spaces are saved, got {space!r}")
    return {"low": space.low.tolist(), "high": space.high.tolist()}


def box_from_config(name: str, cfg: Any) -> spaces.Box:
    """The ``Box`` saved by :func:`box_to_config`."""
    if not isinstance(cfg, dict) or set(cfg) != {"low", "high"}:
        raise ValueError(f"{name} must be {{'low': [...], 'high': [...]}}, got {cfg!r}")
    low = np.asarray(cfg["low"], dtype=np.float32)
    high = np.asarray(cfg["high"], dtype=np.float32)
    if low.shape != high.shape or low.ndim != 1:
        raise ValueError(f"{name}: low and high must be vectors of one length")
    return spaces.Box(low, high, dtype=np.float32)


def json_policy_kwargs(policy_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``policy_kwargs`` in JSON form: an activation class becomes its name (one of :data:`ACTIVATIONS`)."""
    out = dict(policy_kwargs)
    fn = out.get("activation_fn")
    if fn is not None:
        name = next((k for k, v in ACTIVATIONS.items() if v is fn), None)
        if name is None:
            raise ValueError(f"activation_fn must be one of torch.nn.{sorted(ACTIVATIONS)}, got {fn!r}")
        out["activation_fn"] = name
    json.dumps(out)  # raises TypeError for anything that is not plain data
    return out


def policy_kwargs_from_json(cfg: Any) -> dict[str, Any]:
    """The inverse of :func:`json_policy_kwargs` (an activation name back to its class)."""
    if not isinstance(cfg, dict):
        raise ValueError(f"policy_kwargs must be a mapping, got {cfg!r}")
    out = dict(cfg)
    if "activation_fn" in out:
        out["activation_fn"] = ACTIVATIONS[
            validation.choice("activation_fn", out["activation_fn"], list(ACTIVATIONS))
        ]
    return out


def save_torch_state(path: Path, state: dict[str, Any]) -> Path:
    """Write a ``state_dict`` (tensors in plain containers) atomically."""
    buf = io.BytesIO()
    torch.save(state, buf)
    return atomic_write_bytes(path, buf.getvalue())


def load_torch_state(path: Path) -> dict[str, Any]:
    """Read a ``state_dict`` with ``weights_only=True`` (refuses pickled code)."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"missing weights file {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise ValueError(f"{path} is not a weights-only state dict: {exc}") from None
    if not isinstance(state, dict):
        raise ValueError(f"{path} must hold a state dict, got {type(state).__name__}")
    return state


def write_json(path: Path, obj: Any) -> Path:
    """``obj`` as indented JSON, written atomically (numpy scalars and arrays converted)."""

    def default(value: Any) -> Any:
        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, np.ndarray):
            return value.tolist()
        raise TypeError(f"not JSON-serialisable: {value!r}")

    return atomic_write_bytes(path, json.dumps(obj, indent=2, default=default).encode())


def read_json(path: Path) -> dict[str, Any]:
    """A JSON object from ``path`` (``FileNotFoundError`` / ``ValueError`` naming the file)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"missing {path}")
    try:
        obj = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(obj, dict):
        raise ValueError(f"{path} must hold a JSON object")
    return obj


__all__ = [
    "ACTIVATIONS",
    "ObsScaler",
    "ScaleObservation",
    "SpacesEnv",
    "box_from_config",
    "box_to_config",
    "json_policy_kwargs",
    "load_torch_state",
    "policy_kwargs_from_json",
    "read_json",
    "save_torch_state",
    "write_json",
]
