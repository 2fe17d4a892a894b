"""Learned baselines: stable-baselines3 PPO from scratch, warm-started by behaviour cloning, and residual.

The three variants (:data:`VARIANTS`) share the environment, its reward and the evaluation:

- ``"ppo"``: PPO from a random policy.
- ``"bc-ppo"``: the policy's mean is first fitted by behaviour cloning to the actions of a teacher that
  drives the environment along each *training* demonstration (the same demonstrations the DS agents
  learn from, see :func:`demonstration_pairs`), then PPO runs with the actor frozen for a few rollouts
  so the value function catches up (``bc.value_warmup_steps``), then plain PPO. The observation
  normalisation is fitted to the BC data and then frozen (:class:`FrozenRunningMeanStd`).
- ``"residual-ppo"``: residual RL on the base DS ``xdot = -3 (x - goal)``: the policy outputs a
  correction added to ``f(x) / max_speed`` (:class:`rds_gym.agents.wrappers.ResidualDSAction`).

Hyper-parameters come from rl-baselines3-zoo-style YAML files in ``rds_gym/agents/configs`` keyed by
environment id (``ppo.yml``, ``bc_ppo.yml``, ``residual_ppo.yml``); the plain-PPO one is readable by
``rl_zoo3.train --gym-packages rds_gym --conf-file rds_gym/agents/configs/ppo.yml``. Training-only
wrappers (reward shaping, :mod:`rds_gym.agents.wrappers`) are named in the configs' ``env_wrapper``;
why each is there is recorded in ``results/bench/ppo_tuning.md``.

Evaluation (:func:`evaluate_starts`) is the same for every agent: the plain environment (no shaping,
no noise), deterministic actions, one episode from the start of each demonstration; success is the
environment's own (goal tolerance reached, the episode terminates) and a looser one, the episode
ending within :data:`LOOSE_FACTOR` times the tolerance of the goal. :func:`train` evaluates so
periodically (the learning curve) and keeps, besides the final agent, the best one on the training
starts in ``out / "best"``.
"""

from __future__ import annotations

import copy
import csv
import inspect
import json
import pickle
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import yaml  # type: ignore[import-untyped]
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

import rds_gym  # noqa: F401  (registers the environments)
from rds_gym import validation
from rds_gym.agents.wrappers import WRAPPERS, PotentialShaping, ResidualDSAction, ResidualMap, task_facts
from rds_gym.data import lasa
from rds_gym.envs import ENV_IDS

VARIANTS: tuple[str, ...] = ("ppo", "bc-ppo", "residual-ppo")
"""The learned baselines."""

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
"""Where the per-variant YAML files live."""
CONFIG_FILES: dict[str, str] = {"ppo": "ppo.yml", "bc-ppo": "bc_ppo.yml", "residual-ppo": "residual_ppo.yml"}

LASA_ENV_ID = "rds_gym/LasaDraw-v0"
TRAIN_DEMOS: tuple[int, ...] = (0, 1, 2)
"""The demonstrations every learner gets (LasaDraw): the first three of the shape, as in the paper."""
HELD_OUT_DEMOS: tuple[int, ...] = (3, 4, 5, 6)
"""LasaDraw demonstrations whose starts are only used to evaluate."""
LOOSE_FACTOR = 5.0
"""Loose success: the episode ends within ``LOOSE_FACTOR x goal_tolerance`` (5 mm in LasaDraw)."""

FORMAT_VERSION = 1
"""Version of the saved agent directory (``agent.json`` + ``model.zip`` + ``vecnormalize.pkl``)."""

BC_DEFAULTS: dict[str, Any] = {
    "rollouts_per_demo": 8,
    "action_noise": 0.2,
    "tracking_gain": 5.0,
    "epochs": 200,
    "batch_size": 256,
    "learning_rate": 1e-3,
    "value_warmup_steps": 20_000,
    "freeze_obs_normalization": True,
}
"""Behaviour-cloning settings (``bc`` section of ``bc_ppo.yml``), see :func:`demonstration_pairs`."""

# Keys of a config that are not PPO constructor arguments (rl-baselines3-zoo's, plus ``bc``).
_OWN_KEYS = (
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "policy_kwargs",
    "env_kwargs",
    "env_wrapper",
    "bc",
)
_PPO_KEYS = tuple(p for p in inspect.signature(PPO.__init__).parameters if p not in ("self", "env", "policy"))


# -- configuration ---------------------------------------------------------------------------------
def load_config(variant: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The hyper-parameters of ``variant`` on ``env_id``: the entry keyed by the id (else ``default``).

    Parameters
    ----------
    variant : one of :data:`VARIANTS`.
    env_id : a registered rds_gym id (:data:`rds_gym.envs.ENV_IDS`).
    path : a YAML file to read instead of ``configs/<variant>.yml``.
    """
    validation.choice("variant", variant, VARIANTS)
    validation.choice("env_id", env_id, ENV_IDS)
    file = CONFIG_DIR / CONFIG_FILES[variant] if path is None else Path(path)
    with open(file) as fh:
        table = yaml.safe_load(fh)
    if not isinstance(table, dict):
        raise ValueError(f"config file {file} must map environment ids to hyper-parameters")
    entry = table.get(env_id, table.get("default"))
    if entry is None:
        raise ValueError(f"no hyper-parameters for {env_id!r} (nor 'default') in {file}")
    return copy.deepcopy(dict(entry))


def _eval_string(name: str, value: Any) -> Any:
    """rl-baselines3-zoo writes ``policy_kwargs`` / ``normalize`` as Python expressions in strings."""
    if not isinstance(value, str):
        return value
    namespace = {"dict": dict, "list": list, "nn": torch.nn, "True": True, "False": False, "None": None}
    try:
        return eval(value, {"__builtins__": {}}, namespace)  # noqa: S307 - config files only
    except Exception as exc:
        raise ValueError(
            f"{name} must be a Python literal such as 'dict(...)', got {value!r}: {exc}"
        ) from None


def _schedule(name: str, value: Any) -> float | Callable[[float], float]:
    """A constant, or zoo's ``"lin_<v>"``: linear decay from ``v`` to 0 over training."""
    if isinstance(value, str) and value.startswith("lin_"):
        v0 = validation.positive(name, float(value[4:]))
        return _LinearSchedule(v0)
    return validation.positive(name, value)


@dataclass(frozen=True)
class _LinearSchedule:
    initial: float

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial


def _parse_wrappers(spec: Any) -> list[tuple[type[gym.Wrapper], dict[str, Any]]]:
    """zoo's ``env_wrapper``: a dotted name, or a list of names / ``{name: kwargs}`` mappings."""
    if spec is None:
        return []
    items = spec if isinstance(spec, list) else [spec]
    out: list[tuple[type[gym.Wrapper], dict[str, Any]]] = []
    for item in items:
        kwargs: dict[str, Any] = {}
        if isinstance(item, str):
            name = item
        elif isinstance(item, dict) and len(item) == 1:
            name, given = next(iter(item.items()))
            kwargs = dict(given or {})
        else:
            raise ValueError(f"env_wrapper entries must be a name or {{name: kwargs}}, got {item!r}")
        cls = WRAPPERS.get(name)
        if cls is None:
            raise ValueError(f"unknown env_wrapper {name!r}; known: {sorted(WRAPPERS)}")
        out.append((cls, kwargs))
    return out


@dataclass
class _Plan:
    """A config resolved into the objects training needs."""

    n_envs: int
    normalize: dict[str, Any] | None
    env_kwargs: dict[str, Any]
    wrappers: list[tuple[type[gym.Wrapper], dict[str, Any]]]
    ppo_kwargs: dict[str, Any]
    bc: dict[str, Any] | None
    vec_env: str = "dummy"


def _resolve(variant: str, config: dict[str, Any]) -> _Plan:
    cfg = dict(config)
    vec_env = validation.choice("vec_env", cfg.pop("vec_env", "dummy"), ("dummy", "subproc"))
    unknown = sorted(set(cfg) - set(_OWN_KEYS) - set(_PPO_KEYS))
    if unknown:
        raise ValueError(f"unknown config keys {unknown}; allowed: {sorted(_OWN_KEYS + _PPO_KEYS)}")
    for key in ("verbose", "seed", "tensorboard_log", "device"):
        if key in cfg:
            raise ValueError(f"config key {key!r} is set by train()'s arguments, not the config")
    if cfg.get("policy", "MlpPolicy") != "MlpPolicy":
        raise ValueError(f"policy must be 'MlpPolicy', got {cfg['policy']!r}")
    n_envs = validation.positive_int("n_envs", cfg.get("n_envs", 1))
    normalize = _eval_string("normalize", cfg.get("normalize", False))
    if isinstance(normalize, bool):
        normalize = {} if normalize else None
    elif not isinstance(normalize, dict):
        raise ValueError(
            f"normalize must be a bool or dict(norm_obs=..., norm_reward=...), got {normalize!r}"
        )
    policy_kwargs = _eval_string("policy_kwargs", cfg.get("policy_kwargs", {})) or {}
    if not isinstance(policy_kwargs, dict):
        raise ValueError(f"policy_kwargs must be a dict, got {policy_kwargs!r}")
    env_kwargs = dict(cfg.get("env_kwargs") or {})
    wrappers = _parse_wrappers(cfg.get("env_wrapper"))
    ppo_kwargs = {k: v for k, v in cfg.items() if k in _PPO_KEYS}
    for key in ("learning_rate", "clip_range"):
        if key in ppo_kwargs:
            ppo_kwargs[key] = _schedule(key, ppo_kwargs[key])
    for key in ("n_steps", "batch_size", "n_epochs"):
        if key in ppo_kwargs:
            ppo_kwargs[key] = validation.positive_int(key, ppo_kwargs[key])
    gamma = validation.in_range("gamma", ppo_kwargs.get("gamma", 0.99), 0.0, 1.0)
    ppo_kwargs["policy_kwargs"] = policy_kwargs
    residual = [kw for cls, kw in wrappers if cls is ResidualDSAction]
    if variant == "residual-ppo" and len(residual) != 1:
        raise ValueError(
            "residual-ppo needs exactly one rds_gym.agents.wrappers.ResidualDSAction env_wrapper"
        )
    if variant != "residual-ppo" and residual:
        raise ValueError(f"{variant} must not use ResidualDSAction (that is the residual-ppo variant)")
    for cls, kw in wrappers:
        if cls is PotentialShaping and float(kw.get("gamma", np.nan)) != gamma:
            raise ValueError(
                f"PotentialShaping gamma ({kw.get('gamma')}) must equal PPO's gamma ({gamma}): "
                "only then does the shaping leave the optimal policy unchanged"
            )
    bc = None
    if variant == "bc-ppo":
        given = dict(cfg.get("bc") or {})
        unknown_bc = sorted(set(given) - set(BC_DEFAULTS))
        if unknown_bc:
            raise ValueError(f"unknown bc keys {unknown_bc}; allowed: {sorted(BC_DEFAULTS)}")
        bc = {**BC_DEFAULTS, **given}
    elif "bc" in cfg:
        raise ValueError(f"the bc section is only for bc-ppo, not {variant}")
    if normalize is not None:
        normalize = {**normalize, "gamma": gamma}
    return _Plan(n_envs, normalize, env_kwargs, wrappers, ppo_kwargs, bc, vec_env)


# -- environments ----------------------------------------------------------------------------------
def _env_kwargs(env_id: str, shape: str | None) -> dict[str, Any]:
    if env_id == LASA_ENV_ID:
        return {} if shape is None else {"shape": shape}
    if shape is not None:
        raise ValueError(f"shape is only for {LASA_ENV_ID}; {env_id} takes shape=None, got {shape!r}")
    return {}


def _check_shape(env_id: str, shape: Any) -> str | None:
    if shape is None:
        return None
    if not isinstance(shape, str):
        raise TypeError(f"shape must be a string or None, got {shape!r}")
    if env_id == LASA_ENV_ID:
        validation.choice("shape", shape, tuple(lasa.NAMES))
    return shape


def plain_env(env_id: str, shape: str | None) -> gym.Env:
    """The environment every agent is evaluated in: registered defaults, only the shape chosen."""
    return gym.make(env_id, **_env_kwargs(env_id, shape))


def _wrap(wrappers: list[tuple[type[gym.Wrapper], dict[str, Any]]]) -> Callable[[gym.Env], gym.Env]:
    def apply(env: gym.Env) -> gym.Env:
        for cls, kwargs in wrappers:
            env = cls(env, **kwargs)
        return env

    return apply


# -- the agent -------------------------------------------------------------------------------------
class PPOAgent:
    """A trained baseline: the SB3 model, its observation normalisation and, for residual-ppo, the base DS.

    ``predict`` follows stable-baselines3 (``(actions, state)``) and returns environment actions
    (for ``residual-ppo`` the DS command plus the learned correction, clipped).
    """

    def __init__(
        self,
        model: PPO,
        obs_normalizer: VecNormalize | None,
        meta: dict[str, Any],
        residual: ResidualMap | None = None,
    ) -> None:
        self.model = model
        self.obs_normalizer = obs_normalizer
        self.meta = meta
        self.residual = residual

    @property
    def env_id(self) -> str:
        return str(self.meta["env_id"])

    @property
    def shape(self) -> str | None:
        return self.meta["shape"]

    @property
    def variant(self) -> str:
        return str(self.meta["variant"])

    @property
    def seed(self) -> int:
        return int(self.meta["seed"])

    def check_compatible(self, env_id: str, shape: str | None) -> None:
        """Raise ``ValueError`` unless this agent was trained on ``env_id`` (and ``shape``)."""
        if env_id != self.env_id or shape != self.shape:
            raise ValueError(
                f"this {self.variant} agent was trained on {self.env_id} shape={self.shape!r}; "
                f"it cannot act in {env_id} shape={shape!r}"
            )

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Environment actions for one observation ``(n_obs,)`` or a batch ``(N, n_obs)``."""
        obs = validation.finite_array("observation", observation)
        n_obs = int(np.prod(self.model.observation_space.shape or (0,)))
        if obs.shape[-1:] != (n_obs,) or obs.ndim > 2:
            raise ValueError(f"observation must have shape ({n_obs},) or (N, {n_obs}), got {obs.shape}")
        net_obs = obs if self.obs_normalizer is None else np.asarray(self.obs_normalizer.normalize_obs(obs))
        action, state = self.model.predict(
            net_obs.astype(np.float32), state=state, episode_start=episode_start, deterministic=deterministic
        )
        if self.residual is not None:
            action = self.residual(obs, action)
        return np.asarray(action, dtype=np.float32), state

    def save(self, directory: Path) -> Path:
        """Write ``model.zip``, ``vecnormalize.pkl`` (if normalised) and ``agent.json`` into ``directory``."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        self.model.save(directory / "model.zip")
        if self.obs_normalizer is not None:
            self.obs_normalizer.save(str(directory / "vecnormalize.pkl"))
        meta = {**self.meta, "format_version": FORMAT_VERSION}
        meta["residual"] = None if self.residual is None else self.residual.to_config()
        meta["normalized"] = self.obs_normalizer is not None
        (directory / "agent.json").write_text(json.dumps(meta, indent=2, default=_json_default))
        return directory


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return repr(value)


def load(path: Path) -> PPOAgent:
    """Load an agent saved by :func:`train` (its output directory, or the ``agent.json`` in it)."""
    path = Path(path)
    directory = path.parent if path.name == "agent.json" else path
    meta_file = directory / "agent.json"
    if not meta_file.is_file():
        raise FileNotFoundError(f"no saved PPO agent at {path} (missing {meta_file})")
    meta = json.loads(meta_file.read_text())
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{meta_file}: format_version {meta.get('format_version')!r}, expected {FORMAT_VERSION}"
        )
    validation.choice("variant", meta.get("variant"), VARIANTS)
    model = PPO.load(directory / "model.zip", device="cpu")
    normalizer = None
    if meta.get("normalized"):
        with open(directory / "vecnormalize.pkl", "rb") as fh:
            normalizer = pickle.load(fh)  # SB3's own format; normalize_obs needs no venv
        normalizer.training = False
    residual = None if meta.get("residual") is None else ResidualMap.from_config(meta["residual"])
    return PPOAgent(model, normalizer, meta, residual)


# -- evaluation ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class StartOutcome:
    """One deterministic episode from one start of the plain environment."""

    demo: int | None
    split: str
    success: bool
    loose_success: bool
    sea: float
    final_distance: float
    episode_return: float
    steps: int


def evaluation_starts(env_id: str) -> list[tuple[int | None, str]]:
    """``(demo, split)`` pairs: LasaDraw's 3 training and 4 held-out starts; JointReshape's one start."""
    if env_id != LASA_ENV_ID:
        return [(None, "train")]
    train: list[tuple[int | None, str]] = [(d, "train") for d in TRAIN_DEMOS]
    return train + [(d, "held-out") for d in HELD_OUT_DEMOS]


def evaluate_starts(
    agent: Any,
    env: gym.Env,
    starts: Sequence[tuple[int | None, str]],
    loose_factor: float = LOOSE_FACTOR,
) -> list[StartOutcome]:
    """Run ``agent.predict(obs, deterministic=True)`` once from each start of the plain ``env``.

    Parameters
    ----------
    agent : anything with SB3's ``predict(obs, state, episode_start, deterministic)``.
    env : the plain environment (:func:`plain_env`), never a shaping or residual wrapper.
    starts : ``(demo, split)``: ``reset(options={"demo": demo})`` (``demo=None``: the env's own start).
    loose_factor : loose success radius in units of the env's goal tolerance.
    """
    loose_factor = validation.positive("loose_factor", loose_factor)
    loose = loose_factor * task_facts(env).goal_tolerance
    outcomes = []
    for demo, split in starts:
        options = None if demo is None else {"demo": int(demo)}
        obs, info = env.reset(seed=0, options=options)
        state, start, ret, steps = None, np.ones(1, bool), 0.0, 0
        while True:
            action, state = agent.predict(obs, state=state, episode_start=start, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            start = np.zeros(1, bool)
            ret, steps = ret + float(reward), steps + 1
            if terminated or truncated:
                break
        dist = float(info["distance_to_goal"])
        success = bool(terminated and info["is_success"])
        outcomes.append(
            StartOutcome(demo, split, success, success or dist <= loose, float(info["sea"]), dist, ret, steps)
        )
    return outcomes


def summarize(outcomes: Sequence[StartOutcome]) -> dict[str, float]:
    """Per split (``train``, ``held-out``): success and loose success rates, mean SEA, distance, return."""
    row: dict[str, float] = {}
    for split in ("train", "held-out"):
        group = [o for o in outcomes if o.split == split]
        if not group:
            continue
        key = "heldout" if split == "held-out" else split
        row[f"{key}_success"] = float(np.mean([o.success for o in group]))
        row[f"{key}_loose_success"] = float(np.mean([o.loose_success for o in group]))
        row[f"{key}_sea"] = float(np.mean([o.sea for o in group]))
        row[f"{key}_final_distance"] = float(np.mean([o.final_distance for o in group]))
        row[f"{key}_return"] = float(np.mean([o.episode_return for o in group]))
    return row


class StartsEvalCallback(EvalCallback):
    """SB3's ``EvalCallback``, evaluating with :func:`evaluate_starts` on the plain environment.

    Every ``eval_freq`` calls (i.e. ``eval_freq * n_envs`` env steps) it evaluates the current policy
    from every start, appends a row to ``curve`` (and to the logger, so tensorboard shows it) and
    keeps the best model on the *training* starts (success rate, then mean SEA) in
    ``best_model_save_path``. Held-out starts are reported, never used to select.
    """

    def __init__(
        self,
        eval_env: gym.Env,
        make_agent: Callable[[], PPOAgent],
        starts: Sequence[tuple[int | None, str]],
        eval_freq: int,
        best_model_save_path: Path | None,
        steps_offset: int = 0,
        t0: float | None = None,
        curve_path: Path | None = None,
        verbose: int = 0,
    ) -> None:
        super().__init__(
            DummyVecEnv([lambda: eval_env]), eval_freq=eval_freq, verbose=verbose, warn=False,
            best_model_save_path=None if best_model_save_path is None else str(best_model_save_path),
        )  # fmt: skip
        self.plain_env = eval_env
        self.make_agent = make_agent
        self.starts = list(starts)
        self.curve: list[dict[str, float]] = []
        self.steps_offset = steps_offset
        self.t0 = time.perf_counter() if t0 is None else t0
        self.best_key: tuple[float, float] | None = None
        self.curve_path = curve_path

    def _init_callback(self) -> None:
        if self.best_model_save_path is not None:
            Path(self.best_model_save_path).mkdir(parents=True, exist_ok=True)

    def evaluate_now(self, ppo_steps: int | None = None) -> dict[str, float]:
        """Evaluate, record a curve row, save the best model; returns the row.

        ``ppo_steps`` defaults to the model's step count (pass 0 before the first ``learn``).
        """
        agent = self.make_agent()
        steps = self.num_timesteps if ppo_steps is None else ppo_steps
        row = {
            "env_steps": float(steps + self.steps_offset),
            "ppo_steps": float(steps),
            "wall_clock_s": time.perf_counter() - self.t0,
        }
        row.update(summarize(evaluate_starts(agent, self.plain_env, self.starts)))
        self.curve.append(row)
        if self.curve_path is not None:
            _write_curve(self.curve_path, self.curve)  # as it grows: a long run can be watched
        if ppo_steps is None:
            for key, value in row.items():
                self.logger.record(f"eval/{key}", value)
        self.last_mean_reward = row["train_return"]
        score = (row["train_success"], -row["train_sea"])
        if self.best_key is None or score > self.best_key:
            self.best_key = score
            if self.best_model_save_path is not None:
                agent.meta = {**agent.meta, "env_steps": int(row["env_steps"])}
                agent.save(Path(self.best_model_save_path))
        if self.verbose:
            print(
                f"[eval] steps={int(row['env_steps'])} train success={row['train_success']:.2f} "
                f"SEA={row['train_sea']:.0f} return={row['train_return']:.2f}"
            )
        return row

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.evaluate_now()
        return True


# -- behaviour cloning -----------------------------------------------------------------------------
def teacher_action(
    demo: Any, t: float, x: np.ndarray, facts: Any, tracking_gain: float, base_gain: float = 3.0
) -> np.ndarray:
    """The teacher BC imitates: track the demonstration in time, then the base DS to the goal.

    While ``t`` is inside the demonstration, ``v = xdot_d(t) + K (x_d(t + dt) - x)`` (feed-forward of
    the demonstrated velocity plus a proportional correction towards where the demonstration is one
    control step later); outside it, ``v = f(x) = -base_gain (x - goal)``, the base DS the DS agents
    also get. Returned in action units, ``clip(v / max_speed, -1, 1)``.
    """
    if demo.t[0] <= t <= demo.t[-1]:
        dims = range(demo.dim)
        xd = np.array([np.interp(t + facts.control_dt, demo.t, demo.pos[:, i]) for i in dims])
        vd = np.array([np.interp(t, demo.t, demo.vel[:, i]) for i in dims])
        v = vd + tracking_gain * (xd - x)
    else:
        v = -base_gain * (x - facts.goal)
    return np.clip(v / facts.max_speed, -1.0, 1.0)


def demonstration_pairs(
    env_id: str,
    shape: str | None,
    env_kwargs: dict[str, Any],
    rollouts_per_demo: int,
    action_noise: float,
    tracking_gain: float,
    seed: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Observation / teacher-action pairs from driving the environment along the training demonstrations.

    For each training demonstration, ``rollouts_per_demo`` episodes start from its first point (with the
    training ``start_noise``); the first is driven by :func:`teacher_action` alone, the others execute
    the teacher's action plus Gaussian noise (``action_noise``, action units) while recording the
    noise-free teacher action (DART, Laskey et al. 2017), so the data also show how to recover from
    small deviations. Returns ``(observations, actions, env_steps)``.
    """
    env = gym.make(env_id, **{**env_kwargs, **_env_kwargs(env_id, shape)})
    try:
        facts = task_facts(env)
        rng = np.random.default_rng(seed)
        demos = TRAIN_DEMOS if env_id == LASA_ENV_ID else (None,)
        observations, actions, steps = [], [], 0
        for demo_index in demos:
            demo = facts.demonstrations[0 if demo_index is None else demo_index]
            for r in range(rollouts_per_demo):
                options = None if demo_index is None else {"demo": demo_index}
                obs, _ = env.reset(seed=int(rng.integers(2**31)), options=options)
                k = 0
                while True:
                    x = np.asarray(obs, dtype=float)[facts.position_slice]
                    a = teacher_action(demo, k * facts.control_dt, x, facts, tracking_gain)
                    observations.append(np.asarray(obs, dtype=np.float32))
                    actions.append(a.astype(np.float32))
                    executed = a if r == 0 else a + action_noise * rng.standard_normal(a.shape)
                    obs, _, terminated, truncated, _ = env.step(np.clip(executed, -1.0, 1.0))
                    k, steps = k + 1, steps + 1
                    if terminated or truncated:
                        break
    finally:
        env.close()
    return np.stack(observations), np.stack(actions), steps


def behaviour_clone(
    model: PPO, observations: np.ndarray, actions: np.ndarray, epochs: int, batch_size: int,
    learning_rate: float, seed: int,
) -> float:  # fmt: skip
    """Fit the policy's Gaussian mean to ``actions`` (mean squared error); returns the final loss.

    ``observations`` must already be normalised the way the policy sees them. Only the actor (its
    MLP and action head) is trained; the log standard deviation keeps its initial value.
    """
    policy = model.policy
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    if policy.share_features_extractor:
        params += list(policy.features_extractor.parameters())
    optimizer = torch.optim.Adam(params, lr=learning_rate)
    obs_t = torch.as_tensor(observations, dtype=torch.float32)
    act_t = torch.as_tensor(actions, dtype=torch.float32)
    gen = torch.Generator().manual_seed(seed)
    n, loss_value = len(obs_t), float("nan")
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = torch.randperm(n, generator=gen)
        total = 0.0
        for i in range(0, n, batch_size):
            idx = order[i : i + batch_size]
            dist = policy.get_distribution(obs_t[idx]).distribution
            assert isinstance(dist, torch.distributions.Normal)  # MlpPolicy on a Box: diagonal Gaussian
            mean = dist.mean
            loss = torch.mean((mean - act_t[idx]) ** 2)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(idx)
        loss_value = total / n
    policy.set_training_mode(False)
    return loss_value


class FrozenRunningMeanStd(RunningMeanStd):
    """Running statistics that no longer update: bc-ppo keeps the observation scaling BC was fitted in.

    Otherwise PPO's rollouts (longer episodes, so larger phases; exploration) shift ``VecNormalize``'s
    statistics and with them what the cloned network's inputs mean.
    """

    def update(self, arr: np.ndarray) -> None:
        return None


def _actor_parameters(model: PPO) -> list[torch.nn.Parameter]:
    policy = model.policy
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    return [*params, policy.log_std]


# -- training --------------------------------------------------------------------------------------
@dataclass
class TrainResult:
    """What :func:`train` produced.

    Attributes
    ----------
    path : the output directory (the final agent; ``best/`` holds the best on the training starts).
    env_steps : every environment step learning used (PPO's, plus BC's demonstration rollouts and the
        value warm-up for bc-ppo); evaluation episodes are not counted.
    wall_clock_s : training time (s), evaluations included.
    curve : one row per evaluation (``env_steps``, ``train_success``, ``train_sea``, ``train_return``,
        the same for ``heldout``, ...), also in ``path / "curve.csv"``.
    """

    path: Path
    env_steps: int
    wall_clock_s: float
    curve: list[dict[str, float]] = field(default_factory=list)


def _write_curve(path: Path, curve: list[dict[str, float]]) -> None:
    if not curve:
        return
    keys = list(dict.fromkeys(k for row in curve for k in row))
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        writer.writerows(curve)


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
) -> TrainResult:
    """Train one baseline and save it (and its learning curve) in ``out``.

    Parameters
    ----------
    variant : ``"ppo"``, ``"bc-ppo"`` or ``"residual-ppo"``.
    env_id : ``"rds_gym/LasaDraw-v0"`` or ``"rds_gym/JointReshape-v0"``.
    shape : LASA shape for LasaDraw (``None``: the env's default, GShape); ``None`` for JointReshape.
    timesteps : total budget of environment steps (BC's rollouts and warm-up included).
    seed : seeds torch, numpy, the environments.
    out : output directory: ``agent.json``, ``model.zip``, ``vecnormalize.pkl``, ``curve.csv``,
        ``best/``, ``config.json`` (the resolved hyper-parameters) and, if asked, ``tb/``.
    config : overrides merged (top-level keys) into the variant's entry in its YAML file.
    progress_bar : show SB3's progress bar (needs ``tqdm`` and ``rich``).
    tensorboard : write tensorboard logs to ``out / "tb"`` (needs ``tensorboard``).
    eval_freq : evaluate every this many PPO env steps (default ``timesteps // 10``).
    base_config : what ``config`` overrides instead of the variant's YAML entry (the tuning log uses
        a frozen base, so that its trials stay reproducible when the recommended YAML changes).
    """
    validation.choice("variant", variant, VARIANTS)
    validation.choice("env_id", env_id, ENV_IDS)
    shape = _check_shape(env_id, shape)
    _env_kwargs(env_id, shape)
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
    if tensorboard:
        try:
            import tensorboard as _tb  # type: ignore[import-not-found]  # noqa: F401
        except ImportError:
            raise ValueError("tensorboard=True needs the tensorboard package installed") from None
    base = load_config(variant, env_id) if base_config is None else copy.deepcopy(base_config)
    merged = {**base, **(config or {})}
    plan = _resolve(variant, merged)

    torch.set_num_threads(1)  # one core per training process: the machine is shared
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(merged, indent=2, default=_json_default))
    env_kwargs = {**plan.env_kwargs, **_env_kwargs(env_id, shape)}

    warmup = (
        0
        if plan.bc is None
        else validation.non_negative_int("value_warmup_steps", plan.bc["value_warmup_steps"])
    )
    if timesteps <= warmup:
        raise ValueError(f"timesteps={timesteps} leaves no PPO steps after BC's {warmup} warm-up steps")
    bc_steps, bc_data = 0, None
    if plan.bc is not None:
        bc = plan.bc
        obs, acts, bc_steps = demonstration_pairs(
            env_id, shape, plan.env_kwargs,
            validation.positive_int("rollouts_per_demo", bc["rollouts_per_demo"]),
            validation.non_negative("action_noise", bc["action_noise"]),
            validation.positive("tracking_gain", bc["tracking_gain"]), seed,
        )  # fmt: skip
        bc_data = (obs, acts)
    ppo_steps = timesteps - bc_steps - warmup
    if ppo_steps <= 0:
        raise ValueError(
            f"timesteps={timesteps} leaves no PPO steps after BC's {bc_steps} demonstration steps "
            f"and {warmup} warm-up steps"
        )

    vec_cls = SubprocVecEnv if plan.vec_env == "subproc" else DummyVecEnv
    venv = make_vec_env(
        env_id, n_envs=plan.n_envs, seed=seed, env_kwargs=env_kwargs, wrapper_class=_wrap(plan.wrappers),
        vec_env_cls=vec_cls,
    )  # fmt: skip
    normalizer: VecNormalize | None = None
    if plan.normalize is not None:
        venv = normalizer = VecNormalize(venv, **plan.normalize)
    model = PPO(
        "MlpPolicy", venv, seed=seed, verbose=0, device="cpu",
        tensorboard_log=str(out / "tb") if tensorboard else None, **plan.ppo_kwargs,
    )  # fmt: skip
    residual = None
    if variant == "residual-ppo":
        residual = venv.get_attr("residual", [0])[0]
    if env_id == LASA_ENV_ID and shape is None:
        shape = str(venv.get_attr("shape", [0])[0])  # the registered default
    meta = {
        "env_id": env_id,
        "shape": shape,
        "variant": variant,
        "seed": seed,
        "env_kwargs": env_kwargs,
        "timesteps": timesteps,
    }

    bc_loss = None
    if bc_data is not None and plan.bc is not None:
        obs, acts = bc_data
        if normalizer is not None and normalizer.norm_obs:
            # The policy must see BC's observations as PPO will: start the running statistics from them.
            frozen = bool(plan.bc["freeze_obs_normalization"])
            rms = FrozenRunningMeanStd(shape=obs.shape[1:]) if frozen else RunningMeanStd(shape=obs.shape[1:])
            rms.mean = obs.mean(axis=0).astype(np.float64)
            rms.var = obs.var(axis=0).astype(np.float64)
            rms.count = float(len(obs))
            normalizer.obs_rms = rms  # type: ignore[assignment]
            obs = np.asarray(normalizer.normalize_obs(obs))
        bc_loss = behaviour_clone(
            model, obs, acts, validation.positive_int("epochs", plan.bc["epochs"]),
            validation.positive_int("batch_size", plan.bc["batch_size"]),
            validation.positive("learning_rate", plan.bc["learning_rate"]), seed,
        )  # fmt: skip
        meta["bc"] = {**plan.bc, "pairs": len(obs), "demo_steps": bc_steps, "final_mse": bc_loss}

    def make_agent() -> PPOAgent:
        return PPOAgent(model, normalizer, dict(meta), residual)

    eval_env = plain_env(env_id, shape)
    per_env = max(1, (eval_freq or max(1, timesteps // 10)) // plan.n_envs)
    callback = StartsEvalCallback(
        eval_env, make_agent, evaluation_starts(env_id), per_env, out / "best", steps_offset=bc_steps, t0=t0,
        curve_path=out / "curve.csv",
    )  # fmt: skip
    callbacks: list[BaseCallback] = [callback]
    try:
        # The curve starts at the policy PPO starts from (random, behaviour-cloned, or the bare DS).
        callback.evaluate_now(ppo_steps=0)
        if warmup > 0:
            actor = _actor_parameters(model)
            for p in actor:
                p.requires_grad_(False)
            model.learn(warmup, callback=callbacks, progress_bar=progress_bar, tb_log_name="warmup")
            for p in actor:
                p.requires_grad_(True)
        model.learn(
            ppo_steps, callback=callbacks, progress_bar=progress_bar, reset_num_timesteps=warmup == 0,
            tb_log_name=variant,
        )  # fmt: skip
        env_steps = int(model.num_timesteps) + bc_steps
        if not callback.curve or callback.curve[-1]["env_steps"] != env_steps:
            callback.evaluate_now()
        meta["env_steps"] = env_steps
        meta["ppo_steps"] = int(model.num_timesteps)
        make_agent().save(out)
    finally:
        venv.close()
        eval_env.close()
    wall = time.perf_counter() - t0
    _write_curve(out / "curve.csv", callback.curve)
    summary = {"env_steps": env_steps, "wall_clock_s": wall, "bc_final_mse": bc_loss}
    (out / "train_summary.json").write_text(json.dumps(summary, indent=2))
    return TrainResult(out, env_steps, wall, callback.curve)


__all__ = [
    "CONFIG_DIR",
    "HELD_OUT_DEMOS",
    "LOOSE_FACTOR",
    "TRAIN_DEMOS",
    "VARIANTS",
    "PPOAgent",
    "StartOutcome",
    "StartsEvalCallback",
    "TrainResult",
    "behaviour_clone",
    "demonstration_pairs",
    "evaluate_starts",
    "evaluation_starts",
    "load",
    "load_config",
    "plain_env",
    "summarize",
    "teacher_action",
    "train",
]
