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

Compatibility: the names this module exported before the split (``train``, ``load``, ``load_config``,
``evaluate_starts``, ...) are re-exported at the bottom; new code imports them from their homes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rds_gym.agents.variant import Variant

__all__ = ["PPOVariant"]


class PPOVariant(Variant):
    """PPO from scratch with the zoo-format config ``configs/ppo.yml``."""

    name = "ppo"
    algo_name = "PPO"
    config_file = "ppo.yml"


# -- compatibility names (before the split everything lived here) --------------------------------------
from rds_gym.agents import bc as _bc  # noqa: E402
from rds_gym.agents.config import CONFIG_DIR, apply_wrappers  # noqa: E402
from rds_gym.agents.episodes import LOOSE_FACTOR, TRAIN_DEMOS, evaluate_starts, evaluation_starts, summarize  # noqa: E402
from rds_gym.agents.learned import LearnedAgent, PPOAgent  # noqa: E402
from rds_gym.agents.training import LASA_ENV_ID, TrainResult, plain_env, train  # noqa: E402
from rds_gym.agents.variant import REGISTRY, get_variant, variant_names  # noqa: E402

PPO_FILES = ("rds_gym.agents.ppo", "rds_gym.agents.bc_ppo", "rds_gym.agents.residual_ppo")
VARIANTS: tuple[str, ...] = tuple(n for n in variant_names() if REGISTRY[n].split(":")[0] in PPO_FILES)
"""The PPO baselines (this file's and its two siblings'); every learned agent: :func:`variant_names`."""
CONFIG_FILES: dict[str, str] = {name: get_variant(name).config_file for name in VARIANTS}
teacher_action = _bc.teacher_action
demonstration_pairs = _bc.demonstration_pairs
behaviour_clone = _bc.behaviour_clone


def load_config(variant: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The hyper-parameters of ``variant`` on ``env_id`` (:meth:`Variant.load_config`)."""
    from rds_gym import validation
    from rds_gym.envs import ENV_IDS

    validation.choice("env_id", env_id, ENV_IDS)
    return get_variant(variant).load_config(env_id, path)


def _resolve(variant: str, config: dict[str, Any]) -> Any:
    return get_variant(variant).plan(config)


_wrap = apply_wrappers


def load(path: Path, trust: bool = False) -> LearnedAgent:
    """Load an agent saved by :func:`train` (:meth:`LearnedAgent.load`)."""
    return LearnedAgent.load(path, trust=trust)


__all__ += [
    "CONFIG_DIR", "CONFIG_FILES", "LASA_ENV_ID", "LOOSE_FACTOR", "TRAIN_DEMOS", "VARIANTS", "PPOAgent",
    "TrainResult", "evaluate_starts", "evaluation_starts", "load", "load_config", "plain_env", "summarize",
    "teacher_action", "train",
]  # fmt: skip
