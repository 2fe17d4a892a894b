"""The ``bc-ppo`` learned baseline: behaviour cloning, a value warm-up, then PPO.

The policy's mean is first fitted by behaviour cloning (:mod:`rds_gym.agents.bc`) to the actions of
a teacher that drives the environment along each *training* demonstration (the ones the DS agents
learn from), then PPO runs with the actor frozen for ``bc.value_warmup_steps`` so the value function
catches up, then plain PPO. The observation normalisation is fitted to the BC data and, with
``bc.freeze_obs_normalization``, frozen (:class:`~rds_gym.agents.bc.FrozenRunningMeanStd`).

Its config ``configs/bc_ppo.yml`` is zoo format: rl-baselines3-zoo reads it as it is (and trains
plain PPO from it). The behaviour-cloning settings live in the file's top-level ``rds_gym_bc`` table,
keyed by environment id like the entries, which the zoo never reads; the shared
:meth:`~rds_gym.agents.variant.Variant.load_config` puts them into the entry as its ``bc`` section
(keys and defaults :data:`~rds_gym.agents.bc.BC_DEFAULTS`), which is also where a config override
(``config={"bc": {...}}``) sets them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.agents.bc import (
    BC_DEFAULTS,
    FrozenRunningMeanStd,
    actor_parameters,
    behaviour_clone,
    demonstration_pairs,
)
from rds_gym.agents.config import Plan, section_table
from rds_gym.agents.variant import TrainContext, Variant

__all__ = ["ANCHOR_DEFAULTS", "BC_TABLE", "BCPPOKLVariant", "BCPPOVariant"]

BC_TABLE = section_table("bc")
"""The top-level table of ``bc_ppo.yml`` holding the behaviour-cloning settings per environment id."""


class BCPPOVariant(Variant):
    """Behaviour cloning, then PPO (config ``configs/bc_ppo.yml``)."""

    name = "bc-ppo"
    algo_name = "PPO"
    config_file = "bc_ppo.yml"
    sections = {"bc": BC_DEFAULTS}

    def reserved_steps(self, plan: Plan) -> int:
        return validation.non_negative_int("value_warmup_steps", plan.sections["bc"]["value_warmup_steps"])

    def before_model(self, ctx: TrainContext) -> int:
        bc = ctx.plan.sections["bc"]
        obs, acts, steps = demonstration_pairs(
            ctx.env_id, ctx.env_kwargs,
            validation.positive_int("rollouts_per_demo", bc["rollouts_per_demo"]),
            validation.non_negative("action_noise", bc["action_noise"]),
            validation.positive("tracking_gain", bc["tracking_gain"]), ctx.seed,
        )  # fmt: skip
        ctx.data["bc"] = (obs, acts, steps)
        return steps

    def after_model(self, ctx: TrainContext) -> None:
        from stable_baselines3.common.running_mean_std import RunningMeanStd

        bc = ctx.plan.sections["bc"]
        obs, acts, steps = ctx.data.pop("bc")
        normalizer = ctx.normalizer
        if normalizer is not None and normalizer.norm_obs:
            # The policy must see BC's observations as PPO will: start the running statistics from them.
            frozen = bool(bc["freeze_obs_normalization"])
            rms = FrozenRunningMeanStd(shape=obs.shape[1:]) if frozen else RunningMeanStd(shape=obs.shape[1:])
            rms.mean = obs.mean(axis=0).astype(np.float64)
            rms.var = obs.var(axis=0).astype(np.float64)
            rms.count = float(len(obs))
            normalizer.obs_rms = rms
            obs = np.asarray(normalizer.normalize_obs(obs))
        loss = behaviour_clone(
            ctx.model, obs, acts, validation.positive_int("epochs", bc["epochs"]),
            validation.positive_int("batch_size", bc["batch_size"]),
            validation.positive("learning_rate", bc["learning_rate"]), ctx.seed,
        )  # fmt: skip
        ctx.meta["bc"] = {**bc, "pairs": len(obs), "demo_steps": steps, "final_mse": loss}

    def learn(self, ctx: TrainContext, steps: int, callback: Any, progress_bar: bool, resume: bool) -> None:
        warmup = 0 if resume else self.reserved_steps(ctx.plan)
        if warmup > 0:
            actor = actor_parameters(ctx.model)
            for p in actor:
                p.requires_grad_(False)
            ctx.model.learn(warmup, callback=callback, progress_bar=progress_bar, tb_log_name="warmup")
            for p in actor:
                p.requires_grad_(True)
        ctx.model.learn(
            steps - warmup, callback=callback, progress_bar=progress_bar,
            reset_num_timesteps=warmup == 0 and not resume, tb_log_name=self.name,
        )  # fmt: skip


ANCHOR_DEFAULTS: dict[str, Any] = {"beta": 1.0}
"""The ``anchor`` section of ``bc-ppo-kl`` (top-level table ``rds_gym_anchor`` of ``bc_ppo.yml``).

``beta`` weights ``KL(pi || pi_BC)`` in nats against PPO's surrogate, whose advantages are normalised
to unit standard deviation per minibatch: at 1 a nat of divergence from the clone costs what one
standard deviation of advantage gains. Fixed from that scale before any run, not tuned."""


class BCPPOKLVariant(BCPPOVariant):
    """bc-ppo with a KL anchor to the cloned policy (:class:`~rds_gym.agents.kl_anchor.AnchoredPPO`).

    Everything else is bc-ppo's: the same config entries (``bc_ppo.yml``), behaviour cloning, the
    frozen-actor value warm-up and PPO's settings, so the two rows differ by the anchor alone. The
    anchor is the policy right after cloning, with weight ``anchor.beta`` for the whole budget. It is
    not saved with the agent, so a run cannot be resumed (it would continue as bc-ppo).
    """

    name = "bc-ppo-kl"
    sections = {"bc": BC_DEFAULTS, "anchor": ANCHOR_DEFAULTS}
    resumable = False

    @property
    def model_class(self) -> type:
        from rds_gym.agents.kl_anchor import AnchoredPPO

        return AnchoredPPO

    def after_model(self, ctx: TrainContext) -> None:
        super().after_model(ctx)
        beta = validation.non_negative("anchor beta", ctx.plan.sections["anchor"]["beta"])
        ctx.model.set_anchor(beta)
        ctx.meta["anchor"] = {"beta": beta}
