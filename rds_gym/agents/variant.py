"""What a learned agent kind is: a :class:`Variant` strategy, and the registry of them.

Training (:func:`rds_gym.agents.training.train`) is one procedure; what differs between learned
baselines is a strategy object with a few hooks, each with a default:

============================  ==============================================================
``name``, ``algo_name``       the registry name (``"bc-ppo"``) and the SB3 algorithm (``"PPO"``)
``config_file``               its zoo-format YAML in ``rds_gym/agents/configs``
``sections``                  its own config sections and their defaults (bc-ppo: ``bc``), kept in
                              the file's top-level ``rds_gym_<section>`` tables, out of the zoo's way
``residual``                  whether it trains through a residual wrapper (exactly one)
``steps_environment``         whether its budget is environment steps (bc: no, it learns from the
                              demonstrations alone)
``residual_wrapper``          which one: ``ResidualDSAction`` (the linear base) or ``RDSResidualAction``
``policy(ctx)``               the SB3 policy built (default ``"MlpPolicy"``; the RDS residual
                              agents' zero-mean policies)
``wrapper_class(ctx)``        the training environments' wrapper (default the config's
                              ``env_wrapper``; the RDS residual agents hand it their fitted base)
``check(plan)``               refuse a config that cannot be right for it
``before_model(ctx)``         work before the model exists; returns the env steps it used (BC's data)
``model_class``               the class built (default ``algo``; bc-ppo-kl: ``AnchoredPPO``)
``model_kwargs(ctx)``         its arguments (default the config's; sac-demo adds its replay buffer)
``after_model(ctx)``          work on the fresh model (BC's fit)
``learn(ctx, steps, ...)``    spend the remaining budget (bc-ppo: a frozen-actor warm-up, then PPO)
``rebuilt_entries(plan)``     extra serialised SB3 entries a safe load must rebuild (off-policy algos)
============================  ==============================================================

**Adding a learned agent** (e.g. SAC) is one file plus one registry line:

1. ``rds_gym/agents/sac.py`` with ``class SACVariant(Variant)`` setting ``name = "sac"``,
   ``algo_name = "SAC"``, ``config_file = "sac.yml"`` and overriding the hooks it needs (for an
   off-policy algorithm, ``rebuilt_entries`` returns the replay-buffer entries SB3 serialises, e.g.
   ``{"replay_buffer_class": None, "replay_buffer_kwargs": {}, "target_entropy": ...}``);
2. ``rds_gym/agents/configs/sac.yml`` in rl-baselines3-zoo's format (an entry per env id, or ``default``);
3. one line in :data:`REGISTRY`: ``"sac": "rds_gym.agents.sac:SACVariant"``.

Training, saving, safe loading (:func:`rds_gym.agents.loading.load_agent`), ``rds-gym train`` /
``evaluate`` and the bench's learned jobs then know it by its name.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.agents.config import CONFIG_DIR, Plan, load_entry, resolve

__all__ = ["PPO_VARIANTS", "REGISTRY", "TrainContext", "Variant", "get_variant", "variant_names"]

REGISTRY: dict[str, str] = {
    "ppo": "rds_gym.agents.ppo:PPOVariant",
    "bc-ppo": "rds_gym.agents.bc_ppo:BCPPOVariant",
    "bc-ppo-kl": "rds_gym.agents.bc_ppo:BCPPOKLVariant",
    "residual-ppo": "rds_gym.agents.residual_ppo:ResidualPPOVariant",
    "bc": "rds_gym.agents.bc_demos:BCVariant",
    "sac": "rds_gym.agents.sac:SACVariant",
    "tqc": "rds_gym.agents.sac:TQCVariant",
    "sac-demo": "rds_gym.agents.sac:SACDemoVariant",
    "residual-sac": "rds_gym.agents.sac:ResidualSACVariant",
    "rds-residual-ppo": "rds_gym.agents.rds_residual:RDSResidualPPOVariant",
    "rds-residual-sac": "rds_gym.agents.rds_residual:RDSResidualSACVariant",
}
"""Every learned agent kind: its name and where its :class:`Variant` lives (imported on first use)."""

PPO_VARIANTS: tuple[str, ...] = ("ppo", "bc-ppo", "bc-ppo-kl", "residual-ppo")
"""The PPO baselines (:mod:`~rds_gym.agents.ppo`, :mod:`~rds_gym.agents.bc_ppo`,
:mod:`~rds_gym.agents.residual_ppo`); ``rds-residual-ppo`` is PPO too, as the residual of the fitted
Linear+RDS agent (:mod:`~rds_gym.agents.rds_residual`). Every learned agent: :func:`variant_names`."""


def variant_names() -> tuple[str, ...]:
    """The registered learned agents, in registry order."""
    return tuple(REGISTRY)


def get_variant(name: str) -> Variant:
    """The :class:`Variant` registered as ``name`` (``ValueError`` listing the known ones)."""
    validation.choice("variant", name, tuple(REGISTRY))
    module, _, cls_name = REGISTRY[name].partition(":")
    cls = getattr(importlib.import_module(module), cls_name)
    variant = cls()
    if variant.name != name:
        raise RuntimeError(f"registry entry {name!r} points to a variant named {variant.name!r}")
    return variant  # type: ignore[no-any-return]


@dataclass
class TrainContext:
    """What a training run has built so far, handed to a variant's hooks.

    Attributes
    ----------
    env_id, shape, seed : the run's.
    env_kwargs : the training environments' ``gym.make`` arguments (config's, plus the shape).
    plan : the resolved config.
    out : the output directory.
    venv : the training vector env (set before ``after_model``).
    normalizer : its ``VecNormalize`` (or ``None``).
    model : the SB3 model (set before ``after_model``).
    meta : what ``agent.json`` records; hooks may add entries (bc-ppo: ``meta["bc"]``).
    data : scratch space shared between a variant's hooks.
    """

    env_id: str
    shape: str | None
    seed: int
    env_kwargs: dict[str, Any]
    plan: Plan
    out: Path
    venv: Any = None
    normalizer: Any = None
    model: Any = None
    meta: dict[str, Any] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)


class Variant:
    """A learned agent kind (see the module docstring). Subclasses set the class attributes."""

    name: str = ""
    algo_name: str = "PPO"
    config_file: str = ""
    sections: dict[str, dict[str, Any]] = {}
    residual: bool = False
    residual_wrapper: str = "ResidualDSAction"
    """The residual wrapper a residual variant trains through (a class of :mod:`rds_gym.agents.wrappers`)."""
    steps_environment: bool = True
    """Whether training steps the environment (its budget is environment steps); ``False`` for a
    variant that learns from the demonstrations alone (behaviour cloning: 0 environment samples)."""
    resumable: bool = True
    """Whether a saved agent holds all its training state (``train(resume_from=...)`` refuses it if not)."""

    @property
    def algo(self) -> type:
        """The stable-baselines3 (or sb3-contrib) algorithm class."""
        import stable_baselines3

        cls = getattr(stable_baselines3, self.algo_name, None)
        if cls is None:
            import sb3_contrib  # type: ignore[import-not-found]

            cls = getattr(sb3_contrib, self.algo_name)
        return cls  # type: ignore[no-any-return]

    # -- configuration --------------------------------------------------------------------------------
    def load_config(self, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
        """The entry of ``env_id`` (else ``default``) in this variant's YAML file (or ``path``), with its
        own :attr:`sections` from the file's top-level ``rds_gym_<section>`` tables
        (:func:`~rds_gym.agents.config.load_entry`)."""
        file = CONFIG_DIR / self.config_file if path is None else Path(path)
        return load_entry(file, env_id, tuple(self.sections))

    def plan(self, config: dict[str, Any]) -> Plan:
        """``config`` resolved for this variant's algorithm and checked by :meth:`check`."""
        plan = resolve(config, self.algo, self.sections)
        self.check(plan)
        return plan

    def check(self, plan: Plan) -> None:
        """Refuse configs that cannot be meant: residual wrappers, shaping at another discount."""
        from rds_gym.agents.wrappers import PotentialShaping, RDSResidualAction, ResidualDSAction

        owners = {
            "ResidualDSAction": "the residual-ppo variant",
            "RDSResidualAction": "the rds-residual variants",
        }
        for wrapper in (ResidualDSAction, RDSResidualAction):
            used = [kw for cls, kw in plan.wrappers if cls is wrapper]
            own = self.residual and wrapper.__name__ == self.residual_wrapper
            if own and len(used) != 1:
                raise ValueError(
                    f"{self.name} needs exactly one rds_gym.agents.wrappers.{wrapper.__name__} env_wrapper"
                )
            if not own and used:
                raise ValueError(
                    f"{self.name} must not use {wrapper.__name__} (that is {owners[wrapper.__name__]})"
                )
        for cls, kw in plan.wrappers:
            if cls is PotentialShaping and float(kw.get("gamma", np.nan)) != plan.gamma:
                raise ValueError(
                    f"PotentialShaping gamma ({kw.get('gamma')}) must equal the learner's gamma "
                    f"({plan.gamma}): only then does the shaping leave the optimal policy unchanged"
                )

    def reserved_steps(self, plan: Plan) -> int:
        """Env steps of the budget this variant spends outside plain learning (checked before a run)."""
        return 0

    # -- training hooks -------------------------------------------------------------------------------
    def before_model(self, ctx: TrainContext) -> int:
        """Work before the model exists; returns the environment steps it used (counted in the budget)."""
        return 0

    @property
    def model_class(self) -> type:
        """The class :meth:`make_model` builds: :attr:`algo`, or a subclass of it (bc-ppo-kl's)."""
        return self.algo

    def model_kwargs(self, ctx: TrainContext) -> dict[str, Any]:
        """The algorithm's keyword arguments: the config's, plus what a variant adds (a replay buffer)."""
        return dict(ctx.plan.algo_kwargs)

    def policy(self, ctx: TrainContext) -> Any:
        """The policy :meth:`make_model` builds: SB3's ``"MlpPolicy"``, or a subclass of the algorithm's
        (a saved agent is loaded as ``MlpPolicy`` with its weights: the subclass only initialises)."""
        return "MlpPolicy"

    def wrapper_class(self, ctx: TrainContext) -> Any:
        """The ``wrapper_class`` of the training environments: the config's ``env_wrapper``, in order."""
        from rds_gym.agents.config import apply_wrappers

        return apply_wrappers(ctx.plan.wrappers)

    def make_model(self, ctx: TrainContext, tensorboard_log: str | None) -> Any:
        """The fresh SB3 model on ``ctx.venv``: :attr:`model_class` with :meth:`model_kwargs`."""
        return self.model_class(
            self.policy(ctx), ctx.venv, seed=ctx.seed, verbose=0, device="cpu",
            tensorboard_log=tensorboard_log, **self.model_kwargs(ctx),
        )  # fmt: skip

    def after_model(self, ctx: TrainContext) -> None:
        """Work on the fresh model before the first evaluation (BC's fit)."""

    def learn(self, ctx: TrainContext, steps: int, callback: Any, progress_bar: bool, resume: bool) -> None:
        """Spend ``steps`` environment steps learning."""
        ctx.model.learn(
            steps, callback=callback, progress_bar=progress_bar, reset_num_timesteps=not resume,
            tb_log_name=self.name,
        )  # fmt: skip

    def rebuilt_entries(self, plan: Plan) -> dict[str, Any]:
        """Serialised SB3 archive entries beyond :data:`rds_gym.agents.files.REBUILT_ENTRIES` that a safe
        load rebuilds for this algorithm (name → value)."""
        return {}

    def residual_map(self, ctx: TrainContext) -> Any:
        """The action map of a residual agent (``None`` for the others)."""
        if not self.residual:
            return None
        return ctx.venv.get_attr("residual", [0])[0]
