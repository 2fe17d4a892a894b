"""Agents for the rds_gym environments: the DS agent (any registered method) and the PPO baselines.

``DSAgent`` is importable from here; the PPO baselines live in :mod:`rds_gym.agents.ppo` (imported on
demand: it loads torch).
"""

from rds_gym.agents.ds_agent import DSAgent

__all__ = ["DSAgent"]
