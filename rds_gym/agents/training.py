"""Training a learned baseline: one procedure for every registered :class:`~rds_gym.agents.variant.Variant`.

:func:`train` resolves the variant's zoo-format config (plus overrides), lets the variant work before
and after the model exists (behaviour cloning), evaluates the starting policy, learns, and saves the
final agent (:class:`~rds_gym.agents.learned.LearnedAgent`, atomically) with its learning curve.

Evaluation during training (:class:`EvalStartsCallback`, a plain SB3 ``BaseCallback``) runs
:func:`rds_gym.agents.episodes.run_episode` on the plain environment (no shaping, no noise beyond the
env's own, deterministic actions) from the *seen* (training) starts by default, every ``eval_freq``
environment steps, besides one before learning and one at the end. The default interval
(:func:`default_eval_freq`) keeps the cost proportionate: an evaluation step costs about what a
training step costs (measured: 1.0 vs 1.15 ms of CPU for ppo on LasaDraw), so evaluating at most
every ``EVAL_INTERVAL_FACTOR = 20`` times the steps one evaluation can take (3 starts x 700 steps in
LasaDraw: every 42 000 steps) costs at most ~5 % of training, and at most 10 evaluations run;
``eval_starts="all"`` adds the held-out starts to the curve (they are never used to select). The
best agent on the seen starts (success, then the environment's SEA) is kept in ``out / "best"``.
Checkpoints (``save_freq``) go to ``out / "checkpoints" / "steps_<N>"``; ``resume_from`` continues a
saved agent's training with its config, normalisation statistics and step count.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.callbacks import BaseCallback

import rds_gym  # noqa: F401  (registers the environments)
from rds_gym import persistence, validation
from rds_gym.agents.episodes import evaluate_starts, evaluation_starts, summarize
from rds_gym.agents.learned import LearnedAgent, json_default
from rds_gym.agents.variant import TrainContext, get_variant
from rds_gym.data import lasa
from rds_gym.envs import ENV_IDS, OBSERVATION_KWARGS, observation_kwargs, task_spec

__all__ = [
    "EVAL_INTERVAL_FACTOR",
    "MAX_EVALUATIONS",
    "default_eval_freq",
    "LASA_ENV_ID",
    "EvalStartsCallback",
    "TrainResult",
    "env_kwargs_for",
    "plain_env",
    "train",
]

LASA_ENV_ID = "rds_gym/LasaDraw-v0"
EVAL_INTERVAL_FACTOR = 20
"""The default evaluation interval is at least this many times one evaluation's worst-case steps."""
MAX_EVALUATIONS = 10
"""At most this many periodic evaluations by default (besides the one before learning and at the end)."""


def default_eval_freq(timesteps: int, n_starts: int, max_steps: int) -> int:
    """The default evaluation interval (env steps): ``max(timesteps // MAX_EVALUATIONS,
    EVAL_INTERVAL_FACTOR * n_starts * max_steps)`` (see the module docstring)."""
    return max(timesteps // MAX_EVALUATIONS, EVAL_INTERVAL_FACTOR * n_starts * max_steps, 1)


def env_kwargs_for(env_id: str, shape: str | None) -> dict[str, Any]:
    """The ``gym.make`` arguments choosing ``shape`` (LasaDraw only; ``ValueError`` elsewhere)."""
    validation.choice("env_id", env_id, ENV_IDS)
    if shape is not None and not isinstance(shape, str):
        raise TypeError(f"shape must be a string or None, got {shape!r}")
    if env_id == LASA_ENV_ID:
        if shape is None:
            return {}
        validation.choice("shape", shape, tuple(lasa.NAMES))
        return {"shape": shape}
    if shape is not None:
        raise ValueError(f"shape is only for {LASA_ENV_ID}; {env_id} takes shape=None, got {shape!r}")
    return {}


def plain_env(env_id: str, shape: str | None, observation: dict[str, Any] | None = None) -> gym.Env:
    """The environment every agent is evaluated in: registered defaults, only the shape chosen and
    the agent's observation arguments (:data:`rds_gym.envs.OBSERVATION_KWARGS`; others are refused)."""
    extra = dict(observation or {})
    if set(extra) - set(OBSERVATION_KWARGS):
        raise ValueError(
            f"plain_env takes only observation arguments {OBSERVATION_KWARGS}, got {sorted(extra)}"
        )
    return gym.make(env_id, **env_kwargs_for(env_id, shape), **extra)


@dataclass
class TrainResult:
    """What :func:`train` produced.

    Attributes
    ----------
    path : the output directory (the final agent; ``best/`` holds the best on the seen starts).
    env_steps : every environment step learning used (the algorithm's, plus BC's demonstration
        rollouts); evaluation episodes are not counted.
    wall_clock_s : training time (s), evaluations included.
    eval_seconds : of which evaluating.
    curve : one row per evaluation (``env_steps``, ``train_success``, ``train_sea``, ...), also in
        ``path / "curve.csv"``.
    """

    path: Path
    env_steps: int
    wall_clock_s: float
    curve: list[dict[str, float]] = field(default_factory=list)
    eval_seconds: float = 0.0


def _write_curve(path: Path, curve: list[dict[str, float]]) -> None:
    if not curve:
        return
    keys = list(dict.fromkeys(k for row in curve for k in row))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys)
    writer.writeheader()
    writer.writerows(curve)
    persistence.atomic_write_bytes(path, buf.getvalue().encode())


class EvalStartsCallback(BaseCallback):
    """Periodic evaluation from fixed starts of the plain environment, best-agent keeping, checkpoints.

    Every ``eval_freq`` calls (``eval_freq * n_envs`` env steps) it evaluates the current policy with
    :func:`rds_gym.agents.episodes.evaluate_starts`, appends a row to ``curve`` (and to the logger, so
    tensorboard shows ``eval/*``), keeps the best agent on the seen starts in ``best_dir``, and
    prints the row if ``verbose``. Every ``save_freq`` calls it saves a checkpoint.
    """

    def __init__(
        self,
        eval_env: gym.Env,
        make_agent: Callable[[], LearnedAgent],
        starts: Sequence[tuple[int, str]],
        eval_freq: int,
        best_dir: Path | None,
        steps_offset: int = 0,
        t0: float | None = None,
        curve_path: Path | None = None,
        save_freq: int | None = None,
        checkpoint_dir: Path | None = None,
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose=verbose)
        self.eval_env = eval_env
        self.make_agent = make_agent
        self.starts = list(starts)
        self.eval_freq = eval_freq
        self.best_dir = best_dir
        self.curve: list[dict[str, float]] = []
        self.steps_offset = steps_offset
        self.t0 = time.perf_counter() if t0 is None else t0
        self.best_key: tuple[float, float] | None = None
        self.curve_path = curve_path
        self.save_freq = save_freq
        self.checkpoint_dir = checkpoint_dir
        self.eval_seconds = 0.0
        self.eval_cpu_seconds = 0.0
        self.end_steps: int | None = None
        """The model's step count at the end of training, if known (skips an evaluation just before it)."""

    def evaluate_now(self, ppo_steps: int | None = None) -> dict[str, float]:
        """Evaluate, record a curve row, keep the best agent; returns the row.

        ``ppo_steps`` defaults to the model's step count (pass 0 before the first ``learn``). Without
        starts (``eval_starts="none"``) nothing is evaluated and ``{}`` is returned.
        """
        if not self.starts:
            return {}
        t_eval, c_eval = time.perf_counter(), time.process_time()
        agent = self.make_agent()
        steps = int(self.model.num_timesteps) if ppo_steps is None else ppo_steps
        row = {
            "env_steps": float(steps + self.steps_offset),
            "ppo_steps": float(steps),
            "wall_clock_s": time.perf_counter() - self.t0,
        }
        row.update(summarize(evaluate_starts(agent, self.eval_env, self.starts)))
        self.curve.append(row)
        if self.curve_path is not None:
            _write_curve(self.curve_path, self.curve)  # as it grows: a long run can be watched
        if ppo_steps is None:
            for key, value in row.items():
                self.logger.record(f"eval/{key}", value)
        score = (row["train_success"], -row["train_sea"])
        if self.best_key is None or score > self.best_key:
            self.best_key = score
            if self.best_dir is not None:
                agent.meta = {**agent.meta, "env_steps": int(row["env_steps"])}
                agent.save(self.best_dir)
        self.eval_seconds += time.perf_counter() - t_eval
        self.eval_cpu_seconds += time.process_time() - c_eval
        if self.verbose:
            held = f" held-out success {row['heldout_success']:.2f}" if "heldout_success" in row else ""
            print(
                f"[eval] steps {int(row['env_steps'])}: success {row['train_success']:.2f} "
                f"SEA {row['train_sea']:.0f} return {row['train_return']:.2f}{held} "
                f"({row['wall_clock_s']:.0f} s)",
                flush=True,
            )
        return row

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            remaining = self.end_steps - int(self.model.num_timesteps) if self.end_steps else None
            if remaining is None or remaining * 2 > self.eval_freq * self.training_env.num_envs:
                self.evaluate_now()  # (else the evaluation at the end is about to come)
        if self.save_freq and self.checkpoint_dir is not None and self.n_calls % self.save_freq == 0:
            agent = self.make_agent()
            steps = int(self.model.num_timesteps) + self.steps_offset
            agent.meta = {**agent.meta, "env_steps": steps}
            agent.save(self.checkpoint_dir / f"steps_{steps}")
        return True


def train(
    variant: str,
    env_id: str,
    shape: str | None,
    timesteps: int,
    seed: int,
    out: Path,
    config: dict | None = None,
    progress_bar: bool = False,
    tensorboard: bool = False,
    eval_freq: int | None = None,
    *,
    base_config: dict | None = None,
    eval_starts: str = "seen",
    save_freq: int | None = None,
    resume_from: Path | None = None,
    verbose: int = 0,
) -> TrainResult:
    """Train one learned baseline and save it (and its learning curve) in ``out``.

    Parameters
    ----------
    variant : a registered learned agent (:func:`rds_gym.agents.variant.variant_names`).
    env_id : ``"rds_gym/LasaDraw-v0"`` or ``"rds_gym/JointReshape-v0"``.
    shape : LASA shape for LasaDraw (``None``: the env's default, GShape, recorded); ``None`` for
        JointReshape.
    timesteps : total budget of environment steps (BC's rollouts and warm-up included); with
        ``resume_from``, the steps to add.
    seed : seeds torch, numpy, the environments.
    out : output directory: ``agent.json``, ``model.zip``, ``normalization.npz``, ``curve.csv``,
        ``best/``, ``config.json`` (the resolved hyper-parameters, ``n_timesteps`` = what ran) and, if
        asked, ``tb/`` and ``checkpoints/``.
    config : overrides merged (top-level keys) into the variant's entry in its YAML file.
    progress_bar : show SB3's progress bar (needs ``tqdm`` and ``rich``).
    tensorboard : write tensorboard logs to ``out / "tb"`` (needs the ``tensorboard`` extra).
    eval_freq : evaluate every this many env steps (default :func:`default_eval_freq`).
    base_config : what ``config`` overrides instead of the variant's YAML entry (a frozen base keeps a
        set of trials reproducible when the recommended YAML changes).
    eval_starts : ``"seen"`` (default: the training starts), ``"all"`` (also the held-out ones) or
        ``"none"`` (no evaluation during training: no curve, no ``best/``).
    save_freq : save a checkpoint every this many env steps (default: none).
    resume_from : a saved agent directory to continue (same variant, env and shape; its config).
    verbose : 1 prints each evaluation row.
    """
    spec_variant = get_variant(variant)
    kwargs_shape = env_kwargs_for(env_id, shape)
    timesteps = validation.positive_int("timesteps", timesteps)
    seed = validation.non_negative_int("seed", seed)
    if not isinstance(out, (str, Path)):
        raise TypeError(f"out must be a path, got {out!r}")
    out = Path(out)
    for name, value in (("config", config), ("base_config", base_config)):
        if value is not None and not isinstance(value, dict):
            raise TypeError(f"{name} must be a dict or None, got {type(value).__name__}")
    for name, flag in (("progress_bar", progress_bar), ("tensorboard", tensorboard)):
        if not isinstance(flag, bool):
            raise TypeError(f"{name} must be a bool, got {flag!r}")
    if eval_freq is not None:
        eval_freq = validation.positive_int("eval_freq", eval_freq)
    if save_freq is not None:
        save_freq = validation.positive_int("save_freq", save_freq)
    validation.choice("eval_starts", eval_starts, ("seen", "all", "none"))
    if tensorboard:
        try:
            import tensorboard as _tb  # type: ignore[import-not-found]  # noqa: F401
        except ImportError:
            raise ValueError(
                "tensorboard=True needs the tensorboard package (pip install 'rds-gym[tensorboard]')"
            ) from None
    previous: LearnedAgent | None = None
    if resume_from is not None and not spec_variant.resumable:
        raise ValueError(f"{variant} cannot be resumed: part of its training state is not saved with it")
    if resume_from is not None:
        previous = LearnedAgent.load(resume_from)
        previous.check_compatible(env_id, previous.shape if shape is None else shape)
        if previous.variant != variant:
            raise ValueError(f"{resume_from} is a {previous.variant} agent, not {variant}")
        shape = previous.shape
        kwargs_shape = env_kwargs_for(env_id, shape)
        base = copy.deepcopy(previous.meta["config"])
    else:
        base = spec_variant.load_config(env_id) if base_config is None else copy.deepcopy(base_config)
    merged = {**base, **(config or {})}
    plan = spec_variant.plan(merged)
    reserved = spec_variant.reserved_steps(plan) if previous is None else 0
    if timesteps <= reserved:
        raise ValueError(f"timesteps={timesteps} leaves no PPO steps after BC's {reserved} warm-up steps")

    import torch

    torch.set_num_threads(1)  # one core per training process: the machine is shared
    t0, c0 = time.perf_counter(), time.process_time()
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs = {**plan.env_kwargs, **kwargs_shape}
    ctx = TrainContext(env_id, shape, seed, env_kwargs, plan, out)

    pre_steps = spec_variant.before_model(ctx) if previous is None else 0
    learn_steps = timesteps - pre_steps - reserved
    if learn_steps <= 0:
        raise ValueError(
            f"timesteps={timesteps} leaves no PPO steps after BC's {pre_steps} demonstration steps "
            f"and {reserved} warm-up steps"
        )

    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    vec_cls = SubprocVecEnv if plan.vec_env == "subproc" else DummyVecEnv
    venv = make_vec_env(
        env_id, n_envs=plan.n_envs, seed=seed, env_kwargs=env_kwargs,
        wrapper_class=spec_variant.wrapper_class(ctx), vec_env_cls=vec_cls,
    )  # fmt: skip
    eval_env = plain_env(env_id, shape, observation_kwargs(env_kwargs))
    try:
        if plan.normalize is not None:
            venv = VecNormalize(venv, **plan.normalize)
            ctx.normalizer = venv
            if previous is not None and previous.normalizer is not None:
                stats = previous.normalizer.to_vecnormalize(venv.venv, training=True)
                venv.obs_rms, venv.ret_rms = stats.obs_rms, stats.ret_rms
        ctx.venv = venv
        tb_log = str(out / "tb") if tensorboard else None
        if previous is None:
            ctx.model = spec_variant.make_model(ctx, tb_log)
        else:
            ctx.model = previous.model
            ctx.model.set_env(venv)
            ctx.model.set_random_seed(seed)
            ctx.model.tensorboard_log = tb_log
        if env_id == LASA_ENV_ID and shape is None:
            shape = ctx.shape = str(venv.get_attr("shape", [0])[0])  # the registered default
        ran_config = {**merged, "n_timesteps": timesteps}
        persistence.atomic_write_bytes(
            out / "config.json", json.dumps(ran_config, indent=2, default=json_default).encode()
        )
        prior_steps = 0 if previous is None else int(previous.meta.get("env_steps", 0))
        ctx.meta = {
            "env_id": env_id,
            "shape": shape,
            "variant": variant,
            "algo": spec_variant.algo_name,
            "seed": seed,
            "env_kwargs": env_kwargs,
            "timesteps": timesteps + prior_steps,
            "config": json.loads(json.dumps(merged, default=json_default)),
        }
        if previous is not None:
            ctx.meta["continued_from"] = {"path": str(resume_from), "env_steps": prior_steps}
            for key in ("bc",):
                if key in previous.meta:
                    ctx.meta[key] = previous.meta[key]
        residual = spec_variant.residual_map(ctx)
        if previous is None:
            spec_variant.after_model(ctx)

        def make_agent() -> LearnedAgent:
            return LearnedAgent(ctx.model, ctx.normalizer, dict(ctx.meta), residual)

        spec = task_spec(eval_env)
        starts = evaluation_starts(spec)
        if eval_starts != "all":
            starts = [s for s in starts if s[1] == "seen" and eval_starts == "seen"]
        freq = eval_freq or default_eval_freq(timesteps, len(starts), spec.max_steps)
        per_env = max(1, freq // plan.n_envs)
        save_per_env = None if save_freq is None else max(1, save_freq // plan.n_envs)
        offset = pre_steps + prior_steps - (0 if previous is None else int(ctx.model.num_timesteps))
        callback = EvalStartsCallback(
            eval_env, make_agent, starts, per_env, out / "best", steps_offset=offset, t0=t0,
            curve_path=out / "curve.csv", save_freq=save_per_env, checkpoint_dir=out / "checkpoints",
            verbose=verbose,
        )  # fmt: skip
        callback.model = ctx.model
        if eval_freq is None:  # an explicit eval_freq evaluates at every multiple, as asked
            callback.end_steps = int(ctx.model.num_timesteps) + learn_steps + reserved
        # The curve starts at the policy learning starts from (random, behaviour-cloned, the bare DS).
        callback.evaluate_now(ppo_steps=int(ctx.model.num_timesteps))
        spec_variant.learn(ctx, learn_steps + reserved, callback, progress_bar, previous is not None)
        env_steps = int(ctx.model.num_timesteps) + offset
        if starts and (not callback.curve or callback.curve[-1]["env_steps"] != env_steps):
            callback.evaluate_now()
        ctx.meta["env_steps"] = env_steps
        ctx.meta["ppo_steps"] = int(ctx.model.num_timesteps)
        make_agent().save(out)
    finally:
        (ctx.venv or venv).close()
        eval_env.close()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    _write_curve(out / "curve.csv", callback.curve)
    summary = {
        "env_steps": env_steps,
        "wall_clock_s": wall,
        "eval_seconds": callback.eval_seconds,
        "cpu_seconds": cpu,
        "eval_cpu_seconds": callback.eval_cpu_seconds,
        "bc_final_mse": ctx.meta.get("bc", {}).get("final_mse"),
    }
    persistence.atomic_write_bytes(out / "train_summary.json", json.dumps(summary, indent=2).encode())
    return TrainResult(out, env_steps, wall, callback.curve, callback.eval_seconds)
