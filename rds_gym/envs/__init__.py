"""Gymnasium environments on a simulated arm (PyBullet), registered on import.

- ``rds_gym/LasaDraw-v0``: :class:`rds_gym.envs.env.LasaDrawEnv`, time limit 700 steps (17.5 s).
- ``rds_gym/JointReshape-v0``: :class:`rds_gym.envs.env.JointReshapeEnv`, time limit 300 steps (7.5 s).

Registration uses string entry points, so importing this package (and ``rds_gym``) does not import
PyBullet; ``gymnasium.make`` does, when it builds the first environment. The time limit is both the
registered ``max_episode_steps`` and the environment's ``max_steps`` (the environment needs it for its
truncation penalty); pass both to change it.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

LASA_MAX_STEPS = 700
"""LasaDraw time limit: 17.5 s, twice the longest LASA demonstration (8.72 s, Snake)."""
JOINT_MAX_STEPS = 300
"""JointReshape time limit: 7.5 s, twice the 3.75 s reference."""

_ENVS: tuple[tuple[str, str, int], ...] = (
    ("rds_gym/LasaDraw-v0", "rds_gym.envs.env:LasaDrawEnv", LASA_MAX_STEPS),
    ("rds_gym/JointReshape-v0", "rds_gym.envs.env:JointReshapeEnv", JOINT_MAX_STEPS),
)

ENV_IDS: tuple[str, ...] = tuple(env_id for env_id, _, _ in _ENVS)
"""The registered ids."""

for _env_id, _entry_point, _steps in _ENVS:
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, max_episode_steps=_steps, kwargs={"max_steps": _steps})

__all__ = ["ENV_IDS", "JOINT_MAX_STEPS", "LASA_MAX_STEPS"]
