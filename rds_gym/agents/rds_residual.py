"""Residual RL on RDS itself: ``rds-residual-ppo`` and ``rds-residual-sac``.

The base is the DS agent of the bench's Linear+RDS row: the same method, settings and training
demonstrations (0-2), fitted by :func:`rds_gym.agents.wrappers.fit_rds_base` once per training run
and handed to every training environment (:class:`~rds_gym.agents.wrappers.RDSResidualAction`). The
policy's action is a correction ``a_res`` in ``[-1, 1]^dim`` and the environment's command is

    ``clip(b(x, s) + authority * a_res, -1, 1)``,

``b(x, s)`` the DS agent's own action (at its own clock state ``s``), ``authority`` =
:data:`~rds_gym.agents.wrappers.AUTHORITY` (0.25 of the speed limit; why, there).

**Zero at initialisation.** The policies are built with the output layer of their action mean set
to zero (weights and bias; :class:`ZeroMeanActorCriticPolicy`, :class:`ZeroMeanSACPolicy`), so the
deterministic action of a fresh agent is exactly ``a_res = 0`` (PPO: the Gaussian's mean; SAC:
``tanh`` of it) and its rollouts are the Linear+RDS agent's, step for step. Exploration is untouched:
PPO's ``log_std`` and SAC's ``log_std`` layer and warm-up are the configs'. A saved agent is loaded
with plain ``MlpPolicy`` and its weights (the subclasses only initialise).

**Saved** as every learned agent (:class:`~rds_gym.agents.learned.LearnedAgent`), plus the fitted
base as a DS agent file (``residual_base.npz``, rds-gym's safe format), so it acts in the plain
environment through :func:`rds_gym.agents.loading.load_agent` and the bench.

**Names.** ``residual-ppo`` / ``residual-sac`` stay what they were (the clipped linear base
``-3 (x - goal)`` with full authority), since the committed offsets-track records were trained and
are re-read under those names; these are new agents, so they get new names.

**Settings.** PPO's are ``configs/ppo.yml``'s LasaDraw entry (the searched trial, its potential
shaping included); SAC's are ``configs/sac.yml``'s (SAC is not searched yet): the residual agents
inherit their base learner's settings (``configs/rds_residual_ppo.yml``, ``rds_residual_sac.yml``;
a test checks they agree).
"""

from __future__ import annotations

import time
from typing import Any

import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.sac.policies import Actor, SACPolicy

from rds_gym.agents.config import Plan, apply_wrappers
from rds_gym.agents.sac import SACVariant
from rds_gym.agents.variant import TrainContext, Variant

__all__ = [
    "RDSResidualPPOVariant",
    "RDSResidualSACVariant",
    "ZeroMeanActorCriticPolicy",
    "ZeroMeanSACPolicy",
    "initial_agent",
]


def _zero_linear(layer: Any) -> None:
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()


class ZeroMeanActorCriticPolicy(ActorCriticPolicy):
    """SB3's ``MlpPolicy`` for PPO whose action mean starts at zero: the last layer of the action net
    (weights and bias) is zeroed after SB3's own initialisation. ``log_std`` is kept (exploration)."""

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        _zero_linear(self.action_net)


class ZeroMeanSACPolicy(SACPolicy):
    """SB3's ``MlpPolicy`` for SAC whose actor's mean layer starts at zero, so the deterministic action
    ``tanh(mean)`` is zero; the ``log_std`` layer is SB3's (exploration)."""

    def make_actor(self, features_extractor: Any = None) -> Actor:
        actor = super().make_actor(features_extractor)
        _zero_linear(actor.mu)
        return actor


class _RDSResidual:
    """What the two RDS residual variants share: one fitted base for all training environments."""

    residual = True
    residual_wrapper = "RDSResidualAction"

    def _wrapper_kwargs(self, plan: Plan) -> dict[str, Any]:
        from rds_gym.agents.wrappers import RDSResidualAction

        return next(kw for cls, kw in plan.wrappers if cls is RDSResidualAction)

    def before_model(self, ctx: TrainContext) -> int:
        """Fit the base once, on the plain environment's training demonstrations (no env samples)."""
        from rds_gym.agents.wrappers import fit_rds_base
        from rds_gym.envs import task_spec

        method = self._wrapper_kwargs(ctx.plan).get("method", "Linear+RDS")
        spec = task_spec(ctx.env_id, **ctx.env_kwargs)  # the task alone: no simulation
        t0 = time.perf_counter()
        ctx.data["base"] = fit_rds_base(spec, method)
        ctx.data["base_fit_seconds"] = time.perf_counter() - t0
        return 0

    def wrapper_class(self, ctx: TrainContext) -> Any:
        """The config's wrappers, the residual one given the base fitted in :meth:`before_model`
        (a resumed run, which skips it, fits the same base again in each environment)."""
        from rds_gym.agents.wrappers import RDSResidualAction

        base = ctx.data.get("base")
        if base is None:
            return apply_wrappers(ctx.plan.wrappers)
        return apply_wrappers(
            [(cls, {**kw, "base": base} if cls is RDSResidualAction else kw) for cls, kw in ctx.plan.wrappers]
        )

    def after_model(self, ctx: TrainContext) -> None:
        from rds_gym.agents.episodes import train_demos

        residual = ctx.venv.get_attr("residual", [0])[0]
        ctx.meta["residual_base"] = {
            "method": residual.method,
            "authority": residual.authority,
            "demos": list(train_demos(residual.base.spec)),
            "fit_seconds": ctx.data.get("base_fit_seconds"),
        }


class RDSResidualPPOVariant(_RDSResidual, Variant):
    """PPO learning a bounded correction of the Linear+RDS agent (``configs/rds_residual_ppo.yml``)."""

    name = "rds-residual-ppo"
    algo_name = "PPO"
    config_file = "rds_residual_ppo.yml"

    def policy(self, ctx: TrainContext) -> Any:
        return ZeroMeanActorCriticPolicy


class RDSResidualSACVariant(_RDSResidual, SACVariant):
    """SAC learning a bounded correction of the Linear+RDS agent (``configs/rds_residual_sac.yml``)."""

    name = "rds-residual-sac"
    config_file = "rds_residual_sac.yml"

    def policy(self, ctx: TrainContext) -> Any:
        return ZeroMeanSACPolicy


def initial_agent(
    variant: str,
    env_id: str,
    shape: str | None,
    seed: int = 0,
    base: Any = None,
    config: dict[str, Any] | None = None,
) -> Any:
    """The agent a training run of ``variant`` (an RDS residual one) starts from, untrained.

    Built with the variant's own hooks, as :func:`rds_gym.agents.training.train` builds it before
    its first evaluation (the config, the training environments' wrappers, the zero-mean policy, the
    observation normalisation), on ``base`` if given (a fitted
    :class:`~rds_gym.agents.ds_agent.DSAgent` for this env and shape) or on a base fitted here. Its
    deterministic actions are the base's: the tests check step 0 against the Linear+RDS row.
    """
    from pathlib import Path

    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from rds_gym.agents.learned import LearnedAgent
    from rds_gym.agents.training import env_kwargs_for
    from rds_gym.agents.variant import get_variant

    v = get_variant(variant)
    if not isinstance(v, _RDSResidual):
        raise ValueError(f"initial_agent builds the RDS residual agents, not {variant!r}")
    kwargs_shape = env_kwargs_for(env_id, shape)
    merged = {**v.load_config(env_id), **(config or {})}
    plan = v.plan(merged)
    ctx = TrainContext(env_id, shape, seed, {**plan.env_kwargs, **kwargs_shape}, plan, Path("."))
    if base is None:
        v.before_model(ctx)
    else:
        ctx.data["base"] = base
    venv = make_vec_env(
        env_id, n_envs=plan.n_envs, seed=seed, env_kwargs=ctx.env_kwargs, wrapper_class=v.wrapper_class(ctx),
        vec_env_cls=DummyVecEnv,
    )  # fmt: skip
    try:
        if plan.normalize is not None:
            venv = VecNormalize(venv, **plan.normalize)
            ctx.normalizer = venv
        ctx.venv = venv
        ctx.model = v.make_model(ctx, None)
        ctx.meta = {
            "env_id": env_id, "shape": shape, "variant": variant, "algo": v.algo_name, "seed": seed,
            "env_kwargs": ctx.env_kwargs, "timesteps": 0, "env_steps": 0, "config": merged,
        }  # fmt: skip
        v.after_model(ctx)
        return LearnedAgent(ctx.model, ctx.normalizer, ctx.meta, v.residual_map(ctx))
    finally:
        venv.close()
