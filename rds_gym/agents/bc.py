"""Behaviour cloning as a baseline of its own: a policy fitted to the demonstrations, 0 environment steps.

The training pairs are built from the training demonstrations alone (:func:`demonstration_pairs`);
the environment is only constructed to read its task spec and observation bounds, never stepped.
For each training demonstration ``d`` and each control time ``t_k = k * control_dt`` up to the
demonstration's end plus ``tail_s``, the observation is the one the environment would show an arm
on the demonstration, ``[x_d(t), xdot_d(t), t / duration_d]`` (:func:`demo_observation`), and the
label is the teacher's action there (:func:`rds_gym.agents.ppo.teacher_action`: the demonstrated
velocity plus ``tracking_gain`` times the distance to where the demonstration is one step later; past
the end the base DS to the goal). ``noisy_copies`` further copies perturb position and velocity with
Gaussian noise, labelled by the teacher at the perturbed position (DART's idea without the rollouts):
``position_noise`` = 1 mm is the deviation DART's action noise of 0.2 (20 mm/s) produces under the
teacher's tracking gain 5 /s (``sigma_v * sqrt(dt / 2K)`` = 20 * sqrt(0.025 / 10) = 1 mm), and
``velocity_noise`` is that 20 mm/s.

The policy is an MLP on the bounds-scaled observation (:class:`~rds_gym.agents.offpolicy_io.ObsScaler`)
fitted by mean squared error; its output is clipped to the action box. Saved as JSON and a
weights-only ``state_dict``. Only ``rds_gym/LasaDraw-v0`` (its demonstrations *are* the references).
"""

from __future__ import annotations

import copy
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml  # type: ignore[import-untyped]

from rds_gym import validation
from rds_gym.agents import ppo
from rds_gym.agents.offpolicy_io import (
    ACTIVATIONS,
    ObsScaler,
    load_torch_state,
    read_json,
    save_torch_state,
    write_json,
)
from rds_gym.envs import task_spec

VARIANT = "bc"
CONFIG_FILE = ppo.CONFIG_DIR / "bc.yml"
FORMAT_VERSION = 1
DEFAULTS: dict[str, Any] = {
    "noisy_copies": 8,
    "position_noise": 1.0,
    "velocity_noise": 20.0,
    "tracking_gain": 5.0,
    "tail_s": 1.0,
    "net_arch": [256, 256],
    "activation": "ReLU",
    "epochs": 200,
    "batch_size": 256,
    "learning_rate": 1e-3,
}
"""The keys of ``configs/bc.yml`` and their defaults."""


def load_config(env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """BC's settings for ``env_id``: the entry keyed by the id, else ``default``, over :data:`DEFAULTS`."""
    validation.choice("env_id", env_id, (ppo.LASA_ENV_ID,))
    file = CONFIG_FILE if path is None else Path(path)
    with open(file) as fh:
        table = yaml.safe_load(fh)
    if not isinstance(table, dict):
        raise ValueError(f"config file {file} must map environment ids to settings")
    entry = table.get(env_id, table.get("default")) or {}
    return copy.deepcopy({**DEFAULTS, **dict(entry)})


def _check(cfg: dict[str, Any]) -> dict[str, Any]:
    unknown = sorted(set(cfg) - set(DEFAULTS))
    if unknown:
        raise ValueError(f"unknown bc keys {unknown}; allowed: {sorted(DEFAULTS)}")
    out = dict(cfg)
    out["noisy_copies"] = validation.non_negative_int("noisy_copies", cfg["noisy_copies"])
    for key in ("position_noise", "velocity_noise", "tail_s"):
        out[key] = validation.non_negative(key, cfg[key])
    for key in ("tracking_gain", "learning_rate"):
        out[key] = validation.positive(key, cfg[key])
    for key in ("epochs", "batch_size"):
        out[key] = validation.positive_int(key, cfg[key])
    arch = cfg["net_arch"]
    if not isinstance(arch, list) or not arch or not all(isinstance(h, int) and h > 0 for h in arch):
        raise ValueError(f"net_arch must be a non-empty list of positive ints, got {arch!r}")
    validation.choice("activation", cfg["activation"], list(ACTIVATIONS))
    return out


def demo_observation(spec: Any, index: int, t: float, x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The observation at episode time ``t`` at position ``x`` with velocity ``v``, reference ``index``.

    As the environment builds it (``[x, v, t / duration]``), without the clip to the bounds.
    """
    ref = spec.references[index]
    return np.concatenate([x, v, [t / ref.duration]])


def demonstration_pairs(
    env_id: str, shape: str, cfg: dict[str, Any], seed: int
) -> tuple[np.ndarray, np.ndarray, ObsScaler]:
    """Observation / teacher-action pairs from the training demonstrations, and the observation scaler.

    No environment step is taken (the environment is built to read its spec and bounds, then closed).
    """
    cfg = _check(cfg)
    env = ppo.plain_env(env_id, shape)
    try:
        spec = task_spec(env)
        scaler = ObsScaler.of_space(env.observation_space)
        n_obs = int(np.prod(env.observation_space.shape or (0,)))
    finally:
        env.close()
    if n_obs != 2 * spec.dim + 1:
        raise ValueError(
            f"BC from demonstrations knows the observation [x, xdot, phase] ({2 * spec.dim + 1} values); "
            f"this environment's has {n_obs}"
        )
    rng = np.random.default_rng(seed)
    obs_list, act_list = [], []
    for index in ppo.TRAIN_DEMOS:
        demo = spec.demonstrations[index]
        t_end = float(demo.t[-1] - demo.t[0]) + float(cfg["tail_s"])
        times = np.arange(0.0, t_end + 1e-12, spec.control_dt)
        for copy_index in range(1 + int(cfg["noisy_copies"])):
            for t in times:
                td = float(demo.t[0]) + t
                x = np.array([np.interp(td, demo.t, demo.pos[:, i]) for i in range(spec.dim)])
                v = np.array([np.interp(td, demo.t, demo.vel[:, i]) for i in range(spec.dim)])
                if td > demo.t[-1]:
                    v = np.zeros(spec.dim)  # at rest at the demonstration's end
                if copy_index > 0:
                    x = x + float(cfg["position_noise"]) * rng.standard_normal(spec.dim)
                    v = v + float(cfg["velocity_noise"]) * rng.standard_normal(spec.dim)
                obs_list.append(demo_observation(spec, index, t, x, v))
                act_list.append(ppo.teacher_action(demo, td, x, spec, float(cfg["tracking_gain"])))
    return np.stack(obs_list), np.stack(act_list), scaler


def _network(n_in: int, n_out: int, arch: list[int], activation: str) -> torch.nn.Sequential:
    layers: list[torch.nn.Module] = []
    for width in arch:
        layers += [torch.nn.Linear(n_in, width), ACTIVATIONS[activation]()]
        n_in = width
    layers.append(torch.nn.Linear(n_in, n_out))
    return torch.nn.Sequential(*layers)


class BCAgent:
    """A behaviour-cloned policy; ``predict`` follows stable-baselines3 and takes raw observations."""

    def __init__(self, net: torch.nn.Sequential, scaler: ObsScaler, meta: dict[str, Any]) -> None:
        self.net = net
        self.scaler = scaler
        self.meta = meta

    @property
    def env_id(self) -> str:
        return str(self.meta["env_id"])

    @property
    def shape(self) -> str | None:
        return self.meta["shape"]

    @property
    def variant(self) -> str:
        return VARIANT

    @property
    def seed(self) -> int:
        return int(self.meta["seed"])

    def check_compatible(self, env_id: str, shape: str | None) -> None:
        """Raise ``ValueError`` unless this agent was trained on ``env_id`` and ``shape``."""
        if env_id != self.env_id or shape != self.shape:
            raise ValueError(
                f"this bc agent was trained on {self.env_id} shape={self.shape!r}; "
                f"it cannot act in {env_id} shape={shape!r}"
            )

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Actions in ``[-1, 1]`` for one observation ``(n_obs,)`` or a batch ``(N, n_obs)``."""
        obs = validation.finite_array("observation", observation)
        n_obs = self.scaler.low.size
        if obs.shape[-1:] != (n_obs,) or obs.ndim > 2:
            raise ValueError(f"observation must have shape ({n_obs},) or (N, {n_obs}), got {obs.shape}")
        with torch.no_grad():
            out = self.net(torch.as_tensor(np.clip(self.scaler(obs), -1.0, 1.0))).numpy()
        return np.clip(out, -1.0, 1.0).astype(np.float32), state

    def save(self, directory: Path) -> Path:
        """Write ``policy.pt`` (weights only) and ``agent.json`` into ``directory``."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        save_torch_state(directory / "policy.pt", self.net.state_dict())
        meta = {**self.meta, "format_version": FORMAT_VERSION, "scaler": self.scaler.to_config()}
        write_json(directory / "agent.json", meta)
        return directory


def load(path: Path) -> BCAgent:
    """Load an agent saved by :func:`train` (its directory or ``agent.json``); runs no stored code."""
    path = Path(path)
    directory = path.parent if path.name == "agent.json" else path
    if not (directory / "agent.json").is_file():
        raise FileNotFoundError(f"no saved bc agent at {path} (missing agent.json)")
    meta = read_json(directory / "agent.json")
    if meta.get("format_version") != FORMAT_VERSION or meta.get("variant") != VARIANT:
        raise ValueError(f"{directory}: not a bc agent of format {FORMAT_VERSION}")
    cfg = _check({**DEFAULTS, **dict(meta.get("config") or {})})
    scaler = ObsScaler.from_config(meta.get("scaler"))
    n_act = validation.positive_int("n_actions", meta.get("n_actions"))
    net = _network(scaler.low.size, n_act, list(cfg["net_arch"]), str(cfg["activation"]))
    try:
        net.load_state_dict(load_torch_state(directory / "policy.pt"))
    except RuntimeError as exc:
        raise ValueError(f"{directory / 'policy.pt'} does not fit the network in agent.json: {exc}") from None
    net.eval()
    return BCAgent(net, scaler, meta)


def train(env_id: str, shape: str, seed: int, out: Path, config: dict | None = None) -> ppo.TrainResult:
    """Clone the teacher on the training demonstrations of ``shape`` and save the agent in ``out``.

    The result's ``env_steps`` is 0; its curve has one row, the plain-env evaluation
    (:func:`rds_gym.agents.ppo.evaluate_starts` from every start) of the cloned policy.
    """
    validation.choice("env_id", env_id, (ppo.LASA_ENV_ID,))
    shape = str(ppo._check_shape(env_id, shape))
    seed = validation.non_negative_int("seed", seed)
    if config is not None and not isinstance(config, dict):
        raise TypeError(f"config must be a dict or None, got {type(config).__name__}")
    cfg = _check({**load_config(env_id), **(config or {})})
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    obs, acts, scaler = demonstration_pairs(env_id, shape, cfg, seed)
    x = torch.as_tensor(scaler(obs), dtype=torch.float32)
    y = torch.as_tensor(acts, dtype=torch.float32)
    net = _network(x.shape[1], y.shape[1], list(cfg["net_arch"]), str(cfg["activation"]))
    optimizer = torch.optim.Adam(net.parameters(), lr=float(cfg["learning_rate"]))
    gen = torch.Generator().manual_seed(seed)
    loss_value = float("nan")
    for _ in range(int(cfg["epochs"])):
        order = torch.randperm(len(x), generator=gen)
        total = 0.0
        for i in range(0, len(x), int(cfg["batch_size"])):
            idx = order[i : i + int(cfg["batch_size"])]
            loss = torch.mean((net(x[idx]) - y[idx]) ** 2)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(idx)
        loss_value = total / len(x)
    net.eval()
    meta = {
        "env_id": env_id,
        "shape": shape,
        "variant": VARIANT,
        "seed": seed,
        "config": cfg,
        "n_actions": int(y.shape[1]),
        "pairs": len(x),
        "final_mse": loss_value,
        "env_steps": 0,
    }
    agent = BCAgent(net, scaler, meta)
    agent.save(out)
    env = ppo.plain_env(env_id, shape)
    try:
        row: dict[str, float] = {"env_steps": 0.0, "wall_clock_s": time.perf_counter() - t0}
        row.update(ppo.summarize(ppo.evaluate_starts(agent, env, ppo.evaluation_starts(env_id))))
    finally:
        env.close()
    ppo._write_curve(out / "curve.csv", [row])
    wall = time.perf_counter() - t0
    write_json(out / "train_summary.json", {"env_steps": 0, "wall_clock_s": wall, "final_mse": loss_value})
    return ppo.TrainResult(out, 0, wall, [row])


__all__ = ["DEFAULTS", "BCAgent", "demo_observation", "demonstration_pairs", "load", "load_config", "train"]
