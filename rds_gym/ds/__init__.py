"""Original dynamical systems ``xdot = f(x)`` that RDS reshapes."""

from rds_gym.ds.base import DynamicalSystem
from rds_gym.ds.linear import LinearDS

_TYPES = {"LinearDS": LinearDS}


def ds_from_config(cfg: dict) -> DynamicalSystem:
    """Rebuild a DS from the dict its ``to_config()`` wrote."""
    kind = cfg.get("type") if isinstance(cfg, dict) else None
    if kind not in _TYPES:
        raise ValueError(f"unknown dynamical system type {kind!r}; known: {', '.join(_TYPES)}")
    return _TYPES[kind].from_config(cfg)


__all__ = ["DynamicalSystem", "LinearDS", "ds_from_config"]
