"""Off-policy learned baselines: SAC and TQC from scratch, SAC with demonstrations, residual SAC.

The variants (:data:`VARIANTS`), all on one environment step per gradient-update schedule set in
their YAML config (rl-baselines3-zoo format, keyed by environment id, else ``default``):

- ``"sac"``: stable-baselines3's SAC (Haarnoja et al. 2018) from a random policy.
- ``"tqc"``: sb3-contrib's TQC (Kuznetsov et al. 2020; needs ``pip install rds-gym[baselines]``).
- ``"sac-demo"``: SAC whose every minibatch is half demonstration transitions, half online ones
  (the symmetric sampling of RLPD, Ball et al. 2023). The demonstration transitions are collected by
  driving the training environment with the behaviour-cloning teacher
  (:func:`rds_gym.agents.ppo.teacher_action`) along the training demonstrations, with DART action
  noise; those environment steps are counted in the agent's budget.
- ``"residual-sac"``: SAC on :class:`~rds_gym.agents.wrappers.ResidualDSAction` (the base DS
  ``-3 (x - goal)`` clipped first, a correction of scale >= 1 that can turn any command round).

Observations are scaled from their ``Box`` bounds to ``[-1, 1]``
(:class:`~rds_gym.agents.offpolicy_io.ScaleObservation`) instead of running statistics. Evaluation
is :func:`rds_gym.agents.ppo.evaluate_starts` on the plain environment, like every agent's; the final
agent is what :func:`train` saves (no checkpoint is selected). Saved agents hold JSON and a
weights-only ``state_dict`` (:func:`load` executes nothing it reads).
"""

from __future__ import annotations

import copy
import inspect
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
import torch
import yaml  # type: ignore[import-untyped]
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import rds_gym  # noqa: F401  (registers the environments)
from rds_gym import validation
from rds_gym.agents import ppo
from rds_gym.agents.offpolicy_io import (
    ObsScaler,
    ScaleObservation,
    SpacesEnv,
    box_from_config,
    box_to_config,
    json_policy_kwargs,
    load_torch_state,
    policy_kwargs_from_json,
    read_json,
    save_torch_state,
    write_json,
)
from rds_gym.agents.wrappers import PotentialShaping, ResidualDSAction, ResidualMap, task_facts
from rds_gym.envs import ENV_IDS

VARIANTS: tuple[str, ...] = ("sac", "tqc", "sac-demo", "residual-sac")
"""The off-policy baselines."""

CONFIG_DIR = ppo.CONFIG_DIR
CONFIG_FILES: dict[str, str] = {
    "sac": "sac.yml",
    "tqc": "tqc.yml",
    "sac-demo": "sac_demo.yml",
    "residual-sac": "residual_sac.yml",
}
FORMAT_VERSION = 1
"""Version of the saved agent directory (``agent.json`` + ``policy.pt``)."""

DEMO_DEFAULTS: dict[str, Any] = {
    "rollouts_per_demo": 8,
    "action_noise": 0.2,
    "tracking_gain": 5.0,
    "demo_fraction": 0.5,
}
"""The ``demo`` section of ``sac_demo.yml``: teacher rollouts and the share of each batch they fill."""

_OWN_KEYS = (
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "policy_kwargs",
    "env_kwargs",
    "env_wrapper",
    "demo",
)


def _algorithm(variant: str) -> type[OffPolicyAlgorithm]:
    if variant != "tqc":
        return SAC
    try:
        from sb3_contrib import TQC
    except ImportError:
        raise ValueError("the tqc variant needs sb3-contrib: pip install 'rds-gym[baselines]'") from None
    return cast(type[OffPolicyAlgorithm], TQC)


def _algo_keys(variant: str) -> tuple[str, ...]:
    params = inspect.signature(_algorithm(variant).__init__).parameters
    return tuple(p for p in params if p not in ("self", "env", "policy", "_init_setup_model"))


# -- configuration ---------------------------------------------------------------------------------
def load_config(variant: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The hyper-parameters of ``variant`` on ``env_id``: the entry keyed by the id, else ``default``."""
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


@dataclass
class Plan:
    """A config resolved into what training needs."""

    n_envs: int
    env_kwargs: dict[str, Any]
    wrappers: list[tuple[type[gym.Wrapper], dict[str, Any]]]
    algo_kwargs: dict[str, Any]
    demo: dict[str, Any] | None


def resolve(variant: str, config: dict[str, Any]) -> Plan:
    """Check a merged config of ``variant`` and split it (``ValueError`` naming what is wrong)."""
    validation.choice("variant", variant, VARIANTS)
    cfg = dict(config)
    keys = _algo_keys(variant)
    unknown = sorted(set(cfg) - set(_OWN_KEYS) - set(keys))
    if unknown:
        raise ValueError(f"unknown config keys {unknown}; allowed: {sorted(_OWN_KEYS + keys)}")
    for key in ("verbose", "seed", "tensorboard_log", "device", "replay_buffer_class"):
        if key in cfg:
            raise ValueError(f"config key {key!r} is set by train(), not the config")
    if cfg.get("policy", "MlpPolicy") != "MlpPolicy":
        raise ValueError(f"policy must be 'MlpPolicy', got {cfg['policy']!r}")
    if cfg.get("normalize", False) not in (False, None):
        raise ValueError("normalize must be false: off-policy agents scale observations by their bounds")
    n_envs = validation.positive_int("n_envs", cfg.get("n_envs", 1))
    policy_kwargs = ppo._eval_string("policy_kwargs", cfg.get("policy_kwargs", {})) or {}
    if not isinstance(policy_kwargs, dict):
        raise ValueError(f"policy_kwargs must be a dict, got {policy_kwargs!r}")
    json_policy_kwargs(policy_kwargs)  # must be storable
    wrappers = ppo._parse_wrappers(cfg.get("env_wrapper"))
    algo_kwargs = {k: v for k, v in cfg.items() if k in keys}
    if "learning_rate" in algo_kwargs:
        algo_kwargs["learning_rate"] = ppo._schedule("learning_rate", algo_kwargs["learning_rate"])
    for key in ("buffer_size", "batch_size", "gradient_steps"):
        if key in algo_kwargs:
            algo_kwargs[key] = validation.positive_int(key, algo_kwargs[key])
    if "learning_starts" in algo_kwargs:
        algo_kwargs["learning_starts"] = validation.non_negative_int(
            "learning_starts", cfg["learning_starts"]
        )
    if "train_freq" in algo_kwargs:
        tf = algo_kwargs["train_freq"]
        algo_kwargs["train_freq"] = (
            validation.positive_int("train_freq", tf)
            if not isinstance(tf, list)
            else (int(tf[0]), str(tf[1]))
        )
    gamma = validation.in_range("gamma", algo_kwargs.get("gamma", 0.99), 0.0, 1.0)
    algo_kwargs["policy_kwargs"] = policy_kwargs
    residual = [kw for cls, kw in wrappers if cls is ResidualDSAction]
    if variant == "residual-sac" and len(residual) != 1:
        raise ValueError(
            "residual-sac needs exactly one rds_gym.agents.wrappers.ResidualDSAction env_wrapper"
        )
    if variant != "residual-sac" and residual:
        raise ValueError(f"{variant} must not use ResidualDSAction (that is the residual-sac variant)")
    for cls, kw in wrappers:
        if cls is PotentialShaping and float(kw.get("gamma", np.nan)) != gamma:
            raise ValueError(
                f"PotentialShaping gamma ({kw.get('gamma')}) must equal the agent's gamma ({gamma}): "
                "only then does the shaping leave the optimal policy unchanged"
            )
    demo = None
    if variant == "sac-demo":
        given = dict(cfg.get("demo") or {})
        bad = sorted(set(given) - set(DEMO_DEFAULTS))
        if bad:
            raise ValueError(f"unknown demo keys {bad}; allowed: {sorted(DEMO_DEFAULTS)}")
        demo = {**DEMO_DEFAULTS, **given}
        validation.positive_int("rollouts_per_demo", demo["rollouts_per_demo"])
        validation.non_negative("action_noise", demo["action_noise"])
        validation.positive("tracking_gain", demo["tracking_gain"])
        validation.in_range("demo_fraction", demo["demo_fraction"], 0.0, 1.0)
        if int(algo_kwargs.get("n_steps", 1)) != 1:
            raise ValueError("sac-demo samples its own batches: n_steps (n-step returns) must be 1")
    elif "demo" in cfg:
        raise ValueError(f"the demo section is only for sac-demo, not {variant}")
    return Plan(n_envs, dict(cfg.get("env_kwargs") or {}), wrappers, algo_kwargs, demo)


# -- demonstrations in the replay buffer -----------------------------------------------------------
class DemoReplayBuffer(ReplayBuffer):
    """A replay buffer whose samples mix online transitions with a fixed set of demonstration ones.

    Each ``sample(n)`` takes ``round(demo_fraction * n)`` transitions uniformly from the demonstration
    buffer (filled once by :meth:`add_demo`) and the rest from the online data, as RLPD does with 0.5.
    Before any demonstration is added it is SB3's ``ReplayBuffer``.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: gym.Space,
        action_space: gym.Space,
        device: torch.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        demo_fraction: float = 0.5,
        demo_capacity: int = 100_000,
    ) -> None:
        super().__init__(
            buffer_size, observation_space, action_space, device, n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
        )  # fmt: skip
        self.demo_fraction = validation.in_range("demo_fraction", demo_fraction, 0.0, 1.0)
        self.demo = ReplayBuffer(
            validation.positive_int("demo_capacity", demo_capacity), observation_space, action_space,
            device, n_envs=1, handle_timeout_termination=False,
        )  # fmt: skip

    def add_demo(
        self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray, reward: float, terminated: bool
    ) -> None:
        """Store one demonstration transition (``terminated``: a true terminal state, no bootstrap)."""
        self.demo.add(
            np.asarray(obs)[None], np.asarray(next_obs)[None], np.asarray(action)[None],
            np.array([reward], dtype=np.float32), np.array([terminated]), [{}],
        )  # fmt: skip

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        n_demo = int(round(self.demo_fraction * batch_size)) if self.demo.size() > 0 else 0
        if n_demo == 0:
            return super().sample(batch_size, env)
        demo = self.demo.sample(n_demo, env)
        if n_demo == batch_size:
            return demo
        online = super().sample(batch_size - n_demo, env)
        fields = [
            None if a is None or b is None else torch.cat([a, b]) for a, b in zip(online, demo, strict=True)
        ]
        return ReplayBufferSamples(*cast(Any, fields))


def demonstration_transitions(
    env: gym.Env,
    scaler: ObsScaler,
    demos: tuple[int | None, ...],
    rollouts_per_demo: int,
    action_noise: float,
    tracking_gain: float,
    seed: int,
) -> tuple[list[tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]], int]:
    """``(obs, action, next_obs, reward, terminated)`` of the teacher driving the training ``env``.

    ``env`` is the training environment (its shaping wrappers included, not the observation scaler);
    the observations returned are scaled by ``scaler``. The first rollout per demonstration executes
    the teacher's action, the others add Gaussian noise (DART) and record the *executed* action, since
    a replay buffer must hold what happened. Returns the transitions and the env steps they cost.
    """
    facts = task_facts(env)
    rng = np.random.default_rng(seed)
    out: list[tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]] = []
    steps = 0
    for demo_index in demos:
        demo = facts.demonstrations[0 if demo_index is None else demo_index]
        for r in range(rollouts_per_demo):
            options = None if demo_index is None else {"demo": demo_index}
            obs, _ = env.reset(seed=int(rng.integers(2**31)), options=options)
            k = 0
            while True:
                x = np.asarray(obs, dtype=float)[facts.position_slice]
                a = ppo.teacher_action(demo, k * facts.control_dt, x, facts, tracking_gain)
                if r > 0:
                    a = a + action_noise * rng.standard_normal(a.shape)
                a = np.clip(a, -1.0, 1.0).astype(np.float32)
                nxt, reward, terminated, truncated, _ = env.step(a)
                out.append((scaler(obs), a, scaler(nxt), float(reward), bool(terminated)))
                obs, k, steps = nxt, k + 1, steps + 1
                if terminated or truncated:
                    break
    return out, steps


# -- the agent -------------------------------------------------------------------------------------
class OffPolicyAgent:
    """A trained off-policy baseline: the SB3 model, its observation scaler and (residual) base DS.

    ``predict`` follows stable-baselines3 and takes raw environment observations; it returns
    environment actions (for ``residual-sac`` the clipped base command plus the correction).
    """

    def __init__(
        self, model: OffPolicyAlgorithm, scaler: ObsScaler, meta: dict[str, Any], residual: ResidualMap | None
    ) -> None:
        self.model = model
        self.scaler = scaler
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
        """Environment actions for one raw observation ``(n_obs,)`` or a batch ``(N, n_obs)``."""
        obs = validation.finite_array("observation", observation)
        n_obs = self.scaler.low.size
        if obs.shape[-1:] != (n_obs,) or obs.ndim > 2:
            raise ValueError(f"observation must have shape ({n_obs},) or (N, {n_obs}), got {obs.shape}")
        net_obs = np.clip(self.scaler(obs), -1.0, 1.0)
        action, state = self.model.predict(
            net_obs, state=state, episode_start=episode_start, deterministic=deterministic
        )
        if self.residual is not None:
            action = self.residual(obs, action)
        return np.asarray(action, dtype=np.float32), state

    def save(self, directory: Path) -> Path:
        """Write ``policy.pt`` (weights only) and ``agent.json`` into ``directory`` (atomically each)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        save_torch_state(directory / "policy.pt", self.model.policy.state_dict())
        meta = {
            **self.meta,
            "format_version": FORMAT_VERSION,
            "scaler": self.scaler.to_config(),
            "residual": None if self.residual is None else self.residual.to_config(),
            "observation_space": box_to_config(self.model.observation_space),
            "action_space": box_to_config(self.model.action_space),
        }
        write_json(directory / "agent.json", meta)
        return directory


def load(path: Path) -> OffPolicyAgent:
    """Load an agent saved by :func:`train` (its directory or its ``agent.json``); runs no stored code."""
    path = Path(path)
    directory = path.parent if path.name == "agent.json" else path
    if not (directory / "agent.json").is_file():
        raise FileNotFoundError(f"no saved off-policy agent at {path} (missing agent.json)")
    meta = read_json(directory / "agent.json")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{directory}: format_version {meta.get('format_version')!r}, expected {FORMAT_VERSION}"
        )
    variant = validation.choice("variant", meta.get("variant"), VARIANTS)
    obs_space = box_from_config("observation_space", meta.get("observation_space"))
    act_space = box_from_config("action_space", meta.get("action_space"))
    algo: Any = _algorithm(variant)  # SAC or TQC (their constructors, not the base class)
    model = algo(
        "MlpPolicy", SpacesEnv(obs_space, act_space), buffer_size=1, learning_starts=0, device="cpu",
        use_sde=bool(meta.get("use_sde", False)),
        policy_kwargs=policy_kwargs_from_json(meta.get("policy_kwargs", {})),
    )  # fmt: skip
    try:
        model.policy.load_state_dict(load_torch_state(directory / "policy.pt"))
    except RuntimeError as exc:
        raise ValueError(f"{directory / 'policy.pt'} does not fit the policy in agent.json: {exc}") from None
    model.policy.set_training_mode(False)
    scaler = ObsScaler.from_config(meta.get("scaler"))
    residual = None if meta.get("residual") is None else ResidualMap.from_config(meta["residual"])
    return OffPolicyAgent(model, scaler, meta, residual)


# -- training --------------------------------------------------------------------------------------
def _wrap(
    wrappers: list[tuple[type[gym.Wrapper], dict[str, Any]]], scale: bool
) -> Callable[[gym.Env], gym.Env]:
    inner = ppo._wrap(wrappers)

    def apply(env: gym.Env) -> gym.Env:
        env = inner(env)
        return ScaleObservation(env) if scale else env

    return apply


def train(
    variant: str,
    env_id: str,
    shape: str | None,
    timesteps: int,
    seed: int,
    out: Path,
    config: dict | None = None,
    eval_freq: int | None = None,
    *,
    base_config: dict | None = None,
    progress_bar: bool = False,
) -> ppo.TrainResult:
    """Train one off-policy baseline and save the final agent (and its learning curve) in ``out``.

    Parameters
    ----------
    variant : one of :data:`VARIANTS`.
    env_id, shape : as :func:`rds_gym.agents.ppo.train`.
    timesteps : total environment steps (sac-demo's teacher rollouts included).
    seed : seeds torch, numpy, the environments.
    out : output directory: ``agent.json``, ``policy.pt``, ``curve.csv``, ``config.json``,
        ``train_summary.json``.
    config : overrides merged (top-level keys) into the variant's YAML entry (or ``base_config``).
    eval_freq : evaluate on the plain env every this many env steps (default ``timesteps // 10``).
    progress_bar : SB3's progress bar.
    """
    validation.choice("variant", variant, VARIANTS)
    validation.choice("env_id", env_id, ENV_IDS)
    shape = ppo._check_shape(env_id, shape)
    ppo._env_kwargs(env_id, shape)
    timesteps = validation.positive_int("timesteps", timesteps)
    seed = validation.non_negative_int("seed", seed)
    if not isinstance(out, (str, Path)):
        raise TypeError(f"out must be a path, got {out!r}")
    out = Path(out)
    for name, value in (("config", config), ("base_config", base_config)):
        if value is not None and not isinstance(value, dict):
            raise TypeError(f"{name} must be a dict or None, got {type(value).__name__}")
    if eval_freq is not None:
        eval_freq = validation.positive_int("eval_freq", eval_freq)
    base = load_config(variant, env_id) if base_config is None else copy.deepcopy(base_config)
    merged = {**base, **(config or {})}
    plan = resolve(variant, merged)

    torch.set_num_threads(1)  # one core per training process: the machine is shared
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "config.json", merged)
    env_kwargs = {**plan.env_kwargs, **ppo._env_kwargs(env_id, shape)}

    algo_kwargs = dict(plan.algo_kwargs)
    if plan.demo is not None:
        algo_kwargs["replay_buffer_class"] = DemoReplayBuffer
        algo_kwargs["replay_buffer_kwargs"] = {"demo_fraction": float(plan.demo["demo_fraction"])}
    venv = make_vec_env(
        env_id, n_envs=plan.n_envs, seed=seed, env_kwargs=env_kwargs,
        wrapper_class=_wrap(plan.wrappers, True), vec_env_cls=DummyVecEnv,
    )  # fmt: skip
    algo = _algorithm(variant)
    model = algo("MlpPolicy", venv, seed=seed, verbose=0, device="cpu", **algo_kwargs)
    scaler = cast(ObsScaler, venv.get_attr("scaler", [0])[0])
    residual = venv.get_attr("residual", [0])[0] if variant == "residual-sac" else None
    if env_id == ppo.LASA_ENV_ID and shape is None:
        shape = str(venv.get_attr("shape", [0])[0])
    meta: dict[str, Any] = {
        "env_id": env_id,
        "shape": shape,
        "variant": variant,
        "seed": seed,
        "env_kwargs": env_kwargs,
        "timesteps": timesteps,
        "algorithm": algo.__name__,
        "use_sde": bool(algo_kwargs.get("use_sde", False)),
        "policy_kwargs": json_policy_kwargs(algo_kwargs["policy_kwargs"]),
    }
    demo_steps = 0
    if plan.demo is not None:
        denv = _wrap(plan.wrappers, False)(gym.make(env_id, **env_kwargs))
        try:
            demos = ppo.TRAIN_DEMOS if env_id == ppo.LASA_ENV_ID else (None,)
            transitions, demo_steps = demonstration_transitions(
                denv, scaler, demos, int(plan.demo["rollouts_per_demo"]), float(plan.demo["action_noise"]),
                float(plan.demo["tracking_gain"]), seed,
            )  # fmt: skip
        finally:
            denv.close()
        buffer = cast(DemoReplayBuffer, model.replay_buffer)
        for o, a, o2, r, term in transitions:
            buffer.add_demo(o, o2, a, r, term)
        meta["demo"] = {**plan.demo, "transitions": len(transitions), "demo_steps": demo_steps}
    online = timesteps - demo_steps
    if online <= 0:
        venv.close()
        raise ValueError(
            f"timesteps={timesteps} leaves no online steps after {demo_steps} demonstration steps"
        )

    def make_agent() -> OffPolicyAgent:
        return OffPolicyAgent(model, scaler, dict(meta), residual)

    eval_env = ppo.plain_env(env_id, shape)
    per_env = max(1, (eval_freq or max(1, timesteps // 10)) // plan.n_envs)
    callback = ppo.StartsEvalCallback(
        eval_env, cast(Any, make_agent), ppo.evaluation_starts(env_id), per_env, None,
        steps_offset=demo_steps, t0=t0, curve_path=out / "curve.csv",
    )  # fmt: skip
    try:
        callback.evaluate_now(ppo_steps=0)
        model.learn(online, callback=[callback], progress_bar=progress_bar)
        env_steps = int(model.num_timesteps) + demo_steps
        if callback.curve[-1]["env_steps"] != env_steps:
            callback.evaluate_now()
        meta["env_steps"] = env_steps
        meta["online_steps"] = int(model.num_timesteps)
        make_agent().save(out)
    finally:
        venv.close()
        eval_env.close()
    wall = time.perf_counter() - t0
    ppo._write_curve(out / "curve.csv", callback.curve)
    write_json(
        out / "train_summary.json", {"env_steps": env_steps, "wall_clock_s": wall, "demo_steps": demo_steps}
    )
    return ppo.TrainResult(out, env_steps, wall, callback.curve)


__all__ = [
    "CONFIG_FILES",
    "DEMO_DEFAULTS",
    "VARIANTS",
    "DemoReplayBuffer",
    "OffPolicyAgent",
    "Plan",
    "demonstration_transitions",
    "load",
    "load_config",
    "resolve",
    "train",
]
