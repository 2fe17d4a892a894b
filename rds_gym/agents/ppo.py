"""The ``ppo`` learned baseline: stable-baselines3 PPO from a random policy (config ``configs/ppo.yml``).

This file is the whole of the variant (:class:`PPOVariant`, registered in
:data:`rds_gym.agents.variant.REGISTRY`); the other variants are :mod:`rds_gym.agents.bc_ppo` and
:mod:`rds_gym.agents.residual_ppo`. Training is :func:`rds_gym.agents.training.train`, the agent
:class:`rds_gym.agents.learned.LearnedAgent`, loading :func:`rds_gym.agents.loading.load_agent`.

**rl-baselines3-zoo as a client** (``pip install 'rds-gym[zoo]'``). Every config file here
(``ppo.yml``, ``bc_ppo.yml``, ``residual_ppo.yml``) is in the zoo's format and read by it unchanged
(bc-ppo's behaviour cloning is rds-gym's own and is skipped by the zoo, which trains plain PPO).
``rds-gym zoo`` (:mod:`rds_gym.agents.zoo`) is ``python -m rl_zoo3.train`` with the same arguments
and ``--env-kwargs`` merged over the config's ``env_kwargs`` (the zoo's own ``--env-kwargs`` replaces
them, dropping ``demos`` and ``reference_offsets``); ``-n`` is the zoo's budget (the bench's PPO: 1 M
steps; default the config's ``n_timesteps``, 200 k); ``--env`` defaults to ``rds_gym/LasaDraw-v0``
and ``--conf-file`` to the package's ``<algo>.yml`` (``ppo.yml`` here; name ``bc_ppo.yml``,
``residual_ppo.yml``, ... for the others). The bench's PPO agent on Sshape, seed 0::

    rds-gym zoo --algo ppo --env-kwargs shape:"'Sshape'" -n 1000000 --seed 0 -f logs

rds-gym evaluates the zoo's run folder without unpickling it (:func:`rds_gym.agents.loading.load_agent`)::

    rds-gym evaluate --agent logs/ppo/rds_gym-LasaDraw-v0_1        # the task is read from the run
    rds-gym record --agent logs/ppo/rds_gym-LasaDraw-v0_1 --out run.gif

The zoo's own ``enjoy`` takes ``--gym-packages rds_gym``; its ``record_video`` has no such option
and cannot see the ids unless ``rds_gym`` is imported first::

    python -c "import runpy, rds_gym; runpy.run_module('rl_zoo3.record_video', run_name='__main__')" \\
        --algo ppo --env rds_gym/LasaDraw-v0 -f logs --exp-id 1 -n 300 --env-kwargs shape:"'Sshape'"

**rds-gym's own training** of the same config: ``rds-gym train ppo --shape Sshape --out runs/ppo``
(``--hyperparams gamma:0.99 n_envs:2`` as the zoo's, ``--eval-freq``, ``--save-freq``,
``--resume runs/ppo``, ``--tensorboard`` with ``pip install 'rds-gym[tensorboard]'``).
"""

from __future__ import annotations

from rds_gym.agents.variant import Variant

__all__ = ["PPOVariant"]


class PPOVariant(Variant):
    """PPO from scratch with the zoo-format config ``configs/ppo.yml``."""

    name = "ppo"
    algo_name = "PPO"
    config_file = "ppo.yml"
