"""Each learned agent's training throughput on ``rds_gym/LasaDraw-v0``, as a ratio to the bare vector env.

For each agent and setting the script builds the training vector env the way that agent's ``train``
does from its config (PPO: ``make_vec_env`` with the config's wrappers, then ``VecNormalize``;
SAC / TQC: the same, observations only normalised) and measures, in interleaved rounds, in this one process:

1. the vector env stepped with uniformly random actions, steps/s;
2. ``model.learn`` on that same vector env (rollouts *and* gradient updates), env steps/s.

The verdict per setting is the median over rounds of (2) / (1). Off-policy agents are first run past
``learning_starts`` so that every measured step pays its gradient updates. Torch uses one thread, as in
training (the machine has 2 cores shared by everyone).

Usage::

    python benchmarks/bench_learners.py [--agents ppo,sac,tqc] [--settings config|sweep]
        [--shape Sshape] [--steps 4096] [--rounds 3]

``config`` measures each agent's configured setting only; ``sweep`` adds the alternatives tried when
sizing (network, ``train_freq``, ``gradient_steps``, batch for SAC / TQC; rollout and batch for PPO).
Prints one Markdown table; exits with status 1 if a configured setting is below its agent's target
(:data:`TARGETS`).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize

import rds_gym  # noqa: F401
from rds_gym.agents.config import apply_wrappers
from rds_gym.agents.variant import get_variant

ENV_ID = "rds_gym/LasaDraw-v0"
TARGETS: dict[str, float] = {"ppo": 0.5, "sac": 0.25, "tqc": 0.2}
"""Minimum training / random-action steps-per-second ratio of each agent's configured setting.

PPO's 0.5 is the project's budget from before; an off-policy agent does gradient work on every
step. These targets were set before measuring and are not lowered: the configured SAC and TQC
(64 x 64 networks; TQC 2 critics of 25 quantiles) measure below them on 2 cores, see
results/bench/baselines_notes.md."""


@dataclass(frozen=True)
class Setting:
    """One agent with config overrides (empty: its configured setting)."""

    agent: str
    overrides: dict[str, Any] = field(default_factory=dict)
    vec: str = "dummy"

    def label(self) -> str:
        if not self.overrides and self.vec == "dummy":
            return f"{self.agent} (config)"
        text = ", ".join(f"{k}={v}" for k, v in self.overrides.items())
        return f"{self.agent} {text}" + (f" {self.vec}" if self.vec != "dummy" else "")


def _config(agent: str) -> dict[str, Any]:
    return get_variant(agent).load_config(ENV_ID)


def sweep(agents: list[str]) -> list[Setting]:
    """The settings tried when sizing each agent for this machine."""
    out: list[Setting] = []
    for agent in agents:
        out.append(Setting(agent))
        if agent == "ppo":
            out += [
                Setting("ppo", {"n_envs": 1, "n_steps": 1024}),
                Setting("ppo", {"n_envs": 8, "n_steps": 128}),
                Setting("ppo", {"batch_size": 64}),
                Setting("ppo", {"n_epochs": 10}),
                Setting("ppo", {"n_steps": 512, "batch_size": 512}),
            ]
        elif agent == "sac":
            net = "dict(net_arch=[{0}, {0}])"
            out += [
                Setting("sac", {"policy_kwargs": net.format(256)}),  # zoo's network, the config otherwise
                Setting("sac", {"policy_kwargs": net.format(128)}),
                Setting("sac", {"policy_kwargs": net.format(256), "train_freq": 1, "gradient_steps": 1}),
                Setting("sac", {"policy_kwargs": net.format(256), "train_freq": 8, "gradient_steps": 8}),
                Setting("sac", {"policy_kwargs": net.format(256), "train_freq": 4, "gradient_steps": 1}),
                Setting("sac", {"policy_kwargs": net.format(128), "train_freq": 1, "gradient_steps": 1}),
                Setting("sac", {"policy_kwargs": net.format(64), "train_freq": 1, "gradient_steps": 1}),
                Setting(
                    "sac",
                    {
                        "policy_kwargs": net.format(256),
                        "train_freq": 2,
                        "gradient_steps": 1,
                        "batch_size": 128,
                    },
                ),
            ]
        elif agent == "tqc":
            out += [
                Setting("tqc", {"policy_kwargs": "dict(net_arch=[256, 256], n_critics=2, n_quantiles=25)"}),
                Setting("tqc", {"policy_kwargs": "dict(net_arch=[256, 256], n_critics=5, n_quantiles=25)"}),
            ]
    return out


def make_venv(setting: Setting, shape: str, seed: int) -> tuple[VecEnv, dict[str, Any]]:
    """The training vector env of ``setting``'s agent and config (as ``training.train`` builds it), and
    the model's constructor arguments."""
    plan = get_variant(setting.agent).plan({**_config(setting.agent), **setting.overrides})
    cls = SubprocVecEnv if setting.vec == "subproc" else DummyVecEnv
    venv: VecEnv = make_vec_env(
        ENV_ID, n_envs=plan.n_envs, seed=seed, env_kwargs={**plan.env_kwargs, "shape": shape},
        wrapper_class=apply_wrappers(plan.wrappers), vec_env_cls=cls,
    )  # fmt: skip
    if plan.normalize is not None:
        venv = VecNormalize(venv, **plan.normalize)
    return venv, plan.algo_kwargs


def random_steps_per_s(venv: VecEnv, steps: int, rng: np.random.Generator) -> float:
    """Env steps per second of the vector env under uniformly random actions."""
    n = venv.num_envs
    space = venv.action_space
    assert isinstance(space, gym.spaces.Box)
    low, high = space.low, space.high
    venv.reset()
    t0 = time.perf_counter()
    for _ in range(max(1, steps // n)):
        venv.step(rng.uniform(low, high, size=(n, *low.shape)).astype(np.float32))
    return max(1, steps // n) * n / (time.perf_counter() - t0)


def learn_steps_per_s(model: BaseAlgorithm, steps: int) -> float:
    """Env steps per second of ``model.learn`` (rollouts plus updates)."""
    if isinstance(model, PPO):
        rollout = model.n_steps * model.n_envs
        steps = max(rollout, steps // rollout * rollout)
    t0 = time.perf_counter()
    before = model.num_timesteps
    model.learn(steps, reset_num_timesteps=False)
    return (model.num_timesteps - before) / (time.perf_counter() - t0)


def measure(setting: Setting, shape: str, steps: int, rounds: int) -> tuple[float, float, float]:
    """``(random steps/s, training steps/s, median ratio)`` over ``rounds`` interleaved rounds."""
    venv, kwargs = make_venv(setting, shape, seed=0)
    try:
        algo = get_variant(setting.agent).algo
        if setting.agent == "ppo":
            model: BaseAlgorithm = algo("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **kwargs)
            model.learn(model.n_steps * model.n_envs)  # warm-up: first passes, allocations
        else:
            model = algo(
                "MlpPolicy", venv, seed=0, device="cpu", verbose=0, **{**kwargs, "learning_starts": 256}
            )
            model.learn(512)  # past learning_starts: every measured step pays its gradient updates
        rng = np.random.default_rng(0)
        rand, learn, ratios = [], [], []
        for _ in range(rounds):
            r = random_steps_per_s(venv, steps, rng)
            p = learn_steps_per_s(model, steps)
            rand.append(r)
            learn.append(p)
            ratios.append(p / r)
    finally:
        venv.close()
    return statistics.median(rand), statistics.median(learn), statistics.median(ratios)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agents", default="ppo,sac,tqc", help="comma-separated: ppo, sac, tqc")
    parser.add_argument("--shape", default="Sshape")
    parser.add_argument("--steps", type=int, default=4096, help="env steps per measurement")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--settings", choices=("config", "sweep"), default="config")
    parser.add_argument("--subproc", action="store_true", help="also measure SubprocVecEnv (uses 2 cores)")
    args = parser.parse_args(argv)
    agents = [a.strip() for a in args.agents.split(",") if a.strip()]
    for a in agents:
        if a not in TARGETS:
            parser.error(f"unknown agent {a!r}; choose from {sorted(TARGETS)}")
    torch.set_num_threads(1)
    settings = sweep(agents) if args.settings == "sweep" else [Setting(a) for a in agents]
    if args.subproc:
        settings += [Setting(a, vec="subproc") for a in agents]
    print(
        f"Training vs random-action stepping, {ENV_ID} shape={args.shape}, {args.steps} steps x {args.rounds}"
    )
    print("| agent, setting | random steps/s | training steps/s | ratio | target |")
    print("|---|---|---|---|---|")
    ok = True
    for s in settings:
        r, p, ratio = measure(s, args.shape, args.steps, args.rounds)
        configured = not s.overrides and s.vec == "dummy"
        target = f">= {TARGETS[s.agent]}" if configured else ""
        print(f"| {s.label()} | {r:.0f} | {p:.0f} | {ratio:.2f} | {target} |", flush=True)
        if configured and ratio < TARGETS[s.agent]:
            ok = False
    print("PASS" if ok else "FAIL: a configured setting is below its target")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
