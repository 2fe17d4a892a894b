"""The ``residual-ppo`` learned baseline: residual RL on the base DS ``xdot = -3 (x - goal)``.

The policy outputs a correction added to ``f(x) / max_speed``
(:class:`rds_gym.agents.wrappers.ResidualDSAction`, named in ``configs/residual_ppo.yml``'s
``env_wrapper``: exactly one is required); the saved agent composes its actions with the same
:class:`~rds_gym.agents.wrappers.ResidualMap`, so it acts in the plain environment.
"""

from __future__ import annotations

from rds_gym.agents.variant import Variant

__all__ = ["ResidualPPOVariant"]


class ResidualPPOVariant(Variant):
    """PPO learning a correction of the base DS (config ``configs/residual_ppo.yml``)."""

    name = "residual-ppo"
    algo_name = "PPO"
    config_file = "residual_ppo.yml"
    residual = True
