"""Agents for the rds_gym environments: the DS agent (any registered method) and the learned baselines.

- :class:`~rds_gym.agents.ds_agent.DSAgent`: a fitted motion generator acting as a policy;
- :func:`~rds_gym.agents.loading.load_agent`: the one loader (method names, saved DS agents, trained
  agents' directories, rl-baselines3-zoo run folders), executing nothing from a file;
- learned baselines: one :class:`~rds_gym.agents.variant.Variant` per file (:mod:`~rds_gym.agents.ppo`,
  :mod:`~rds_gym.agents.bc_ppo`, :mod:`~rds_gym.agents.residual_ppo`), registered in
  :data:`rds_gym.agents.variant.REGISTRY`, trained by :func:`rds_gym.agents.training.train`;
- :mod:`~rds_gym.agents.episodes`: the one episode loop and the evaluation starts.

Names are imported on first use (the learned baselines load torch).
"""

from __future__ import annotations

from typing import Any

__all__ = ["DSAgent", "LearnedAgent", "load_agent"]

_HOMES = {
    "DSAgent": "rds_gym.agents.ds_agent",
    "LearnedAgent": "rds_gym.agents.learned",
    "load_agent": "rds_gym.agents.loading",
}


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        import importlib

        return getattr(importlib.import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'rds_gym.agents' has no attribute {name!r}")


def __dir__() -> list[str]:
    # The lazy names too: dir() and tab completion list what __getattr__ serves.
    return sorted({*globals(), *__all__})
