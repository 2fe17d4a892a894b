"""Gymnasium environments on a simulated arm (PyBullet), registered on import.

- ``rds_gym/LasaDraw-v0``: :class:`rds_gym.envs.env.LasaDrawEnv`, draw a LASA shape (700 steps, 17.5 s).
- ``rds_gym/JointReshape-v0``: :class:`rds_gym.envs.env.JointReshapeEnv`, the paper's joint-space
  reshaping on 7 joints (300 steps, 7.5 s).

Registration uses string entry points, so importing this package (and ``rds_gym``) does not import
PyBullet; ``gymnasium.make`` does, when it builds the first environment. The environments own their
time limit (the argument ``max_steps``, default from the task: ``LasaDrawTask.DEFAULT_MAX_STEPS``,
``JointReshapeTask.DEFAULT_MAX_STEPS``) and truncate themselves, paying the distance penalty; they are
registered without a ``TimeLimit`` wrapper. Change the limit with ``gym.make(id, max_steps=N)``, not
``max_episode_steps`` (that would add a wrapper cutting episodes without the penalty).

Agents read the task through :func:`task_spec` (a :class:`~rds_gym.envs.spec.TaskSpec`). :func:`make`
is ``gymnasium.make`` with a clear ``ValueError`` for an id that is not one of :data:`ENV_IDS`.
"""

from __future__ import annotations

from typing import Any

import gymnasium
from gymnasium.envs.registration import register, registry

from rds_gym import validation
from rds_gym.envs.spec import TaskSpec

_ENVS: tuple[tuple[str, str], ...] = (
    ("rds_gym/LasaDraw-v0", "rds_gym.envs.env:LasaDrawEnv"),
    ("rds_gym/JointReshape-v0", "rds_gym.envs.env:JointReshapeEnv"),
)

ENV_IDS: tuple[str, ...] = tuple(env_id for env_id, _ in _ENVS)
"""The registered ids."""

for _env_id, _entry_point in _ENVS:
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point)


def registered_id(cls: type) -> str:
    """The id an environment class is registered under (its class name if it is not registered)."""
    entry = f"{cls.__module__}:{cls.__qualname__}"
    return next((env_id for env_id, ep in _ENVS if ep == entry), cls.__qualname__)


def make(env_id: str, **kwargs: Any) -> gymnasium.Env:
    """``gymnasium.make(env_id, **kwargs)`` for one of :data:`ENV_IDS`.

    An unknown or foreign id raises ``ValueError`` naming the valid ones; bad arguments raise the
    environment's own ``ValueError`` / ``TypeError`` (unknown shape or robot, bad numbers, ...).
    """
    validation.choice("environment id", env_id, ENV_IDS)
    return gymnasium.make(env_id, **kwargs)


def task_spec(env: Any) -> TaskSpec:
    """The :class:`~rds_gym.envs.spec.TaskSpec` of an rds_gym environment, wrapped or not.

    Anything else raises ``ValueError``.
    """
    spec = getattr(getattr(env, "unwrapped", env), "task_spec", None)
    if not isinstance(spec, TaskSpec):
        raise ValueError(f"task_spec needs an rds_gym environment ({', '.join(ENV_IDS)}), got {env!r}")
    return spec


__all__ = ["ENV_IDS", "TaskSpec", "make", "registered_id", "task_spec"]
